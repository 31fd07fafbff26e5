"""What every component kind shares: declared parameters, argument checking, its ops, its
drive train and the hooks of its printed part.

A kind is one subclass of :class:`ComponentKind` in a file of its own under ``kinds/``
(found by ``kinds/__init__.py``, no list to edit); it declares its parameters, says how its
state ``S(P)`` is built from elementary ops, what drives its joints and what it prints.
Argument checking (names, bounds, flags, ``geometry=``) is common and lives here, so a new
kind needs no parser, checker or backend change.  See ``docs/design/kinds.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar, Literal

from ..diagnostics import SourceError, Span, did_you_mean
from ..frontend.limits import QUANTITIES, bounds_problem
from ..ir import Component, Op, Param
from ..runtime import hardware

if TYPE_CHECKING:  # the parts need manifold3d: imported only where a part is built
    import numpy as np

    from ..backends.parts.base import Part, PartContext, PartSpec

# How a kind's printed parts take part in the layering of ``backends/parts/stack.py``:
# ``hinge``: a turn about one axis at its input origin (the links meeting there stack in
# layers along it), ``slide``: a rail (hangs below the link carrying it when parallel to the
# hinges), ``rigid``: a bar or bracket (fused into a platform it ends on), ``free``: none.
Stacking = Literal["hinge", "slide", "rigid", "free"]

FLAGS = ("actuated", "sensed")
# `Revolute(yaw, continuous)`: a joint that turns without end (a URDF's continuous joint),
# its range one whole turn that wraps round (the default (-pi, pi) is one too, unsaid).
CONTINUOUS = "continuous"
# Keywords of coupled (mimic) joints, refused by name: the language has none.
COUPLING_WORDS = ("mimic", "multiplier", "coupled", "couple", "ratio", "follows")


def coupled_joint_message(kind: str) -> str:
    """Why a coupled joint (``q2 = k·q1 + c``) cannot be written, and what to write."""
    return (
        f"{kind}: coupled (mimic) joints, one motor driving several joints, are not in"
        " mperl; give each joint its own motor (actuated) and drive them together with"
        " robot.actuate({...}), or model a gripper's fingers as one joint after the"
        " EndEffector (a tool: actuate drives it, inverse kinematics leaves it)"
    )


UNKNOWN_LENGTH_BOUNDS = (0.01, 10.0)  # where `length=?` gives no bounds of its own


@dataclass(frozen=True)
class Arg:
    """One argument as written: ``yaw in (lo, hi)`` (bound), ``length=1`` (value),
    ``length=?`` (unknown), ``actuated`` (flag) or ``geometry="part.stl"`` (string)."""

    form: Literal["bound", "value", "unknown", "flag", "string", "vector"]
    name: str
    lo: float | None = None
    hi: float | None = None
    value: float | str | None = None
    span: Span | None = None
    # Where each number is written (the whole argument where unknown): errors point there.
    lo_span: Span | None = None
    hi_span: Span | None = None
    value_span: Span | None = None
    # `-pitch` (a bound or a positional): the joint turns about the negative axis.
    negated: bool = False


@dataclass(frozen=True)
class Static:
    """A fixed dimension with a default value."""

    default: float
    unit: Literal["rad", "m"] = "m"
    positive: bool = False


@dataclass(frozen=True)
class Dynamic:
    """A joint variable with default bounds; ``role`` fixed by the kind or set by a flag."""

    lo: float
    hi: float
    unit: Literal["rad", "m"] = "rad"
    measured: bool = False  # set by the environment, read by a sensor, never solved for
    # An angle whose range spans a turn wraps round (its ends are one pose); False where a
    # turn also moves something else (a screw's angle: a turn more is a lead further).
    periodic: bool = True


class ComponentKind:
    """Base of the component kinds.  Subclasses set the class attributes and ``ops``."""

    name: ClassVar[str]
    statics: ClassVar[dict[str, Static]] = {}
    dynamics: ClassVar[dict[str, Dynamic]] = {}
    # For Revolute/Prismatic: exactly one of these is the joint variable (default first).
    axis_choice: ClassVar[dict[str, Dynamic]] = {}
    # The joint variable's name where the axis is written as a vector (``axis=(ax, ay, az)``)
    # and its default bounds; None: the kind takes no ``axis=``.
    free_axis: ClassVar[tuple[str, Dynamic] | None] = None
    # What the chosen axis does: ``rot`` (a hinge) or ``trans`` (a slide); the index of each
    # axis name in ``axis_choice`` (yaw: 2) says along which local axis.
    motion: ClassVar[str] = "rot"
    axis_index: ClassVar[dict[str, int]] = {}
    flaggable: ClassVar[bool] = True  # whether `actuated`/`sensed` may be given
    flag_targets: ClassVar[tuple[str, ...] | None] = None  # None: the chosen axis / all dynamics
    transmits: ClassVar[str] = "generic"
    # Ball joints inside the kind: three turns about one point, as local parameter names (the
    # velocity analysis measures them by their angular velocity, not their angles' rates).
    balls: ClassVar[tuple[tuple[str, str, str], ...]] = ()
    physical: ClassVar[bool] = True
    summary: ClassVar[str] = ""
    # Where the kind is listed among the others (error messages, the README's table):
    # ascending, then by name.  A new kind can keep the default (after the built-in ones).
    order: ClassVar[int] = 1000
    colour: ClassVar[str] = "#8d939c"  # the 3-D page's colour of its printed parts

    # ---- drive train: which bus node drives or reads each flagged variable
    # The node kind of an actuated variable; None: a rotary stepper for an angle, a stepper
    # on a lead screw for a length (the hardware table's stock drives).
    actuator: ClassVar[str | None] = None
    # Whether its actuator can only pull (a cable): the cable statics' tension bounds.
    pulls_only: ClassVar[bool] = False

    # ---- printed part
    stacking: ClassVar[Stacking] = "free"
    # Whether a printed part spans its two ends (False for a cable: a bought line joins
    # them, so their distance says nothing of the size of what is printed).
    printed_span: ClassVar[bool] = True
    # Whether its printed solid (not only its placement) depends on the home configuration
    # (a rail spans its travel and home): the mass model weighs such parts per component.
    part_depends_on_home: ClassVar[bool] = False
    # Whether its part honours ``PartSpec.ends`` (its ends moved along a hinge's axis).
    reshapes_ends: ClassVar[bool] = False
    # Whether its part is a ball in a socket (a slide that feeds it ends at the socket).
    ball_socket: ClassVar[bool] = False
    # Whether its part is a pair of parallel rods whose spacing the kinematics leaves free
    # (the parts narrow it where neighbouring legs crowd each other).
    twin_rods: ClassVar[bool] = False

    def ops(self, p: dict[str, str]) -> list[Op]:
        """The component's state as ops; ``p`` maps a local parameter name to its full name."""
        raise NotImplementedError

    def node_kind(self, role: str, unit: str) -> str:
        """The bus node kind of one of its variables of ``role`` (actuated, sensed, measured)
        and ``unit`` ("rad", "m"): its drive train, from the hardware table."""
        if role == "measured":
            return "load_cell"
        if role == "sensed":
            return "rotary_encoder" if unit == "rad" else "linear_encoder"
        if self.actuator is not None:
            return self.actuator
        return "rotary_stepper" if unit == "rad" else "linear_stepper"

    @property
    def default_motor(self) -> str:
        """The stepper its parts are built around by default: the hardware table's stock
        motor of its actuator (of its first joint variable's unit where none is fixed)."""
        first = next(iter({**self.axis_choice, **self.dynamics}.values()), None)
        return hardware.stock_motor(self.node_kind("actuated", first.unit if first else "rad"))

    def part(self, spec: PartSpec, ctx: PartContext) -> Part | None:
        """Its default printed part (bodies in mm, see ``backends/parts/base.py``); None:
        nothing to print.  The base class prints a strut from input to output frame, so a
        new kind never breaks the build."""
        from ..backends.parts.generic import generic_part

        return generic_part(spec, ctx)

    # ---------------------------------------------------------------- argument checking
    def configure(self, name: str, args: list[Arg], span: Span | None) -> Component:
        """Check the arguments as written and build the component ``name``."""
        written = _Written()
        for arg in args:
            self._read(name, arg, written)
        vector = self._joint_vector(name, written, span)  # (axis= chooses its variable)
        chosen = written.chosen
        if chosen is None and self.axis_choice:
            chosen = next(iter(self.axis_choice))
        params = self._static_params(name, written, span)
        params += self._dynamic_params(name, written, chosen, span)
        full = {p.local: p.name for p in params}
        ops = self.ops(full) if vector is None else axis_ops(self.motion, full[chosen], vector)
        transmits = self.transmits
        if vector is not None and len(ops) > 1 and transmits == "position+axis":
            # An oblique hinge's axis is no axis of its frames: where loops meet there, the
            # arrivals agree up to a turn of it (a pose closure with a passive copy).
            transmits = "generic"
        attrs: dict[str, object] = {"flag": written.flag, "axis": chosen, "balls": self.balls}
        if vector is not None:
            attrs["axis_vector"] = vector
        return Component(
            name=name,
            kind=self.name,
            params=params,
            ops=ops,
            transmits=transmits,
            geometry=written.geometry,
            span=span,
            attrs=attrs,
        )

    def _accepted(self) -> set[str]:
        names = set(self.statics) | set(self.dynamics) | set(self.axis_choice)
        if self.free_axis is not None:
            names |= {"axis", self.free_axis[0]}
        return names

    def _declared(self, local: str) -> Static | Dynamic:
        if self.free_axis is not None and local == self.free_axis[0]:
            return self.free_axis[1]
        return self.statics.get(local) or self.dynamics.get(local) or self.axis_choice[local]

    def _read(self, name: str, arg: Arg, written: _Written) -> None:
        """Check one argument and note what it says in ``written``."""
        if not self._read_word(arg, written):
            self._read_parameter(name, arg, written)

    def _read_word(self, arg: Arg, written: _Written) -> bool:
        """A flag, ``continuous``, ``geometry=``, or a coupling keyword (refused); False for
        a parameter's argument."""
        if arg.form == "flag" and arg.name == CONTINUOUS and self._turns():
            written.continuous = arg.span  # `Revolute(pitch, continuous)`: a whole turn
        elif arg.form == "flag":
            written.flag = self._flag(arg, written.flag)
        elif arg.name in COUPLING_WORDS:
            raise SourceError(coupled_joint_message(self.name), arg.span)
        elif arg.name == "geometry" or arg.form == "string":
            written.geometry = self._geometry(arg)
        else:
            return False
        return True

    def _read_parameter(self, name: str, arg: Arg, written: _Written) -> None:
        """A parameter's value, bounds, ``?``, or a joint's ``axis=``."""
        accepted = self._accepted()
        if arg.name not in accepted:
            known = sorted(accepted | {"geometry"})
            raise SourceError(
                f"{self.name} has no parameter '{arg.name}'{did_you_mean(arg.name, known)}"
                f" (parameters: {', '.join(known)})",
                arg.span,
            )
        if arg.name in written.seen:
            raise SourceError(f"{self.name}.{arg.name} is given twice", arg.span)
        written.seen.add(arg.name)
        if arg.name == "axis":
            written.vector = (_unit_vector(self.name, arg), arg.span)
            return
        if arg.form == "vector":
            raise SourceError(
                f"{self.name}.{arg.name} takes one number; bounds are written"
                f" '{arg.name} in (lo, hi)'",
                arg.span,
            )
        self._choose(arg, written)
        if arg.form == "bound":
            written.bounds[arg.name] = self._bound(name, arg)
            if arg.lo_span is not None:  # written `in (lo, hi)`, not a bare axis name
                written.explicit.add(arg.name)
        elif arg.form == "unknown":
            written.values[arg.name] = self._unknown(arg)
        else:
            written.values[arg.name] = (self._value(name, arg), arg.span)

    def _turns(self) -> bool:
        """Whether its joint variable is an angle about one axis (a Revolute)."""
        return bool(self.axis_choice) and self.motion == "rot"

    def _geometry(self, arg: Arg) -> str:
        """``geometry="part.stl"``; a string anywhere else is an error."""
        if arg.name != "geometry":
            raise SourceError(f"{self.name}.{arg.name} takes a number, not a string", arg.span)
        if arg.form != "string":
            raise SourceError('geometry takes a file name: geometry="part.stl"', arg.span)
        return str(arg.value)

    def _flag(self, arg: Arg, flag: str | None) -> str:
        if arg.name not in FLAGS:
            hint = did_you_mean(arg.name, FLAGS + tuple(sorted(self._accepted())))
            raise SourceError(
                f"{self.name} takes no flag '{arg.name}' (flags: actuated, sensed){hint}",
                arg.span,
            )
        if not self.flaggable:
            raise SourceError(f"{self.name} cannot be {arg.name}", arg.span)
        if flag is not None:
            raise SourceError(
                f"{self.name} is already {flag}; give one of actuated, sensed", arg.span
            )
        return arg.name

    def _choose(self, arg: Arg, written: _Written) -> None:
        """Note the joint variable ``arg`` names (one of the axes, or the free axis')."""
        free = self.free_axis[0] if self.free_axis is not None else None
        if arg.name not in self.axis_choice and arg.name != free:
            return
        if written.chosen is not None:
            raise SourceError(
                f"{self.name} moves along one axis; '{written.chosen}' is already given",
                arg.span,
            )
        written.chosen = arg.name
        written.negated = arg.negated

    def _bound(self, name: str, arg: Arg) -> tuple[float, float, Span | None]:
        lo, hi = float(arg.lo), float(arg.hi)  # type: ignore[arg-type]
        quantity = QUANTITIES[self._declared(arg.name).unit]
        for v, where, which in ((lo, arg.lo_span, "lower"), (hi, arg.hi_span, "upper")):
            problem = quantity.problem(v)
            if problem is not None:
                raise SourceError(
                    f"the {which} bound of {name}.{arg.name}: {problem}", where or arg.span
                )
        if not lo < hi:
            raise SourceError(
                f"the lower bound of {arg.name} ({lo:g}) must be below its upper bound ({hi:g})",
                arg.span,
            )
        if arg.name not in self.statics:  # a joint's limits: a node holds them
            problem = bounds_problem(lo, hi)
            if problem is not None:
                raise SourceError(f"{name}.{arg.name}: {problem}", arg.span)
        return lo, hi, arg.span

    def _unknown(self, arg: Arg) -> tuple[None, Span | None]:
        if arg.name not in self.statics:
            raise SourceError(
                f"{self.name}.{arg.name} is a joint variable; give bounds"
                f" '{arg.name} in (lo, hi)' instead of '?'",
                arg.span,
            )
        return None, arg.span

    def _value(self, name: str, arg: Arg) -> float:
        if arg.name not in self.statics:
            raise SourceError(
                f"{self.name}.{arg.name} is a joint variable: give its bounds as"
                f" '{arg.name} in (lo, hi)'",
                arg.span,
            )
        v = float(arg.value)  # type: ignore[arg-type]
        decl = self.statics[arg.name]
        if not math.isfinite(v):
            raise SourceError(f"{self.name}.{arg.name} must be a finite number", arg.span)
        if decl.positive and v <= 0:
            raise SourceError(f"{self.name}.{arg.name} must be positive (got {v:g})", arg.span)
        problem = QUANTITIES[decl.unit].problem(v, positive=decl.positive)
        if problem is not None:
            raise SourceError(f"{name}.{arg.name}: {problem}", arg.value_span or arg.span)
        return v

    def _joint_vector(
        self, name: str, written: _Written, span: Span | None
    ) -> tuple[float, float, float] | None:
        """The joint's axis as a unit vector of its input frame where it is not one of the
        positive named axes (``axis=``, or a negated name: ``-pitch``); None otherwise."""
        free = self.free_axis[0] if self.free_axis is not None else None
        if written.vector is not None:
            vector, where = written.vector
            if written.chosen is not None and written.chosen != free:
                raise SourceError(
                    f"{self.name} with axis= names its variable '{free}'"
                    f" ({self.name}(axis=(...), {free} in (lo, hi))), not '{written.chosen}'",
                    where,
                )
            written.chosen = free
            if written.negated:  # `axis=a, -angle in ...`: about -a
                vector = (-vector[0] + 0.0, -vector[1] + 0.0, -vector[2] + 0.0)
            return vector
        if written.chosen == free and free is not None:
            raise SourceError(
                f"{name}.{free} turns about the axis given by axis=(ax, ay, az): give it", span
            )
        if written.negated and written.chosen is not None:
            unit = [0.0, 0.0, 0.0]
            unit[self.axis_index[written.chosen]] = -1.0
            return (unit[0], unit[1], unit[2])
        return None

    def _static_params(self, name: str, written: _Written, span: Span | None) -> list[Param]:
        params = []
        for local, decl in self.statics.items():
            value, pspan = written.values.get(local, (decl.default, span))
            lo, hi = -math.inf, math.inf
            if local in written.bounds:  # `length in (lo, hi)`: unknown, to be synthesised
                lo, hi, pspan = written.bounds[local]
                value = None
                if decl.positive and lo <= 0:
                    raise SourceError(
                        f"{self.name}.{local} must be positive: bound it above 0", pspan
                    )
            elif value is None:
                lo, hi = UNKNOWN_LENGTH_BOUNDS if decl.unit == "m" else (-math.pi, math.pi)
            params.append(
                Param(f"{name}.{local}", local, "static", lo, hi, value, decl.unit, pspan)
            )
        return params

    def _dynamic_params(
        self, name: str, written: _Written, chosen: str | None, span: Span | None
    ) -> list[Param]:
        dynamics = dict(self.dynamics)
        if chosen is not None:
            dynamics = {chosen: self._declared(chosen), **dynamics}  # type: ignore[dict-item]
        targets = (
            self.flag_targets
            if self.flag_targets is not None
            else tuple(d for d, decl in dynamics.items() if not decl.measured)
        )
        if written.continuous is not None and chosen is not None:
            if chosen in written.explicit:
                raise SourceError(
                    f"{name}.{chosen} is continuous (every angle): give it no bounds as well",
                    written.bounds[chosen][2],
                )
            written.bounds[chosen] = (-math.pi, math.pi, written.continuous)  # a whole turn
        params = []
        for local, decl in dynamics.items():
            lo, hi, pspan = written.bounds.get(local, (decl.lo, decl.hi, span))
            role = _role(decl, written.flag if local in targets else None)
            params.append(
                Param(f"{name}.{local}", local, role, lo, hi, None, decl.unit, pspan, decl.periodic)
            )
        return params


def _role(decl: Dynamic, flag: str | None) -> str:
    """A joint variable's role: measured by its kind, else its flag's, else passive."""
    return "measured" if decl.measured else (flag or "passive")


@dataclass
class _Written:
    """What a component's arguments say, collected by :meth:`ComponentKind._read`."""

    flag: str | None = None
    geometry: str | None = None
    chosen: str | None = None  # the joint variable of a Revolute/Prismatic
    negated: bool = False  # written `-pitch`: about the negative axis
    vector: tuple[tuple[float, float, float], Span | None] | None = None  # axis=(...)
    continuous: Span | None = None  # written `continuous`
    bounds: dict[str, tuple[float, float, Span | None]] = field(default_factory=dict)
    values: dict[str, tuple[float | None, Span | None]] = field(default_factory=dict)
    seen: set[str] = field(default_factory=set)
    explicit: set[str] = field(default_factory=set)  # bounds written `in (lo, hi)`


# An axis this close to a unit axis of the frame is that axis (a URDF's "0 -1 0" written
# with rounding): one op, and the recognisers see it as such.
AXIS_SNAP = 1e-12


def _unit_vector(kind: str, arg: Arg) -> tuple[float, float, float]:
    """``axis=(ax, ay, az)`` as a unit vector (a non-unit one is normalised)."""
    value = arg.value
    example = f"{kind}(axis=(0, 0, 1), ...)"
    if arg.form != "vector" or not isinstance(value, tuple) or len(value) != 3:
        raise SourceError(f"axis= takes three numbers, a direction: {example}", arg.span)
    v = [float(x) for x in value]
    norm = math.sqrt(sum(x * x for x in v))
    if not all(math.isfinite(x) for x in v) or not norm > 1e-9:
        raise SourceError(f"axis= must be a direction, not a zero vector: {example}", arg.span)
    return _snapped([x / norm for x in v])


def _snapped(v: list[float]) -> tuple[float, float, float]:
    """A unit axis written with rounding (within :data:`AXIS_SNAP`) is that axis."""
    for k in range(3):
        if abs(abs(v[k]) - 1.0) < AXIS_SNAP:
            v = [math.copysign(1.0, v[k]) if j == k else 0.0 for j in range(3)]
    return (v[0], v[1], v[2])


def axis_ops(motion: str, param: str, vector: tuple[float, float, float]) -> list[Op]:
    """A turn about (or a slide along) the unit ``vector`` of the input frame by ``param``:
    one op with a coefficient of ±1 along a unit axis, else ``R·M_z(param)·Rᵀ`` with ``R =
    R_z(φ)·R_y(θ)`` taking z onto the vector (four fixed turns around one motion)."""
    for k in range(3):
        if abs(vector[k]) == 1.0:
            return [Op(motion, k, param, vector[k])]  # type: ignore[arg-type]
    theta = math.acos(max(-1.0, min(1.0, vector[2])))
    phi = math.atan2(vector[1], vector[0])
    turn_in = [rot("z", const=phi)] if phi else []
    turn_out = [rot("z", const=-phi)] if phi else []
    return [
        *turn_in,
        rot("y", const=theta),
        Op(motion, 2, param),  # type: ignore[arg-type]
        rot("y", const=-theta),
        *turn_out,
    ]


def rot(
    axis: str,
    param: str | None = None,
    coeff: float = 1.0,
    const: float = 0.0,
    scale: str | None = None,
) -> Op:
    """A turn about local ``axis`` by ``coeff·[scale]·param + const`` (see :class:`Op`)."""
    return Op("rot", "xyz".index(axis), param, coeff, const, scale)


def trans(
    axis: str,
    param: str | None = None,
    coeff: float = 1.0,
    const: float = 0.0,
    scale: str | None = None,
) -> Op:
    """A slide along local ``axis`` by ``coeff·[scale]·param + const`` (see :class:`Op`)."""
    return Op("trans", "xyz".index(axis), param, coeff, const, scale)


# The axis a rotation named by its angle turns about: yaw about z, pitch about y, roll about x.
ANGLE_AXIS = {"yaw": "z", "pitch": "y", "roll": "x"}
PI = math.pi


def turn_onto(k: int, vector: tuple[float, float, float]) -> np.ndarray:
    """The 4x4 rotation taking the unit axis ``k`` of a frame onto the unit ``vector`` (the
    shortest turn; a half turn about another axis where the vector is ``-e_k``)."""
    import numpy as np  # only where a part is printed: the front end stays light

    e = np.zeros(3)
    e[k] = 1.0
    v = np.asarray(vector, dtype=float)
    c = float(e @ v)
    T = np.eye(4)
    if c < -1.0 + 1e-12:
        u = np.zeros(3)
        u[(k + 1) % 3] = 1.0
        T[:3, :3] = 2.0 * np.outer(u, u) - np.eye(3)  # a half turn about u
        return T
    w = np.cross(e, v)
    W = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    T[:3, :3] = np.eye(3) + W + W @ W / (1.0 + c)  # Rodrigues with sin = |w|, cos = c
    return T


def turned(part: Part, placement: np.ndarray) -> Part:
    """``part`` with every body and bought box turned by ``placement`` in the input frame (a
    joint's part modelled about its named axis, set about its own)."""
    for body in part.bodies:
        body.placement = placement @ body.placement
    for box in part.bought:
        box.placement = placement @ box.placement
    return part
