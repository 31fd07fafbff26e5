"""The compiler's stages in order: program → graph → passes → model → analysis → backends.

``analyse`` is what ``mperlc check`` runs (no sympy, no meshes: it must be quick);
``build`` runs the backends and writes every output into a folder (the CLI makes that folder
appear atomically).  Each stage returns a typed, frozen result (``analysis/``); the
controller's model (``model/controller_model.py``) is assembled once from them.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from .analysis.cables import cable_workspace, cables_at_home
from .analysis.home import best_home, home_candidates, home_target, start_state
from .analysis.mobility import check_mobility, generic_mobility
from .analysis.result import Analysis
from .analysis.solvers import recognise, settle, solver_data, task_settings
from .analysis.statics import loads_at_home, workspace_loads
from .analysis.structure import structure
from .analysis.summary import ik_method, summary_text
from .analysis.synthesis import resolve_statics
from .analysis.task import choose_task
from .diagnostics import SourceError, Span
from .graph.ir import build_graph
from .graph.passes import split_anchors
from .ir import Program
from .model.build import build_model, kinematic_core
from .model.controller_model import ControllerModel, NodeEntry
from .model.frames import component_frames
from .model.plan import ik_plan
from .model.straight import compiled
from .nodes import node_table
from .resources import VERSION
from .runtime.kinematics import Kinematics

__all__ = [
    "Analysis",
    "analyse",
    "build",
    "home_target",
    "ik_method",
    "preflight",
    "run_actions",
    "start_state",
    "summary_text",
    "with_workspace",
]


def analyse(program: Program, options: dict | None = None) -> Analysis:
    """Every analysis stage in order (see ``analysis/__init__.py``)."""
    options = options or {}
    g = split_anchors(build_graph(program), program.anchors)
    if not program.anchors:
        raise SourceError("the robot has no Anchor(...): nothing fixes it to the world", Span(1, 1))
    model = build_model(program, g)
    shape = structure(program, g, model)
    statics, synthesis = resolve_statics(program, model)
    core = kinematic_core(model, statics, ik_plan(model))
    forms = recognise(core)
    data = solver_data(core, shape.tools, forms)
    provisional = Kinematics(data, compiled(data))  # before the task is known
    first = home_candidates(program, provisional)
    mobility = generic_mobility(model, g, provisional, first[0], core)
    forms = settle(core, forms, mobility, provisional, first[0])
    settings = task_settings(mobility)
    settings = choose_task(program, provisional, first[0], mobility, settings)  # the motors' rows
    data = solver_data(core, shape.tools, forms, settings)
    kin = Kinematics(data, compiled(data))
    home = best_home(kin, first)
    mobility_warning = check_mobility(program, mobility, options)
    cables, cable_warnings = cables_at_home(program, model.variables, kin, home)
    nodes = node_table(program, model, home, options.get("motor"))
    controller = ControllerModel(
        core=core,
        tools=shape.tools,
        component_frames=tuple(component_frames(model, statics)),  # for robot.frames()
        closed_forms=forms,
        settings=settings,
        home=tuple(home.tolist()),
        nodes=tuple(NodeEntry(n.name, n.address, n.kind, n.unit, n.steps_per_unit) for n in nodes),
    )
    warnings = (*shape.warnings, *filter(None, [mobility_warning]), *cable_warnings)
    analysis = Analysis(
        program,
        g,
        shape.segments,
        shape.cover,
        model,
        controller,
        statics,
        home,
        mobility,
        warnings,
        synthesis.values,
        synthesis.note,
        tuple(nodes),
        cables,
    )
    return _with_motor_loads(analysis, options)  # part masses: the meshes


def _with_motor_loads(analysis: Analysis, options: dict) -> Analysis:
    """The motors' loads at home, in the controller's model and the report."""
    loads = loads_at_home(analysis, options)
    if loads is None:
        return analysis
    return dataclasses.replace(
        analysis,
        controller=dataclasses.replace(analysis.controller, loads=loads.data),
        motor_loads=loads.report,
        warnings=(*analysis.warnings, *loads.warnings),
    )


def with_workspace(analysis: Analysis, levels: int = 1) -> Analysis:
    """The analysis with its workspace and singularity map (build only: ``mperlc check``
    stays quick): in the report, and a compact copy in the controller's model (for
    ``Robot.trajectory``); the cables and the motor loads over the map."""
    from .analysis.workspace import map_workspace

    mapped = map_workspace(analysis, levels)
    changes: dict = {"singularity_map": mapped.map}
    if analysis.cables is not None:
        kin = analysis.kinematics()
        changes["cable_workspace"] = cable_workspace(
            kin, analysis.cables.cables, mapped.configurations
        )
    if analysis.motor_loads is not None:
        loads, warnings = workspace_loads(analysis, mapped.map["points"], mapped.configurations)
        changes["motor_loads"] = {**analysis.motor_loads, "workspace": loads}
        changes["warnings"] = (*analysis.warnings, *warnings)
    controller = dataclasses.replace(analysis.controller, workspace=mapped.data)
    changes["map_configurations"] = tuple(mapped.configurations)  # the collision check's
    return dataclasses.replace(analysis, controller=controller, **changes)


def preflight(analysis: Analysis, options: dict) -> None:
    """Every check of the backends that writes nothing (the parts' sizes against the print
    bed at the scale, the ``geometry=`` files), so that ``mperlc check`` refuses what the
    compile would: ``check`` runs it after ``analyse``, ``build`` before its slow stages."""
    from .backends import mesh_bridge

    mesh_bridge.preflight(analysis, options)


def run_actions(analysis: Analysis) -> list[str]:
    """The source's compile-time properties and actions, simulated (see ``simulate``)."""
    if not analysis.program.actions:  # most sources: no need to import the runtime's robot
        return []
    from .analysis.actions import run_actions as simulate

    return simulate(analysis)


# --------------------------------------------------------------------------- build
def build(program: Program, options: dict, out_dir: Path) -> list[str | SourceError]:
    """Write every output into ``out_dir``; returns what to print: warnings (SourceError with
    severity "warning") and the output of the source's compile-time actions."""
    from .backends import controller, page, report

    analysis = analyse(program, options)
    preflight(analysis, options)
    analysis = with_workspace(analysis)
    out_dir.mkdir(parents=True, exist_ok=True)
    files: dict[str, bytes | str] = {}
    analysis, optional = _optional_backends(analysis, options)
    files.update(controller.emit(analysis, VERSION))  # after the meshes: their collision model
    files.update(optional)
    files.update(report.emit(analysis, options))  # after the meshes: it lists their placements
    files.update(page.emit(analysis, files))  # after the meshes and the map: it inlines them
    files.update(_picture(analysis))
    for rel, content in files.items():
        path = out_dir / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, str):
            path.write_text(content, encoding="utf-8")
        else:
            path.write_bytes(content)
    return [*analysis.warnings, *run_actions(analysis)]


def _picture(analysis: Analysis) -> dict[str, bytes | str]:
    """``<module>_singularities.png`` (Pillow, imported only here)."""
    from .backends import picture

    return dict(picture.emit(analysis))


def _optional_backends(
    analysis: Analysis, options: dict
) -> tuple[Analysis, dict[str, bytes | str]]:
    """Meshes and firmware headers (their backends are separate modules); the analysis with
    the meshes' placements and warnings."""
    files: dict[str, bytes | str] = {}
    from .backends import firmware_bridge, mesh_bridge

    files.update(firmware_bridge.emit(analysis))
    meshes = mesh_bridge.emit(analysis, options)
    files.update(meshes.files)
    analysis = dataclasses.replace(
        analysis,
        parts=meshes.parts,
        bought=meshes.bought,
        home_frames=meshes.frames,
        warnings=(*analysis.warnings, *meshes.warnings),
    )
    from .analysis.collision import with_collisions

    analysis = with_collisions(analysis, meshes.bodies, options)  # over the map's points
    from .backends import mjcf, urdf  # after the meshes: their placements and volumes

    files.update(mjcf.emit(analysis, files, options))
    files.update(urdf.emit(analysis, files, options))  # nothing for a robot with loops
    return analysis, files
