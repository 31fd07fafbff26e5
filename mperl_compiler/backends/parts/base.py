"""What a part function is given and what it returns.

A part function ``f(spec, ctx) -> Part | None`` models one component's printed part(s) in
millimetres.  Each :class:`Body` is modelled *as it prints* (flat face on z = 0 or below,
any x/y) and carries ``placement``: the 4x4 pose (mm) of that print frame in the component's
input frame.  The assembly applies ``world_in · placement``; the printable STL lays the
bodies out on the bed.  ``None`` means the component has nothing to print.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from manifold3d import Manifold

from . import dimensions as dim

Matrix = np.ndarray  # 4x4 float


@dataclass(frozen=True)
class PartSpec:
    """One physical component as the mesh backend needs it (see ``backends/meshes.py``)."""

    name: str  # component name, e.g. "Arm2.B0"
    kind: str  # "Beam", "Revolute", ...
    statics: dict[str, float]  # static parameter values by local name
    dynamics: dict[str, float]  # home values of dynamic parameters by local name
    flag: str | None  # "actuated" | "sensed" | None
    axis: str | None  # the chosen axis of a Revolute/Prismatic ("yaw", "x", ...)
    geometry: str | None  # user STL replacing the default part
    world_in: tuple  # 4x4 row-major world pose of the input frame at home (metres)
    world_out: tuple  # 4x4 world pose of the output frame at home
    # Optional: bounds of the dynamic parameters (a rail's travel, a cable's reach); the
    # kind's default bounds are used where missing.
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)
    # The components whose output frame its input frame sits on (source order: the first is
    # the one it is fixed to), and whether an Anchor fixes it: how the parts stack.
    before: tuple[str, ...] = ()
    anchored: bool = False
    # Set by the stacking for a kind that ``reshapes_ends`` (a ``Link``): how far (mm, in
    # the input frame) its input and output ends are moved along their hinges' axes.
    ends: tuple = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    # A joint about (along) a unit vector of its input frame (``axis=(...)``, ``-pitch``):
    # the kind prints its part about that direction; None: about ``axis``.
    axis_vector: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class AnchorSpec:
    """``Anchor(X, ...)``: X's input frame is fixed in the world at ``world``."""

    component: str
    world: tuple  # 4x4 pose of the anchor frame (metres)


@dataclass(frozen=True)
class PartContext:
    """Options every part function sees."""

    scale: float = dim.DEFAULT_SCALE  # metres of kinematics -> scale * 1000 mm of print
    motor: dim.Motor = dim.BYJ48
    # A parallelogram's twin rod spacing (mm): narrower where the platform leaves less room
    # (``parallelogram.rod_spacing``).  The kinematics do not depend on it.
    rod_spacing: float = dim.PARALLEL_SPACING
    clearance: float = 0.3  # mm between parts that move against each other (Settings)
    # A slide's carriage ends this far (mm) short of its output frame: the depth of a ball
    # socket seated on the carriage's end face along the travel (``spherical.seats``).
    seat: float = 0.0
    roll: float = 0.0  # and the slide's rail and carriage turned this much about the travel

    @property
    def mm(self) -> float:
        """Millimetres of print per kinematic metre."""
        return self.scale * 1000.0


@dataclass
class Body:
    """One printed piece: ``solid`` in its print frame, ``placement`` in the component's
    input frame (mm) at home; ``moves_with``: the frame it is fixed to when the joints move
    -- ``""`` the input frame, ``"out"`` the output frame, or a dynamic parameter's local
    name (the input frame turned by the component's ops up to that one; see
    ``model/frames.py``)."""

    solid: Manifold
    placement: Matrix = field(default_factory=lambda: np.eye(4))
    moves_with: str = ""

    @cached_property
    def corners(self) -> Matrix:
        """The 8 corners (4 x 8, homogeneous) of the solid's bounding box, in its print
        frame (asked once: the stacking and the collision culling ask it often)."""
        x0, y0, z0, x1, y1, z1 = self.solid.bounding_box()
        return np.array([[x, y, z, 1.0] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)]).T


@dataclass
class Bought:
    """A bought part the printed ones carry (a motor): a box of ``size`` (mm) centred at
    ``placement`` (4x4 mm, the component's input frame at home), ``mass`` kg, moving with
    ``moves_with`` (see :class:`Body`).  Only the simulator backends use it."""

    item: str
    mass: float
    size: tuple[float, float, float]
    placement: Matrix
    moves_with: str = ""


def motor_box(motor: dim.Motor, z_top: float) -> tuple[tuple[float, float, float], Matrix]:
    """The size and centre (in a housing's frame, ``housings.motor_housing``) of the motor
    body that sits in a housing whose top face is at ``z_top``."""
    centre = np.eye(4)
    centre[:3, 3] = (0.0, -motor.shaft_offset, z_top - dim.PLATE - motor.length / 2)
    return (motor.body, motor.body, motor.length), centre


@dataclass
class Part:
    """A component's printed bodies, the bought hardware they take (item -> count) and any
    notes for the user (reported as warnings).  ``bodies[0]`` is the piece fixed to the
    input frame (what an anchor's base plate carries)."""

    bodies: list[Body]
    hardware: dict[str, int] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    bought: list[Bought] = field(default_factory=list)
    # Room the part needs around it at home, in its input frame (mm): a rigid part fused to
    # it is cut back there (a rod's cup swings on a platform's ball stud).
    keep_clear: list[Manifold] = field(default_factory=list)
    # Where (mm, in its output frame) a bracket fused onto it takes hold, if not at the
    # frame's origin: a ball's stem flange (the platform stands off on the stems).
    standoff: tuple[float, float, float] | None = None

    def add(self, item: str, count: int = 1) -> None:
        self.hardware[item] = self.hardware.get(item, 0) + count


def as_matrix(pose) -> Matrix:
    """A 4x4 pose given as 16 numbers or 4 rows."""
    return np.asarray(pose, dtype=float).reshape(4, 4)


def local_out(spec: PartSpec) -> Matrix:
    """The output frame in the input frame at home (metres), from the world poses."""
    return np.linalg.inv(as_matrix(spec.world_in)) @ as_matrix(spec.world_out)


def to_mm(pose: Matrix, mm: float) -> Matrix:
    """A pose in metres with its translation scaled to millimetres of print."""
    out = np.array(pose, dtype=float)
    out[:3, 3] *= mm
    return out
