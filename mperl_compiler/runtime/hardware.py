"""The hardware table: every number about the bought drive trains, sensors and the bus.

One place, read by the component kinds' drive trains (``kinds/``), the node list
(``nodes.py``), the firmware headers (``backends/firmware.py`` renders the C constants and
enums from it: ``templates/hardware.h.j2``), the bill of materials and the parts
(``backends/``), the statics (``statics.py``, ``runtime/statics.py``) and the bus
(``runtime/bus.py``).  Standard library only, so the controller backend can inline it into
the generated module ahead of the bus.

Units: SI (metres, radians, kilograms, newtons, newton-metres).  A drive's ``rated`` is what
it holds at its output: N·m for a rotary joint, N for a slide or a cable.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

# ----------------------------------------------------------------------------- the bus
MICRO = 1_000_000  # wire and node units per SI unit: 1e-6 rad, 1e-6 m
BROADCAST = 0x00  # the address every node listens to
HOST = 0x7F  # the host's own address
FIRST_NODE = 1
MAX_NODE = 0x7E  # node addresses are FIRST_NODE..MAX_NODE (126)

# The node firmware's step clock (firmware/src/stepper.h reads them from the generated
# firmware/src/mperl_hardware.h): a stepper steps at most once per two ticks.
STEPPER_TICK_HZ = 10_000
STEPPER_CONTROL_HZ = 1_000  # the velocity planner's rate
STEPPER_MAX_SPEED = STEPPER_TICK_HZ // 2  # steps/s

# Node kinds: the protocol's number of each (PING's reply, the C enum ``mperl_kind_t``) and
# the SI unit it measures.  Steppers are numbered first (the firmware's MPERL_IS_STEPPER).
KIND_CODES = {
    "rotary_stepper": 1,
    "linear_stepper": 2,
    "spool": 3,
    "rotary_encoder": 4,
    "linear_encoder": 5,
    "load_cell": 6,
}
KIND_UNITS = {
    "rotary_stepper": "rad",
    "linear_stepper": "m",
    "spool": "m",
    "rotary_encoder": "rad",
    "linear_encoder": "m",
    "load_cell": "rad",
}
STEPPER_KINDS = ("rotary_stepper", "linear_stepper", "spool")
UNIT_CODES = {"rad": 0, "m": 1}  # the C enum ``mperl_unit_t``


# ----------------------------------------------------------------------------- drives
@dataclass(frozen=True)
class Motor:
    """A stepper as bought: (micro)steps per output turn, rated holding torque (N·m at the
    output shaft, after any gearbox), mass (kg)."""

    key: str  # as the firmware backend and ``Settings`` spell it
    name: str  # as the bill of materials lists it
    steps_per_rev: float
    holding_torque: float
    mass: float


# 28BYJ-48 (5 V, 1:64 gearbox): 4096 half-steps a turn; datasheet pull-in torque
# >= 34.3 mN·m, which is what it reliably holds against a load.  About 35 g.
BYJ48 = Motor("28byj48", "28BYJ-48 stepper (5 V)", 4096.0, 0.0343, 0.035)
# NEMA 17 42x40 (17HS4401 class): 200 full steps, driven at 1/16 microsteps; 0.40 N·m
# holding torque, 280 g.
NEMA17 = Motor("nema17", "NEMA 17 stepper (42x40)", 200.0 * 16, 0.40, 0.28)
MOTORS = {m.key: m for m in (BYJ48, NEMA17)}

LEAD_SCREW_PITCH = 0.008  # m per turn (T8 lead screw, 4 starts)
LEAD_SCREW_EFFICIENCY = 0.4  # T8 in a brass nut, greased: force = 2π·η·torque / lead
SPOOL_RADIUS = 0.015  # m, the winch drum's radius (30 mm drum)


@dataclass(frozen=True)
class DriveTrain:
    """What turns a motor's steps into a joint's motion: the node kind, the motor, and the
    transmission from the motor's turn to the joint (rad or m per motor turn)."""

    kind: str  # a node kind of KIND_UNITS
    motor: Motor
    per_turn: float  # joint units per motor turn: 2π (direct), the lead, 2π·r (spool)
    efficiency: float = 1.0

    @property
    def steps_per_unit(self) -> float:
        """Motor steps per rad or per m of the joint."""
        return self.motor.steps_per_rev / self.per_turn

    @property
    def rated(self) -> float:
        """What the drive holds at the joint: N·m (rotary) or N (slide, cable)."""
        return self.motor.holding_torque * self.efficiency * 2 * math.pi / self.per_turn

    @property
    def unit(self) -> str:
        return "N·m" if KIND_UNITS[self.kind] == "rad" else "N"


# The stock drive of each stepper node kind: its motor, joint units per motor turn and
# efficiency: a 28BYJ-48 straight on a rotary joint, a NEMA 17 on a T8 lead screw for a
# slide, a NEMA 17 on a 15 mm spool for a cable.
STOCK_DRIVES = {
    "rotary_stepper": ("28byj48", 2 * math.pi, 1.0),
    "linear_stepper": ("nema17", LEAD_SCREW_PITCH, LEAD_SCREW_EFFICIENCY),
    "spool": ("nema17", 2 * math.pi * SPOOL_RADIUS, 1.0),
}


def stock_motor(kind: str) -> str:
    """The motor key of a stepper node ``kind``'s stock drive."""
    if kind not in STOCK_DRIVES:
        raise ValueError(f"{kind!r} is not a stepper node kind ({', '.join(STEPPER_KINDS)})")
    return STOCK_DRIVES[kind][0]


def drive_train(kind: str, motor: str | None = None) -> DriveTrain:
    """The stock drive of a stepper node ``kind`` (:data:`STOCK_DRIVES`); ``motor``
    ("28byj48", "nema17") replaces its motor."""
    stock = stock_motor(kind)  # raises for a node kind that is not a stepper
    key = stock if motor is None else motor
    if key not in MOTORS:
        raise ValueError(f"unknown motor {key!r} (motors: {', '.join(MOTORS)})")
    _, per_turn, efficiency = STOCK_DRIVES[kind]
    return DriveTrain(kind, MOTORS[key], per_turn, efficiency)


# ----------------------------------------------------------------------------- sensors
POT_COUNTS = 1024.0  # a 10-bit ADC
POT_TRAVEL_RAD = 1.5 * math.pi  # a 270° rotary potentiometer
POT_TRAVEL_M = 0.1  # a 100 mm slide potentiometer
ROTARY_COUNTS_PER_RAD = POT_COUNTS / POT_TRAVEL_RAD
LINEAR_COUNTS_PER_M = POT_COUNTS / POT_TRAVEL_M
LOAD_CELL_COUNTS_PER_RAD = 1.0e6  # HX711 counts per radian of bend: a placeholder to calibrate


def steps_per_unit(kind: str, motor: str | None = None) -> float:
    """Steps (sensor counts for sensors) per SI unit of the stock hardware of a node kind."""
    if kind in STEPPER_KINDS:
        return drive_train(kind, motor).steps_per_unit
    if kind == "rotary_encoder":
        return ROTARY_COUNTS_PER_RAD
    if kind == "linear_encoder":
        return LINEAR_COUNTS_PER_M
    if kind == "load_cell":
        return LOAD_CELL_COUNTS_PER_RAD
    raise ValueError(f"unknown node kind {kind!r} (kinds: {', '.join(KIND_UNITS)})")


# ----------------------------------------------------------------------------- masses
PLA_DENSITY = 1240.0  # kg/m³
DEFAULT_INFILL = 0.2  # the slicer's infill share inside the perimeters
PERIMETER = 0.0012  # m of solid wall (three 0.4 mm perimeters) around every printed part

# Bought parts by the start of their bill-of-materials name: kg each, or kg per metre for
# items sold by length ("8 mm smooth rod, 240 mm").
ITEM_MASSES = (
    ("28BYJ-48 stepper", BYJ48.mass),
    ("NEMA 17 stepper", NEMA17.mass),
    ("ULN2003 driver", 0.008),
    ("A4988 stepper driver", 0.003),
    ("microcontroller node", 0.010),
    ("608 bearing", 0.012),
    ("LM8UU linear bearing", 0.013),
    ("M8x", 0.024),  # M8 bolts and their nuts, whatever their length
    ("M8 bolt", 0.024),
    ("T8 brass lead nut", 0.020),
    ("5-to-8 mm shaft coupler", 0.010),
    ("10k rotary potentiometer", 0.006),
    ("10k slide potentiometer", 0.012),
    ("bar load cell", 0.030),
    ("M3 ball stud", 0.004),
    ("extension spring", 0.002),
    ("torsion spring", 0.002),
    ("M4 wood screw", 0.002),
    ("M4x", 0.003),
    ("M3x", 0.0015),
)
PER_METRE = (
    ("8 mm smooth rod", 0.395),  # steel, π·(4 mm)²·7850 kg/m³
    ("T8 lead screw", 0.39),
    ("braided line", 0.0003),
)


def item_mass(item: str) -> float:
    """Mass (kg) of one bought item of the bill of materials (0 where unknown)."""
    for prefix, per_metre in PER_METRE:
        if item.startswith(prefix):
            found = re.findall(r"(\d+(?:\.\d+)?) mm\s*$", item)
            return per_metre * float(found[-1]) / 1000.0 if found else 0.0
    for prefix, mass in ITEM_MASSES:
        if item.startswith(prefix):
            return mass
    return 0.0
