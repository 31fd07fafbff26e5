"""The devices of a robot: one bus node per actuated, sensed or measured parameter.

Bus addresses follow source order from 1.  Each node's kind and its integer resolution come
from the component and the parameter's role (docs/hardware.md lists the default parts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .ir import Program
from .model.build import KinematicModel

# Default drive trains: a 28BYJ-48 geared stepper for joints, a NEMA 17 on an 8 mm lead screw
# for slides, the same motor on a 15 mm spool for cables.
STEPS_PER_RAD = 4096 / (2 * math.pi)  # 28BYJ-48, half-stepping
STEPS_PER_M_SCREW = 200 * 16 / 0.008  # NEMA 17, 1/16 microsteps, 8 mm lead
STEPS_PER_M_SPOOL = 200 * 16 / (2 * math.pi * 0.015)
COUNTS_PER_RAD = 1024 / (1.5 * math.pi)  # 10-bit ADC over a 270° potentiometer
COUNTS_PER_M = 1e5  # 10 µm linear scale
COUNTS_PER_RAD_LOAD = 1e6  # load cell: bend angle in µrad (placeholder: calibrate)


@dataclass(frozen=True)
class Node:
    name: str  # the parameter, e.g. "R0.yaw"
    address: int
    kind: (
        str  # rotary_stepper | linear_stepper | spool | rotary_encoder | linear_encoder | load_cell
    )
    unit: str
    lo: float
    hi: float
    home: float
    steps_per_unit: float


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


def node_table(program: Program, model: KinematicModel, home: np.ndarray) -> list[Node]:
    index = {p.name: i for i, p in enumerate(model.variables)}
    nodes: list[Node] = []
    for p in model.variables:
        if p.role not in ("actuated", "sensed", "measured"):
            continue
        component = program.components[p.name.rsplit(".", 1)[0]]
        kind, per_unit = node_kind(component.kind, p.role, p.unit)
        nodes.append(
            Node(
                p.name,
                len(nodes) + 1,
                kind,
                p.unit,
                p.lo,
                p.hi,
                float(home[index[p.name]]),
                per_unit,
            )
        )
    return nodes
