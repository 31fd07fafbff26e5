"""The compiler's stages in order: program → graph → passes → model → analysis → backends.

``analyse`` is what ``mperlc check`` runs (no sympy, no meshes: it must be quick);
``build`` runs the backends and writes every output into a folder (the CLI makes that folder
appear atomically).
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import networkx as nx
import numpy as np

from . import statics as motor_statics
from .cables import CableStatics, cable_actuators, statics_at
from .cables import owner as cable_owner
from .cables import summary_line as cable_summary
from .diagnostics import SourceError, Span
from .graph.ir import build_graph, induced
from .graph.passes import (
    Segment,
    beyond_end_effector,
    collapse_chains,
    path_cover,
    split_anchors,
)
from .ir import Program
from .limits import MAX_WARNINGS
from .mobility import Mobility, analyse_mobility
from .model.analytic6r import ur_arm
from .model.build import KinematicModel, build_model, runtime_model
from .model.closed_form import crank_legs, distance_legs, point_legs
from .model.frames import component_frames
from .model.plan import ik_plan
from .nodes import Node, node_table
from .resources import VERSION
from .runtime.core import Kinematics, pose_matrix


@dataclass
class Analysis:
    program: Program
    graph: nx.MultiDiGraph  # after split_anchors
    segments: list[Segment]  # chains after collapsing
    cover: list[list[str]]  # minimal path cover (Decompose)
    model: KinematicModel
    runtime: dict  # the controller's MODEL data
    statics: dict[str, float]
    home: np.ndarray  # every variable at start-up
    mobility: Mobility
    warnings: list[SourceError] = field(default_factory=list)
    synthesis: dict[str, float] = field(default_factory=dict)
    synthesis_note: str = ""
    nodes: list[Node] = field(default_factory=list)
    cables: CableStatics | None = None  # whether the cables hold a load at home
    cable_workspace: dict | None = None  # and across the mapped workspace (build only)
    motor_loads: dict | None = None  # statics.attach: at home, and over the map (build)

    def kinematics(self) -> Kinematics:
        return Kinematics(self.runtime)

    def robot_edges(self) -> list[tuple[str, str]]:
        """The graph's edges into the robot's components: between them, and from anchors
        (``@anchor:k``)."""
        robot = set(self.model.components)
        return [
            (u, v)
            for u, v in self.graph.edges()
            if v in robot and (u in robot or u.startswith("@anchor"))
        ]


def home_target(program: Program) -> np.ndarray | None:
    home = program.home
    if home is None:
        return None
    if home.rpy is None:
        return np.asarray(home.position, dtype=float)
    return pose_matrix(home.position, home.rpy)


def start_state(kin: Kinematics) -> np.ndarray:
    """Actuators at the middle of their ranges; other joints at zero where allowed."""
    mid = 0.5 * (kin.lo + kin.hi)
    x = np.where((kin.lo <= 0) & (kin.hi >= 0), 0.0, mid)
    x[kin.actuated] = mid[kin.actuated]
    return x


def analyse(program: Program, options: dict | None = None) -> Analysis:
    options = options or {}
    g = split_anchors(build_graph(program), program.anchors)
    if not program.anchors:
        raise SourceError("the robot has no Anchor(...): nothing fixes it to the world", Span(1, 1))
    model = build_model(program, g)
    robot_vertices = set(model.components) | {v for v in g if "anchor" in g.nodes[v]}
    # One copy, not a networkx view: every lookup on a view filters, which cost seconds on a
    # 1,000-joint chain.
    robot_graph = induced(g, robot_vertices)
    collapsed, segments = collapse_chains(robot_graph, keep={model.end_effector_component})
    cover = path_cover(robot_graph)
    unused = [name for name in program.components if name not in robot_vertices]
    warnings = [
        SourceError(
            f"'{name}' is not connected to the end effector and takes no part in the robot",
            program.components[name].span,
            severity="warning",
        )
        for name in unused[:MAX_WARNINGS]
    ]
    if len(unused) > MAX_WARNINGS:  # one line for the rest, not thousands
        rest = unused[MAX_WARNINGS:]
        warnings.append(
            SourceError(
                f"and {len(rest):,} more components from here on ('{rest[0]}', ...) are not"
                " connected to the end effector either",
                program.components[rest[0]].span,
                severity="warning",
            )
        )
    ee = model.end_effector_component
    beyond = beyond_end_effector(robot_graph, ee)
    tools = []  # motors beyond the end effector: driven by ``actuate`` alone
    for name, c in program.components.items():
        flag = c.attrs.get("flag")
        if name not in beyond or flag not in ("actuated", "sensed"):
            continue
        if flag == "actuated":
            tools += [p.name for p in c.params if p.role == "actuated"]
        what = (
            "its motor is a tool's (a gripper's): actuate() drives it, inverse kinematics"
            " leaves it where it is"
            if flag == "actuated"
            else "its encoder reads nothing the end effector's pose depends on"
        )
        warnings.append(
            SourceError(
                f"'{name}' comes after the end effector '{ee}' and cannot move it: {what}",
                c.span,
                severity="warning",
            )
        )

    synthesis: dict[str, float] = {}
    note = ""
    unknown = [name for name, value in model.statics.items() if value is None]
    if unknown:
        from .synthesis import synthesise  # scipy-free, but only needed here

        synthesis, note = synthesise(program, model, unknown)
    statics = {
        name: (synthesis[name] if value is None else value) for name, value in model.statics.items()
    }

    model.plan = ik_plan(model)
    runtime = runtime_model(model, statics)
    runtime["tools"] = tools
    runtime["component_frames"] = component_frames(model, statics)  # for robot.frames()
    legs = distance_legs(runtime)
    if legs is not None:
        runtime["legs"] = legs
    points = point_legs(runtime) if legs is None else None
    if points is not None:
        runtime["points"] = points
    arm = ur_arm(runtime)
    if arm is not None:
        runtime["ur_arm"] = arm
    kin = Kinematics(runtime)
    candidates = _home_candidates(program, kin)
    mobility = _generic_mobility(model, g, kin, candidates[0])
    runtime["task_rows"] = [0, 1, 2] if mobility.task == "position" else [0, 1, 2, 3, 4, 5]
    runtime["idle"] = mobility.msv_idle
    runtime["redundant_actuation"] = mobility.redundantly_actuated
    runtime["underactuated"] = mobility.underactuated
    runtime["dof"] = mobility.dof  # a full pose asks 6: fewer make most poses unreachable
    if points is not None and mobility.task != "position":
        del runtime["points"]  # the point's legs say nothing of a pose task's orientation
        points = None
    cranks = crank_legs(runtime) if legs is None and points is None else None
    if cranks is not None and _platform_keeps_orientation(kin, candidates[0], cranks):
        runtime["cranks"] = cranks
    # Where the home pose has several assemblies (elbow up/down, a five-bar's modes), start
    # in the best-conditioned one: farthest from a singularity.
    kin = Kinematics(runtime)
    mid = start_state(kin)[kin.actuated]

    def preference(x: np.ndarray):
        # Best conditioned; among equals (mirror-image modes), motors nearest mid-range, then
        # a fixed order of their values, so the same source always starts the same way.
        a = x[kin.actuated]
        return (
            round(kin.min_singular_value(x), 6),
            -round(float(np.sum((a - mid) ** 2)), 6),
            tuple(np.round(a, 6)),
        )

    # (One candidate needs no ranking: its distance to a singularity costs a frame evaluation.)
    home = candidates[0] if len(candidates) == 1 else max(candidates, key=preference)
    runtime["home"] = home.tolist()
    warning = _check_mobility(program, mobility, options)
    if warning is not None:
        warnings.append(warning)
    cables = cable_actuators(model.variables, program.components)
    cable_statics = statics_at(kin, home, [p.name for p in cables]) if cables else None
    if cable_statics is not None and not cable_statics.holds_weight:
        first = program.components[cable_owner(cables[0])]
        warnings.append(
            SourceError(
                "the cables cannot hold the end effector's weight at home: some cable would"
                " have to push",
                first.span,
                severity="warning",
            )
        )
    nodes = node_table(program, model, home, options.get("motor"))
    runtime["nodes"] = [
        {
            "name": n.name,
            "address": n.address,
            "kind": n.kind,
            "unit": n.unit,
            "steps_per_unit": n.steps_per_unit,  # the controller's arrival check: one step
        }
        for n in nodes
    ]
    analysis = Analysis(
        program,
        g,
        segments,
        cover,
        model,
        runtime,
        statics,
        home,
        mobility,
        warnings,
        synthesis,
        note,
        nodes,
        cable_statics,
    )
    motor_statics.attach(analysis, options)  # the motors' loads at home (part masses: the meshes)
    return analysis


def _platform_keeps_orientation(kin: Kinematics, home: np.ndarray, cranks: dict) -> bool:
    """Whether crank legs' forward kinematics (Newton on the platform position alone) holds:
    their rods all end at the platform origin, or the platform never turns -- checked on
    assembled configurations spread around home (a delta's parallelograms keep it level)."""
    if not any(np.any(np.abs(leg["point"]) > 1e-12) for leg in cranks["legs"]):
        return True
    R0 = kin.pose(home)[:3, :3]
    samples = _assembled_near(kin, home, count=6, spread=0.1, seed=2)
    if any(np.max(np.abs(kin.pose(x)[:3, :3] - R0)) > 1e-8 for x in samples):
        return False
    return len(samples) >= 3  # too few assembled samples to tell: keep the numeric solver


def _assembled_near(
    kin: Kinematics, home: np.ndarray, count: int, spread: float, seed: int
) -> list[np.ndarray]:
    """Of ``count`` tries, the configurations assembled from ``home`` with every solvable
    variable moved by up to ``spread`` of its range (then projected onto the closures)."""
    rng = np.random.default_rng(seed)
    span = np.where(np.isfinite(kin.hi - kin.lo), kin.hi - kin.lo, 1.0)
    out = []
    for _ in range(count):
        x = home.copy()
        x[kin.solvable] += rng.uniform(-spread, spread, kin.solvable.size) * span[kin.solvable]
        x, ok = kin.project(np.clip(x, kin.lo, kin.hi))
        if ok:
            out.append(x)
    return out


def _generic_mobility(model: KinematicModel, g, kin: Kinematics, home: np.ndarray) -> Mobility:
    """Mobility at a generic configuration: home may sit on a singularity (a UR5 at zero
    has its wrist axes aligned), which would under-count freedoms; a few assembled
    configurations near it are measured too and the most mobile one is kept."""
    counts: dict = {}  # the Grübler–Kutzbach count, once

    def rank(m: Mobility) -> tuple:
        return (m.dof, m.independent_actuators, -len(m.free_motions))

    # Singular configurations are rare (measure zero): a large robot is measured at one
    # more, a small one at three (each measure is linear in the robot's size, but not cheap).
    count = 3 if kin.lo.size <= 100 else 1
    candidates = _assembled_near(kin, home, count=count, spread=0.05, seed=1)
    candidates.append(home)  # last: among equals, a generic configuration wins
    results = [analyse_mobility(model, g, kin, x, counts) for x in candidates]
    return max(results, key=rank)


def _home_candidates(program: Program, kin: Kinematics) -> list[np.ndarray]:
    """Configurations at start-up: every assembly found for the Home pose (or the one with
    the actuators mid-range)."""
    x0 = start_state(kin)
    rng = np.random.default_rng(0)
    target = home_target(program)
    if target is None:
        x, err, ok = kin.assemble(x0, rng, restarts=20)
        if not ok:
            raise SourceError(
                "the mechanism cannot be assembled with its actuators at the middle of their"
                f" ranges (closure error {err:.3g}); give Home(...) to say where it starts",
                program.end_effector_span,
            )
        return [x]
    if target.shape == (3,) and kin.legs is not None and kin.legs.posed:
        # A platform whose orientation the legs fix, given a position alone: level (the
        # world's axes), where it can be -- not whatever orientation a search lands on.
        level = np.eye(4)
        level[:3, 3] = target
        x, _, ok = kin.solve_target(x0, level, rng, restarts=0, same_mode=False)
        if ok:
            return [x]
    # Several starts find the assemblies (a closed-form robot reaching a full pose has one).
    attempts = 1 if kin.legs is not None and target.shape == (4, 4) else 8
    found = []
    err = float("inf")
    for attempt in range(attempts):
        start = x0 if attempt == 0 else kin._random(rng, x0)
        x, e, ok = kin.solve_target(
            start, target, rng, restarts=10 if attempt == 0 else 0, same_mode=False
        )
        err = min(err, e)
        if ok:
            found.append(x)
    if not found:
        where = ", ".join(f"{v:g}" for v in program.home.position)
        if program.home.rpy is not None:
            where += "), rpy=(" + ", ".join(f"{v:g}" for v in program.home.rpy)
        raise SourceError(
            f"the home pose ({where}) cannot be reached within the joint limits"
            f" (closest miss {err:.3g})",
            program.home.span,
        )
    return found


def _check_mobility(program: Program, m: Mobility, options: dict) -> SourceError | None:
    """An error for a mechanism that cannot move, or whose motors leave it free to move (a
    warning instead, returned, with ``allow_underactuated``)."""
    if m.dof == 0:
        raise SourceError(
            "the mechanism cannot move: with these joints and closures it has no degree of"
            " freedom at its home configuration",
            program.end_effector_span,
        )
    if m.underactuated:
        controlled = m.dof - len(m.free_motions)
        message = (
            f"the end effector has {m.dof} degree{'s' if m.dof != 1 else ''} of freedom but the"
            f" {m.actuators} actuator{'s' if m.actuators != 1 else ''} control only {controlled}"
            f" of them: with every motor locked it can still move ({'; '.join(m.free_motions)});"
            " mark more joints 'actuated'"
        )
        if options.get("allow_underactuated"):
            return SourceError(message, program.end_effector_span, severity="warning")
        raise SourceError(
            message,
            program.end_effector_span,
            notes=("pass --allow-underactuated to compile it anyway",),
        )


# --------------------------------------------------------------------------- summary
def summary_text(a: Analysis) -> str:
    m = a.mobility
    params = [p for p in a.model.variables]
    active = [p.name for p in params if p.role == "actuated"]
    passive = [p.name for p in params if p.role in ("passive", "sensed")]
    measured = [p.name for p in params if p.role == "measured"]
    lines = [
        f"robot {a.program.module}: {len(a.model.components)} components,"
        f" {a.graph.subgraph(set(a.model.components)).number_of_edges()} connections,"
        f" {len(a.program.anchors)} anchor{'s' if len(a.program.anchors) != 1 else ''}",
        *_graph_lines(a),
        f"  end effector: {a.model.end_effector_component} ({m.task} target)",
        f"  active parameters ({len(active)}): {', '.join(active) or '-'}",
        f"  passive parameters ({len(passive)}): {', '.join(passive) or '-'}",
    ]
    if measured:
        lines.append(f"  measured parameters ({len(measured)}): {', '.join(measured)}")
    lines.append(
        f"  mobility: Grübler–Kutzbach M = {m.joint_freedoms} - {3 if m.planar else 6}*{m.loops}"
        f" = {m.gk}{' (planar)' if m.planar else ''}; at home {m.instantaneous} motion"
        f"{'s' if m.instantaneous != 1 else ''}, {m.idle} idle, {m.dof} end-effector degree"
        f"{'s' if m.dof != 1 else ''} of freedom"
    )
    lines.append(f"  actuators: {m.actuators} ({m.status})")
    if a.cables is not None:
        lines.append(cable_summary(a.cables))
    if motor_statics.summary_line(a):
        lines.append(motor_statics.summary_line(a))
    lines.append(f"  inverse kinematics: {ik_method(a.runtime)}")
    module = a.program.module
    lines.append(
        f"  simulators: {module}.xml (MJCF, loops as equality constraints); no URDF (it cannot"
        " express a closed loop)"
        if a.model.closures
        else f"  simulators: {module}.xml (MJCF), {module}.urdf"
    )
    lines.append("  chains after normalisation:")
    for s in a.segments:
        inner = " -> ".join(s.components)
        lines.append(f"    {_vertex(s.start)} -> {inner + ' -> ' if inner else ''}{_vertex(s.end)}")
    # (Synthesised values are printed by the Move actions that asked for them.)
    return "\n".join(lines)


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
    ):
        if runtime.get(key):
            return f"closed form ({len(runtime[key]['legs'])} {shape})"
    return "numeric (Levenberg–Marquardt on the chain and closure constraints)"


def preflight(analysis: Analysis, options: dict) -> None:
    """Every check of the backends that writes nothing (the parts' sizes against the print
    bed at the scale, the ``geometry=`` files), so that ``mperlc check`` refuses what the
    compile would: ``check`` runs it after ``analyse``, ``build`` before its slow stages."""
    from .backends import mesh_bridge

    mesh_bridge.preflight(analysis, options)


def run_actions(analysis: Analysis) -> list[str]:
    """The source's compile-time properties and actions, simulated (see ``simulate``)."""
    from .simulate import run_actions as simulate

    return simulate(analysis)


def _vertex(v: str) -> str:
    return "ground" if v.startswith("@anchor") else v


# --------------------------------------------------------------------------- build
def build(program: Program, options: dict, out_dir: Path) -> list[str | SourceError]:
    """Write every output into ``out_dir``; returns what to print: warnings (SourceError with
    severity "warning") and the output of the source's compile-time actions."""
    from .backends import controller, report

    analysis = analyse(program, options)
    preflight(analysis, options)
    _singularity_map(analysis)
    out_dir.mkdir(parents=True, exist_ok=True)
    files: dict[str, bytes | str] = {}
    files.update(controller.emit(analysis, VERSION))
    files.update(_optional_backends(analysis, options))
    files.update(report.emit(analysis, options))  # after the meshes: it lists their placements
    from .backends import page  # the 3-D page: after the meshes and the map (it inlines them)

    files.update(page.emit(analysis, files))
    files.update(_picture(analysis))
    for rel, content in files.items():
        path = out_dir / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, str):
            path.write_text(content, encoding="utf-8")
        else:
            path.write_bytes(content)
    return [*analysis.warnings, *run_actions(analysis)]


def _singularity_map(analysis: Analysis) -> None:
    """The workspace and singularity map (build only: ``mperlc check`` stays quick).  Sets
    ``analysis.singularity_map`` (the report) and the threshold and a compact copy of the map
    in ``analysis.runtime`` (the controller's MODEL, for ``Robot.trajectory``)."""
    from . import workspace

    workspace.attach(analysis)


def _picture(analysis: Analysis) -> dict[str, bytes | str]:
    """``<module>_singularities.png`` (matplotlib, imported only here)."""
    from .backends import picture

    return dict(picture.emit(analysis))


def _optional_backends(analysis: Analysis, options: dict) -> dict[str, bytes | str]:
    """Meshes and firmware headers (their backends are separate modules)."""
    files: dict[str, bytes | str] = {}
    from .backends import firmware_bridge, mesh_bridge

    files.update(firmware_bridge.emit(analysis))
    files.update(mesh_bridge.emit(analysis, options))
    from .backends import mjcf, urdf  # after the meshes: their placements and volumes

    files.update(mjcf.emit(analysis, files, options))
    files.update(urdf.emit(analysis, files, options))  # nothing for a robot with loops
    return files


def angle_text(value: float) -> str:
    return f"{value:.6g}" if math.isfinite(value) else "inf"
