"""The analysis stages, in the order ``pipeline.analyse`` runs them; each takes typed inputs
and returns a typed (frozen) result, none writes into another's:

- ``structure``: which components take part, chains after collapsing, the path cover, tools
  and the warnings about components that move nothing;
- ``synthesis``: unknown static dimensions chosen to reach the Move targets;
- ``solvers``: which closed-form solvers the controller uses (``model/closed_form.py``);
- ``home``: the configuration the controller starts in;
- ``mobility``: degrees of freedom, idle motions, the task;
- ``cables``: whether cables hold the end effector (at home; over the map);
- ``statics``: the motors' loads under gravity (at home; over the map);
- ``workspace``: the singularity map (build only);
- ``actions``: the source's ``Move``/``Actuate``/... simulated on the runtime;
- ``result``: the :class:`~.result.Analysis` they add up to.

``docs/design/analysis.md`` describes each stage and its cost in the size of the robot.
"""
