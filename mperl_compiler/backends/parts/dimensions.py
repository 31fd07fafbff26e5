"""Every physical dimension of the printed parts, in millimetres, in one place.

Bought parts (bearings, motors, screws, load cells) are given by their datasheet sizes; the
printed geometry around them adds :data:`CLEARANCE` per side and at least :data:`WALL` of
material.  Nothing else in ``parts/`` writes a bare number for a bought part.
"""

from __future__ import annotations

from dataclasses import dataclass

from ...runtime import hardware

# ------------------------------------------------------------------ printing
DEFAULT_SCALE = 0.1  # kinematic metres -> printed size: 1 m of beam prints as 100 mm
DEFAULT_BED = (220.0, 220.0, 250.0)  # x, y, z of a common FDM bed (Ender-3 class)
WALL = 1.2  # minimum wall: three 0.4 mm perimeters
CLEARANCE = 0.2  # per side, for a slip fit of a bought part in a printed hole
PRESS = 0.05  # per side, for a press fit (bearings)
LAYOUT_GAP = 5.0  # between bodies laid out on the bed in one STL
SEGMENTS = 40  # circular segments of a round hole/boss: smooth enough, still fast
BALL_SEGMENTS = 32

# ------------------------------------------------------------------ the arm's own sections
BEAM_WIDTH = 16.0  # y: the bar between the end bosses
BEAM_HEIGHT = 10.0  # z: also the thickness of every end boss
JOINT_GAP = 1.0  # axial gap between a joint housing and the beam riding on it
BOLT_PITCH = 20.0  # spacing of the M3 holes along a beam


@dataclass(frozen=True)
class Screw:
    """A metric machine screw: clearance hole, head counterbore, hex nut trap."""

    name: str
    hole: float  # clearance hole diameter
    head: float  # head (counterbore) diameter
    head_height: float
    nut_flats: float  # nut width across flats


M3 = Screw("M3", hole=3.4, head=6.0, head_height=3.0, nut_flats=5.5)
M4 = Screw("M4", hole=4.5, head=7.5, head_height=4.0, nut_flats=7.0)


@dataclass(frozen=True)
class Bearing:
    """A ball bearing (or linear bearing): outer diameter, bore, width."""

    name: str
    outer: float
    bore: float
    width: float


B608 = Bearing("608 bearing (8x22x7)", outer=22.0, bore=8.0, width=7.0)
LM8UU = Bearing("LM8UU linear bearing", outer=15.0, bore=8.0, width=24.0)


@dataclass(frozen=True)
class Motor:
    """A hobby stepper.  The housing is built around ``body`` and bolted through ``holes``.

    ``round`` bodies (28BYJ-48) have two ears at ±``hole_spacing``/2 along x and the shaft
    offset by ``shaft_offset`` along +y from the body's centre; square ones (NEMA 17) have
    four holes on a ``hole_spacing`` square and a centred shaft with a ``boss`` spigot.
    """

    name: str
    round: bool
    body: float  # diameter (round) or side (square)
    length: float  # body length along the shaft
    hole_spacing: float
    screw: Screw
    shaft: float  # shaft diameter
    shaft_offset: float
    boss: float  # spigot diameter around the shaft
    boss_height: float
    driver: str
    tab: float = 0.0  # 28BYJ-48: the wire box sticking out on the -y side (width)
    mass: float = 0.0  # kg, from the hardware table (the simulator backends hang it there)


BYJ48 = Motor(
    hardware.BYJ48.name,
    round=True,
    body=28.0,
    length=19.0,
    hole_spacing=35.0,
    screw=M3,
    shaft=5.0,
    shaft_offset=8.0,
    boss=9.0,
    boss_height=1.5,
    driver="ULN2003 driver board",
    tab=15.0,
    mass=hardware.BYJ48.mass,  # one table of masses: the hardware table's
)
NEMA17 = Motor(
    hardware.NEMA17.name,
    round=False,
    body=42.3,
    length=40.0,
    hole_spacing=31.0,
    screw=M3,
    shaft=5.0,
    shaft_offset=0.0,
    boss=22.0,
    boss_height=2.0,
    driver="A4988 stepper driver",
    mass=hardware.NEMA17.mass,
)
# Keyed as the firmware backend spells them; look up through motor_named().
MOTORS = {"28byj48": BYJ48, "nema17": NEMA17}
DEFAULT_MOTOR = "28byj48"


def motor_named(name: str) -> Motor | None:
    """``"28BYJ-48"``, ``"28byj48"``, ``"NEMA 17"``, ``"nema17"`` ... -> the motor, or None."""
    return MOTORS.get(name.lower().replace("-", "").replace(" ", "").replace("_", ""))


# ------------------------------------------------------------------ joints and drives
PIN = 8.0  # passive pin joints turn on an M8 bolt through a 608
# Sensed joints read a potentiometer on the node's ADC (as the firmware backend assumes).
POT_BODY = (17.0, 10.0)  # 16 mm rotary pot: body diameter, depth, in a pocket under the pin
ENCODER = "10k rotary potentiometer, 16 mm, 270 deg"
LINEAR_ENCODER = "10k slide potentiometer, 100 mm travel"

ROD = 8.0  # smooth rod diameter of a prismatic rail
ROD_SPACING = 30.0  # between the two rods, centre to centre
LEADSCREW = 8.0  # T8 lead screw
LEADNUT_FLANGE = 22.0  # T8 brass nut: flange diameter
LEADNUT_BODY = 10.2
LEADNUT_BOLT_CIRCLE = 16.0
LEADNUT_FLANGE_THICK = 3.5
CARRIAGE = (40.0, 46.0, 24.0)  # x (along the rail), y, z
RAIL_END = 12.0  # end block thickness along the rail
COUPLER = "5-to-8 mm shaft coupler"

BALL = 16.0  # spherical joint: printed ball diameter
BALL_STEM = 10.0  # its stem diameter
SOCKET_LIP = 0.8  # the socket's mouth is this much narrower than the ball: a snap fit

CROSS_PIN = 5.0  # universal joint: the cross's pins
CROSS_ARM = 24.0  # pin tip to pin tip
YOKE_THICK = 5.0

ROD_END_BALL = 8.0  # parallelogram: ball studs the rod ends cup
ROD_END_BALL_STUD = "M3 ball stud, 8 mm ball"
PARALLEL_ROD = 6.0  # printed rod diameter
PARALLEL_SPACING = 40.0  # twin rod spacing
PARALLEL_SPRING = "extension spring (rod pair retainer)"

SPOOL_DIAMETER = 30.0  # winch drum
SPOOL_WIDTH = 14.0
SPOOL_FLANGE = 8.0  # flange height above the drum
EYELET_HOLE = 3.0
CABLE = "braided line, 0.5 mm (PE)"

LOAD_CELL = (80.0, 12.7, 12.7)  # TAL220 bar load cell: length, width, height
LOAD_CELL_NAME = "bar load cell 80x12.7x12.7 (TAL220) + HX711"
FLEX_SECTION = 40.0  # square section of a FlexBeam: room for two pockets at right angles
WIRE_CHANNEL = 4.0

MOUNT_HOLES = 58.0  # every housing flange and base plate shares this M3 square (centres)
FLANGE = 70.0  # housing flange side
FLANGE_THICK = 4.0
PLATE = 3.0  # top plate of a motor/bearing housing

BASE_THICK = 6.0  # anchor base plate
BASE_MARGIN = 15.0  # around the anchored part's footprint
BASE_MIN = 60.0
BASE_SCREW = M4

MICROCONTROLLER = "microcontroller node (ATmega328P, e.g. Arduino Nano, + RS-485 transceiver)"
