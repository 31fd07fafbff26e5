"""Compile-time properties and actions (``Actuate``, ``Move``, ``Jacobian``, ...), simulated.

They run on the same runtime the generated controller uses and print their results.
"""

from __future__ import annotations

import numpy as np

from ..diagnostics import SourceError
from ..model.build import component_poses
from ..model.describe import describe_closure
from ..runtime.errors import MperlError
from ..runtime.robot import RobotBase


def _matrix(M: np.ndarray, indent: str = "    ") -> str:
    return "\n".join(indent + "[" + ", ".join(f"{v:10.6f}" for v in row) + "]" for row in M)


def _ends(analysis, system: str) -> tuple[str, str]:
    """First and last component of a chain or system (a component is its own chain)."""
    names = analysis.program.systems.get(system, [system])
    inside = [n for n in names if n in analysis.model.inputs]
    if not inside:
        raise SourceError(f"'{system}' is not part of the robot")
    if analysis.model.end_effector_component in inside and len(analysis.model.closures):
        return inside[0], analysis.model.end_effector_component  # a parallel system: to the tool
    return inside[0], inside[-1]


def _frame_jacobian(analysis, robot: RobotBase, component: str, h: float = 1e-6) -> np.ndarray:
    """Actuator rates -> twist of ``component``'s output frame, by central differences of the
    assembled mechanism (the passive joints following, as in ``forward``)."""
    kin = robot.kinematics
    rng = np.random.default_rng(0)
    out = np.zeros((6, len(kin.actuated)))
    for k, i in enumerate(kin.actuated):
        frames = []
        for sign in (1, -1):
            x = robot.joint_values.copy()
            x[i] = min(max(x[i] + sign * h, kin.lo[i]), kin.hi[i])
            x, _, ok = kin.follow(robot.joint_values, x, rng)
            frames.append(
                (x[i], component_poses(analysis.model, analysis.statics, x)[component][1])
            )
        (a, Ta), (b, Tb) = frames
        dT = (Ta - Tb) / (a - b)
        out[:3, k] = dT[:3, 3]
        W = dT[:3, :3] @ Ta[:3, :3].T
        out[3:, k] = (W[2, 1], W[0, 2], W[1, 0])
    return out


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
        handler = ACTIONS.get(action.kind)
        if handler is None:
            raise SourceError(f"unknown action {action.kind}", action.span)
        try:
            out.extend(handler(action, analysis, robot))
        except MperlError as e:  # Unreachable, a limit, ...: at the action
            raise SourceError(f"{action.kind}: {e}", action.span) from None
    return out


def _actuate(action, analysis, robot: RobotBase) -> list[str]:
    pose = robot.actuate(action.values)
    return [f"Actuate({action.system}): end effector at", _matrix(pose)]


def _move(action, analysis, robot: RobotBase) -> list[str]:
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


def _transformation(action, analysis, robot: RobotBase) -> list[str]:
    head, tail = _ends(analysis, action.system)
    poses = component_poses(analysis.model, analysis.statics, robot.joint_values)
    T = np.linalg.inv(poses[head][0]) @ poses[tail][1]
    return [
        f"TransformationMatrix({action.system}) from {head}'s input to {tail}'s output,"
        " at the current configuration:",
        _matrix(T),
    ]


def _jacobian(action, analysis, robot: RobotBase) -> list[str]:
    _, tail = _ends(analysis, action.system)
    J = _frame_jacobian(analysis, robot, tail)
    return [
        f"Jacobian({action.system}) of {tail}'s output frame (rows vx vy vz wx wy wz;"
        f" columns {', '.join(robot.actuators)}):",
        _matrix(J),
    ]


def _parameters(action, analysis, robot: RobotBase) -> list[str]:
    names = set(analysis.program.systems.get(action.system, analysis.model.components))
    lines = [f"GetParameters({action.system}):"]
    for c in analysis.model.components:
        if c in names:
            lines += [
                _parameter(p, analysis.statics) for p in analysis.program.components[c].params
            ]
    return lines


def _parameter(p, statics: dict) -> str:
    if p.role == "static":
        return f"    {p.name} = {statics[p.name]:g} (static)"
    return f"    {p.name} in ({p.lo:g}, {p.hi:g}) ({p.role})"


def _constraints(action, analysis, robot: RobotBase) -> list[str]:
    names = set(analysis.program.systems.get(action.system, [action.system]))
    lines = [f"GetConstraints({action.system}):"]
    lines += [
        "    " + describe_closure(c, analysis.model.frames)
        for c in analysis.model.closures
        if c.vertex in names
    ]
    for p in analysis.model.variables:
        if p.role != "measured" and p.name.rsplit(".", 1)[0] in names:
            lines.append(f"    {p.lo:g} <= {p.name} <= {p.hi:g}")
    return lines


ACTIONS = {
    "Actuate": _actuate,
    "Move": _move,
    "TransformationMatrix": _transformation,
    "Jacobian": _jacobian,
    "GetParameters": _parameters,
    "GetConstraints": _constraints,
}
