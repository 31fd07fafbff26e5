"""Report backend: ``<module>.json`` — graph, parameters, mobility, singularity map."""

from __future__ import annotations

import json
from pathlib import PurePath

from ..ir import Param
from ..tasks import describe


def _param(p: Param, value: float | None = None) -> dict:
    out = {"name": p.name, "role": p.role, "unit": p.unit, "lower": p.lo, "upper": p.hi}
    if value is not None:
        out["home"] = value
    return out


def report_dict(analysis) -> dict:
    """Everything ``<module>.json`` holds, in its order."""
    program, model = analysis.program, analysis.model
    kin = analysis.kinematics()
    home = {n: float(v) for n, v in zip(kin.names, analysis.home)}
    out = {
        "module": program.module,
        "source": PurePath(program.path).name,  # its name: no folder of the machine
        "graph": {"vertices": _vertices(analysis), "edges": _edges(analysis)},
        "end_effector": model.end_effector_component,
        "parameters": _parameters(analysis, home),
        "mobility": {
            **_mobility(analysis.mobility),
            # the twist rows the motors control (docs/design/task.md)
            "task_motions": describe(analysis.runtime.get("task_rows", range(6))).split(", "),
        },
        "chains": [[_ground(s.start), *s.components, s.end] for s in analysis.segments],
        "path_cover": [[_ground(v) for v in p] for p in analysis.cover],
        "home": {"configuration": home, "pose": kin.pose(analysis.home).tolist()},
    }
    if analysis.cables is not None:
        out["cables"] = _cables(analysis)
    if analysis.motor_loads is not None:  # per motor at home and at every mapped point
        out["motor_loads"] = analysis.motor_loads
    if analysis.synthesis:
        out["synthesis"] = {"values": analysis.synthesis, "note": analysis.synthesis_note}
    if analysis.parts is not None:  # the mesh backend's placements (build only)
        out["parts"] = analysis.parts
    if analysis.singularity_map is not None:
        out["singularity_map"] = analysis.singularity_map
    return out


def _ground(v: str) -> str:
    return "ground" if v.startswith("@") else v


def _vertices(analysis) -> list[dict]:
    program, model = analysis.program, analysis.model
    robot = set(model.components)
    return [{"name": c, "kind": program.components[c].kind} for c in model.components] + [
        {
            "name": f"anchor:{k}",
            "kind": "Anchor",
            "component": a.component,
            "position": list(a.position),
            "rpy": list(a.rpy),
        }
        for k, a in enumerate(program.anchors)
        if a.component in robot
    ]


def _edges(analysis) -> list[list[str]]:
    return [
        [("anchor:" + a.split(":")[1]) if a.startswith("@anchor") else a, b]
        for a, b in analysis.robot_edges()
    ]


def _parameters(analysis, home: dict[str, float]) -> dict:
    program, model = analysis.program, analysis.model
    params = [p for c in model.components for p in program.components[c].params]

    def of(*roles: str) -> list[dict]:
        return [_param(p, home.get(p.name)) for p in params if p.role in roles]

    return {
        "active": of("actuated"),
        "passive": of("passive", "sensed"),
        "measured": of("measured"),
        "static": [
            {
                "name": p.name,
                "unit": p.unit,
                "value": analysis.statics[p.name],
                "synthesised": p.name in analysis.synthesis,
            }
            for p in params
            if p.role == "static"
        ],
    }


def _mobility(m) -> dict:
    return {
        "grubler_kutzbach": m.gk,
        "planar": m.planar,
        "loops": m.loops,
        "joint_freedoms": m.joint_freedoms,
        "instantaneous": m.instantaneous,
        "idle": m.idle,
        "degrees_of_freedom": m.dof,
        "actuators": m.actuators,
        "independent_actuators": m.independent_actuators,
        "status": m.status,
        "task": m.task,
        "free_motions": m.free_motions,
    }


def _cables(analysis) -> dict:
    c = analysis.cables
    out = {
        "cables": c.cables,
        "at_home": {
            "holds_weight": c.holds_weight,
            "peak_tension_per_weight": c.peak_tension,
            "force_closure": c.force_closure,
        },
    }
    if analysis.cable_workspace is not None:  # shares of the mapped reachable points
        out["workspace"] = analysis.cable_workspace
    return out


def emit(analysis, options: dict) -> dict[str, str]:
    return {f"{analysis.program.module}.json": json.dumps(report_dict(analysis), indent=2) + "\n"}
