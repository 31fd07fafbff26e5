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
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar, Literal

from ..diagnostics import SourceError, Span, did_you_mean
from ..frontend.limits import QUANTITIES, bounds_problem
from ..ir import Component, Op, Param
from ..runtime import hardware

if TYPE_CHECKING:  # the parts need manifold3d: imported only where a part is built
    from ..backends.parts.base import Part, PartContext, PartSpec

# How a kind's printed parts take part in the layering of ``backends/parts/stack.py``:
# ``hinge``: a turn about one axis at its input origin (the links meeting there stack in
# layers along it), ``slide``: a rail (hangs below the link carrying it when parallel to the
# hinges), ``rigid``: a bar or bracket (fused into a platform it ends on), ``free``: none.
Stacking = Literal["hinge", "slide", "rigid", "free"]

FLAGS = ("actuated", "sensed")
UNKNOWN_LENGTH_BOUNDS = (0.01, 10.0)  # where `length=?` gives no bounds of its own


@dataclass(frozen=True)
class Arg:
    """One argument as written: ``yaw in (lo, hi)`` (bound), ``length=1`` (value),
    ``length=?`` (unknown), ``actuated`` (flag) or ``geometry="part.stl"`` (string)."""

    form: Literal["bound", "value", "unknown", "flag", "string"]
    name: str
    lo: float | None = None
    hi: float | None = None
    value: float | str | None = None
    span: Span | None = None
    # Where each number is written (the whole argument where unknown): errors point there.
    lo_span: Span | None = None
    hi_span: Span | None = None
    value_span: Span | None = None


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

    def _unit(self, local: str) -> str:
        """The unit of the parameter ``local`` ("m" or "rad")."""
        decl = self.statics.get(local) or self.dynamics.get(local) or self.axis_choice[local]
        return decl.unit

    # ---------------------------------------------------------------- argument checking
    def configure(self, name: str, args: list[Arg], span: Span | None) -> Component:
        """Check the arguments as written and build the component ``name``."""
        accepted = set(self.statics) | set(self.dynamics) | set(self.axis_choice)
        chosen_axis: str | None = None
        flag: str | None = None
        geometry: str | None = None
        bounds: dict[str, tuple[float, float, Span | None]] = {}
        values: dict[str, tuple[float | None, Span | None]] = {}
        seen: set[str] = set()

        for arg in args:
            if arg.form == "flag":
                if arg.name not in FLAGS:
                    hint = did_you_mean(arg.name, FLAGS + tuple(sorted(accepted)))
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
                flag = arg.name
                continue
            if arg.name == "geometry":
                if arg.form != "string":
                    raise SourceError('geometry takes a file name: geometry="part.stl"', arg.span)
                geometry = str(arg.value)
                continue
            if arg.form == "string":
                raise SourceError(f"{self.name}.{arg.name} takes a number, not a string", arg.span)
            if arg.name not in accepted:
                known = sorted(accepted | {"geometry"})
                raise SourceError(
                    f"{self.name} has no parameter '{arg.name}'{did_you_mean(arg.name, known)}"
                    f" (parameters: {', '.join(known)})",
                    arg.span,
                )
            if arg.name in seen:
                raise SourceError(f"{self.name}.{arg.name} is given twice", arg.span)
            seen.add(arg.name)
            if arg.name in self.axis_choice:
                if chosen_axis is not None:
                    raise SourceError(
                        f"{self.name} moves along one axis; '{chosen_axis}' is already given",
                        arg.span,
                    )
                chosen_axis = arg.name
            if arg.form == "bound":
                lo, hi = float(arg.lo), float(arg.hi)  # type: ignore[arg-type]
                quantity = QUANTITIES[self._unit(arg.name)]
                for v, where, which in ((lo, arg.lo_span, "lower"), (hi, arg.hi_span, "upper")):
                    problem = quantity.problem(v)
                    if problem is not None:
                        raise SourceError(
                            f"the {which} bound of {name}.{arg.name}: {problem}",
                            where or arg.span,
                        )
                if not lo < hi:
                    raise SourceError(
                        f"the lower bound of {arg.name} ({lo:g}) must be below its upper bound"
                        f" ({hi:g})",
                        arg.span,
                    )
                if arg.name not in self.statics:  # a joint's limits: a node holds them
                    problem = bounds_problem(lo, hi)
                    if problem is not None:
                        raise SourceError(f"{name}.{arg.name}: {problem}", arg.span)
                bounds[arg.name] = (lo, hi, arg.span)
            elif arg.form == "unknown":
                if arg.name not in self.statics:
                    raise SourceError(
                        f"{self.name}.{arg.name} is a joint variable; give bounds"
                        f" '{arg.name} in (lo, hi)' instead of '?'",
                        arg.span,
                    )
                values[arg.name] = (None, arg.span)
            else:  # value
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
                    raise SourceError(
                        f"{self.name}.{arg.name} must be positive (got {v:g})", arg.span
                    )
                problem = QUANTITIES[decl.unit].problem(v, positive=decl.positive)
                if problem is not None:
                    raise SourceError(f"{name}.{arg.name}: {problem}", arg.value_span or arg.span)
                values[arg.name] = (v, arg.span)

        if self.axis_choice and chosen_axis is None:
            chosen_axis = next(iter(self.axis_choice))
        params: list[Param] = []
        for local, decl in self.statics.items():
            value, pspan = values.get(local, (decl.default, span))
            lo, hi = -math.inf, math.inf
            if local in bounds:  # `length in (lo, hi)`: unknown, to be synthesised
                lo, hi, pspan = bounds[local]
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
        dynamics = dict(self.dynamics)
        if chosen_axis is not None:
            dynamics = {chosen_axis: self.axis_choice[chosen_axis], **dynamics}
        targets = (
            self.flag_targets
            if self.flag_targets is not None
            else tuple(d for d, decl in dynamics.items() if not decl.measured)
        )
        for local, decl in dynamics.items():
            lo, hi, pspan = bounds.get(local, (decl.lo, decl.hi, span))
            if decl.measured:
                role = "measured"
            elif flag is not None and local in targets:
                role = flag
            else:
                role = "passive"
            params.append(
                Param(f"{name}.{local}", local, role, lo, hi, None, decl.unit, pspan, decl.periodic)
            )
        full = {p.local: p.name for p in params}
        return Component(
            name=name,
            kind=self.name,
            params=params,
            ops=self.ops(full),
            transmits=self.transmits,
            geometry=geometry,
            span=span,
            attrs={"flag": flag, "axis": chosen_axis, "balls": self.balls},
        )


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
