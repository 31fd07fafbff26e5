"""``mperlc check``'s summary of an analysis."""

from __future__ import annotations

import textwrap

from ..tasks import describe
from . import statics as motor_statics
from .cables import summary_line as cable_summary
from .result import Analysis


def summary_text(a: Analysis) -> str:
    """What ``mperlc check`` prints about the robot."""
    m = a.mobility
    anchors = len(a.program.anchors)
    robot = set(a.model.components)
    # Counted on the graph's edges: a subgraph view's count took 0.15 s on 2,000 components.
    connections = sum(1 for u, v in a.graph.edges() if u in robot and v in robot)
    lines = [
        f"robot {a.program.module}: {len(a.model.components)} components,"
        f" {connections} connections,"
        f" {anchors} anchor{_s(anchors)}",
        *_graph_lines(a),
        f"  end effector: {a.model.end_effector_component} ({_task(a)})",
        *_parameter_lines(a),
        _mobility_line(m),
        f"  actuators: {m.actuators} ({m.status})",
    ]
    if a.cables is not None:
        lines.append(cable_summary(a.cables))
    if motor_statics.summary_line(a):
        lines.append(motor_statics.summary_line(a))
    lines += _collision_lines(a)
    lines.append(f"  inverse kinematics: {ik_method(a.runtime)}")
    lines.append(_simulators_line(a))
    lines.append("  chains after normalisation:")
    for s in a.segments:
        inner = " -> ".join(s.components)
        lines.append(f"    {_vertex(s.start)} -> {inner + ' -> ' if inner else ''}{_vertex(s.end)}")
    # (Synthesised values are printed by the Move actions that asked for them.)
    return "\n".join(lines)


def _collision_lines(a: Analysis) -> list[str]:
    """The self-collision check's share of the map (``analysis/collision.py``; the build)."""
    from .collision import summary_line

    line = summary_line(a.singularity_map)
    return [line] if line else []


def _task(a: Analysis) -> str:
    """Its targets (points where the task has three rows, as the controller reads them),
    and the motions its motors control where they are not what the targets fix."""
    rows = tuple(int(r) for r in a.runtime.get("task_rows", range(6)))
    target = "position" if len(rows) == 3 else "pose"
    usual = (0, 1, 2) if target == "position" else (0, 1, 2, 3, 4, 5)
    named = a.program.task is not None
    if rows == usual and not named:
        return f"{target} target"
    return f"{target} target; task {describe(rows)}{' as the source names it' if named else ''}"


def _s(count: int) -> str:
    return "s" if count != 1 else ""


def _parameter_lines(a: Analysis) -> list[str]:
    params = a.model.variables
    active = [p.name for p in params if p.role == "actuated"]
    passive = [p.name for p in params if p.role in ("passive", "sensed")]
    measured = [p.name for p in params if p.role == "measured"]
    lines = [
        f"  active parameters ({len(active)}): {', '.join(active) or '-'}",
        f"  passive parameters ({len(passive)}): {', '.join(passive) or '-'}",
    ]
    if measured:
        lines.append(f"  measured parameters ({len(measured)}): {', '.join(measured)}")
    return lines


def _mobility_line(m) -> str:
    return (
        f"  mobility: Grübler–Kutzbach M = {m.joint_freedoms} - {3 if m.planar else 6}*{m.loops}"
        f" = {m.gk}{' (planar)' if m.planar else ''}; at home {m.instantaneous} motion"
        f"{_s(m.instantaneous)}, {m.idle} idle, {m.dof} end-effector degree"
        f"{_s(m.dof)} of freedom"
    )


def _simulators_line(a: Analysis) -> str:
    module = a.program.module
    if a.model.closures:
        return (
            f"  simulators: {module}.xml (MJCF, loops as equality constraints); no URDF (it"
            " cannot express a closed loop)"
        )
    return f"  simulators: {module}.xml (MJCF), {module}.urdf"


def _graph_lines(a: Analysis) -> list[str]:
    """The graph's vertices (components; ``ground`` for the anchors) and edges, wrapped."""
    pairs = a.robot_edges()
    edges = [f"{_vertex(u)} -> {v}" for u, v in pairs]
    grounded = any(u.startswith("@anchor") for u, _ in pairs)
    vertices = [*a.model.components, *(["ground"] if grounded else [])]
    out = []
    for label, items in (("vertices", vertices), ("edges", edges)):
        text = f"  {label} ({len(items)}): {', '.join(items)}"
        out += textwrap.wrap(text, 100, subsequent_indent="      ", break_on_hyphens=False)
    return out


def ik_method(runtime: dict) -> str:
    """How the controller will solve this robot's inverse kinematics, in a few words."""
    if runtime.get("ur_arm"):
        return "closed form (a UR-type six-joint arm)"
    for key, shape in (
        ("legs", "slide or cable legs to a platform"),
        ("points", "slide or cable legs meeting in one point"),
        ("cranks", "crank legs"),
        ("rods", "crank or carriage legs with rods"),
        ("carriage", "cable or slide legs to a carriage of passive joints"),
    ):
        if runtime.get(key):
            return f"closed form ({len(runtime[key]['legs'])} {shape})"
    return "numeric (Levenberg–Marquardt on the chain and closure constraints)"


def _vertex(v: str) -> str:
    return "ground" if v.startswith("@anchor") else v
