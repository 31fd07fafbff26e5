"""The devices of a robot: one bus node per actuated, sensed or measured parameter.

Bus addresses follow source order from ``hardware.FIRST_NODE`` (1).  Each node's kind comes
from the component kind's drive train (``ComponentKind.node_kind``: the parameter's role and
unit), its integer resolution from the hardware table (``runtime/hardware.py``;
docs/hardware.md lists the default parts).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .ir import Program
from .kinds import KINDS
from .model.build import KinematicModel
from .runtime import hardware


@dataclass(frozen=True)
class Node:
    name: str  # the parameter, e.g. "R0.yaw"
    address: int
    kind: str  # a node kind of the hardware table (hardware.KIND_CODES)
    unit: str
    lo: float
    hi: float
    home: float
    steps_per_unit: float


def node_kind(
    component_kind: str, role: str, unit: str, motor: str | None = None
) -> tuple[str, float]:
    """A parameter's node kind (its component kind's drive train) and its steps (counts) per
    SI unit, from the hardware table (``motor``: the stepper of every motor, else the
    table's stock one per node kind)."""
    kind = KINDS[component_kind].node_kind(role, unit)
    return kind, hardware.steps_per_unit(kind, motor if kind in hardware.STEPPER_KINDS else None)


def node_table(
    program: Program, model: KinematicModel, home: np.ndarray, motor: str | None = None
) -> list[Node]:
    """One node per actuated, sensed or measured variable of ``model``, in its order, with
    its limits and its value at ``home``."""
    index = {p.name: i for i, p in enumerate(model.variables)}
    nodes: list[Node] = []
    for p in model.variables:
        if p.role not in ("actuated", "sensed", "measured"):
            continue
        component = program.components[p.name.rsplit(".", 1)[0]]
        kind, per_unit = node_kind(component.kind, p.role, p.unit, motor)
        nodes.append(
            Node(
                p.name,
                len(nodes) + hardware.FIRST_NODE,
                kind,
                p.unit,
                p.lo,
                p.hi,
                float(home[index[p.name]]),
                per_unit,
            )
        )
    return nodes
