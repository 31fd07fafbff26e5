"""Every component's frames, as the controller's ``robot.frames()`` and the placements of the
printed parts name them.

A component ``C`` has

- ``C``: its input frame (where its fixed piece sits: a Revolute's housing, a rail, a socket);
- ``C:<param>``: its input frame moved by its own ops up to the first one of ``<param>``
  (a Universal's cross turns with ``C:yaw``; a Parallelogram's rods with ``C:pitch``), one
  for each dynamic parameter of a component with several moving stages;
- ``C:out``: its output frame (a slide's carriage, a cable's far eyelet, a ball's stem).

Measured parameters (a FlexBeam's bend) are not stages: they move nothing that is printed
separately.
"""

from __future__ import annotations

from .build import IDENTITY, FrameDef, KinematicModel, runtime_frames
from .controller_model import RuntimeFrame


def stage_names(
    model: KinematicModel, component: str, roles: dict[str, str] | None = None
) -> list[tuple[str, int]]:
    """``[(frame name, number of the component's ops it includes)]``, input first.
    ``roles`` (each variable's role) may be given by a caller asking for many components:
    built once, not once per component (that was quadratic in a long chain)."""
    ops = model.component_ops[component]
    if roles is None:
        roles = {p.name: p.role for p in model.variables}
    out = [(component, 0)]
    seen: set[str] = set()
    moving = [k for k, op in enumerate(ops) if op.param in roles and roles[op.param] != "measured"]
    for k in moving[:-1] if len(moving) > 1 else []:
        param = ops[k].param
        if param in seen:
            continue
        seen.add(param)
        out.append((f"{component}:{param.rsplit('.', 1)[1]}", k + 1))
    out.append((f"{component}:out", len(ops)))
    return out


def component_frames(model: KinematicModel, statics: dict[str, float]) -> list[RuntimeFrame]:
    """Every component's stages, named as in the module docstring, parents first: each a
    runtime frame (``runtime_frames`` form) *relative to* its ``"parent"`` (an index into
    this list; -1: the world), so that a long chain costs one product per frame, not one per
    frame and joint before it."""
    placed = [v for v in model.components if v in model.inputs]
    order = sorted(placed, key=lambda v: len(model.inputs[v].path))  # parents first
    defs, parents, index = [], [], {}
    roles = {p.name: p.role for p in model.variables}
    for v in order:
        frame = model.inputs[v]
        ops = model.component_ops[v]
        parent = index[f"{frame.path[-1]}:out"] if frame.path else -1
        base = IDENTITY if frame.path else frame.base
        done = 0
        for name, count in stage_names(model, v, roles):
            defs.append(FrameDef(name, base, ops[done:count], [v]))
            parents.append(parent)
            index[name] = parent = len(defs) - 1
            base, done = IDENTITY, count
    return runtime_frames(model, statics, defs, parents)
