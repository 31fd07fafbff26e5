"""Compile-time properties and actions (``Actuate``, ``Move``, ``Jacobian``, ...), simulated.

They run on the same runtime the generated controller uses and print their results.
"""

from __future__ import annotations

import numpy as np

from .diagnostics import SourceError
from .runtime.core import AssemblyError, LimitError, MperlError, ParameterError, Unreachable
from .runtime.robot import RobotBase


def _matrix(M: np.ndarray, indent: str = "    ") -> str:
    return "\n".join(indent + "[" + ", ".join(f"{v:10.6f}" for v in row) + "]" for row in M)


def robot_for(analysis) -> RobotBase:
    cls = type("SimulatedRobot", (RobotBase,), {"MODEL": analysis.runtime})
    return cls()


def run_actions(analysis) -> list[str]:
    program = analysis.program
    if not program.actions:
        return []
    robot = robot_for(analysis)
    out: list[str] = []
    for action in program.actions:
        try:
            out.extend(_run(action, analysis, robot))
        except (Unreachable, AssemblyError, LimitError, ParameterError) as e:
            raise SourceError(f"{action.kind}: {e}", action.span) from None
        except MperlError as e:  # any other controller error, still at the action
            raise SourceError(f"{action.kind}: {e}", action.span) from None
    return out


def _run(action, analysis, robot: RobotBase) -> list[str]:
    kind = action.kind
    if kind == "Actuate":
        pose = robot.actuate(action.values)
        return [f"Actuate({action.system}): end effector at", _matrix(pose)]
    if kind == "Move":
        if analysis.synthesis:  # the targets were used to choose the static parameters
            lines = [f"Move({action.system}): synthesised"]
            lines += [f"{n} = {v:.3f}" for n, v in analysis.synthesis.items()]
            return lines
        lines = []
        for target in action.targets:
            robot.move(target)
            values = ", ".join(f"{n} = {v:.4f}" for n, v in robot.configuration.items())
            t = ", ".join(f"{v:g}" for v in target)
            lines.append(f"Move({action.system}, ({t})): {values}")
        return lines
    if kind == "TransformationMatrix":
        return [
            f"TransformationMatrix({action.system}) at the current configuration:",
            _matrix(robot.pose),
        ]
    if kind == "Jacobian":
        J = robot.jacobian()
        return [
            f"Jacobian({action.system}) (rows vx vy vz wx wy wz; columns"
            f" {', '.join(robot.actuators)}):",
            _matrix(J),
        ]
    if kind == "GetParameters":
        names = set(analysis.program.systems.get(action.system, analysis.model.components))
        lines = [f"GetParameters({action.system}):"]
        for c in analysis.model.components:
            if c in names:
                for p in analysis.program.components[c].params:
                    if p.role == "static":
                        lines.append(f"    {p.name} = {analysis.statics[p.name]:g} (static)")
                    else:
                        lines.append(f"    {p.name} in ({p.lo:g}, {p.hi:g}) ({p.role})")
        return lines
    if kind == "GetConstraints":
        from .model.describe import describe_closure

        lines = [f"GetConstraints({action.system}):"]
        lines += [
            "    " + describe_closure(c, analysis.model.frames) for c in analysis.model.closures
        ]
        for p in analysis.model.variables:
            if p.role != "measured":
                lines.append(f"    {p.lo:g} <= {p.name} <= {p.hi:g}")
        return lines
    raise SourceError(f"unknown action {kind}", action.span)
