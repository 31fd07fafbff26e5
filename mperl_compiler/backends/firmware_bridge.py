"""From the analysis to the firmware backend's node list: one node per actuator and sensor."""

from __future__ import annotations

import math

# Default drive trains (see docs/hardware.md): a 28BYJ-48 geared stepper for joints,
# a NEMA 17 on an 8 mm lead screw for slides, the same motor on a 15 mm spool for cables.
STEPS_PER_RAD = 4096 / (2 * math.pi)  # 28BYJ-48, half-stepping
STEPS_PER_M_SCREW = 200 * 16 / 0.008  # NEMA 17, 1/16 microsteps, 8 mm lead
STEPS_PER_M_SPOOL = 200 * 16 / (2 * math.pi * 0.015)
COUNTS_PER_RAD = 4096 / (2 * math.pi)  # 12-bit magnetic encoder
COUNTS_PER_M = 1e5  # 10 µm linear scale
COUNTS_PER_RAD_LOAD = 1e4  # load cell: bend angle in 1e-4 rad


def node_kind(component_kind: str, role: str, unit: str) -> tuple[str, float]:
    if role == "measured":
        return "load_cell", COUNTS_PER_RAD_LOAD
    if role == "sensed":
        return (
            ("rotary_encoder", COUNTS_PER_RAD)
            if unit == "rad"
            else ("linear_encoder", COUNTS_PER_M)
        )
    if component_kind == "Cable":
        return "spool", STEPS_PER_M_SPOOL
    return (
        ("rotary_stepper", STEPS_PER_RAD)
        if unit == "rad"
        else ("linear_stepper", STEPS_PER_M_SCREW)
    )


def node_specs(analysis):
    from .firmware import NodeSpec

    program, kin = analysis.program, analysis.kinematics()
    nodes = []
    for p in analysis.model.variables:
        if p.role not in ("actuated", "sensed", "measured"):
            continue
        component = program.components[p.name.rsplit(".", 1)[0]]
        kind, per_unit = node_kind(component.kind, p.role, p.unit)
        nodes.append(
            NodeSpec(
                name=p.name,
                address=len(nodes) + 1,
                kind=kind,
                unit=p.unit,
                lo=p.lo,
                hi=p.hi,
                home=float(analysis.home[kin.index[p.name]]),
                steps_per_unit=per_unit,
            )
        )
    return nodes


def emit(analysis) -> dict[str, str]:
    from .firmware import emit_firmware

    return emit_firmware(analysis.program.module, node_specs(analysis), analysis.program.path)
