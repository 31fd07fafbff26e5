"""What every component kind shares: declared parameters, argument checking, and its ops.

A kind is one small subclass of :class:`ComponentKind` in a file of its own; it declares its
parameters and says how its state ``S(P)`` is built from elementary ops.  Argument checking
(names, bounds, flags, ``geometry=``) is common and lives here, so a new kind needs no parser,
checker or backend change.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Literal

from ..diagnostics import SourceError, Span, did_you_mean
from ..frontend.limits import QUANTITIES, bounds_problem
from ..ir import Component, Op, Param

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

    def ops(self, p: dict[str, str]) -> list[Op]:
        """The component's state as ops; ``p`` maps a local parameter name to its full name."""
        raise NotImplementedError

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
            params.append(Param(f"{name}.{local}", local, role, lo, hi, None, decl.unit, pspan))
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


def rot(axis: str, param: str | None = None, coeff: float = 1.0, const: float = 0.0) -> Op:
    return Op("rot", "xyz".index(axis), param, coeff, const)


def trans(axis: str, param: str | None = None, coeff: float = 1.0, const: float = 0.0) -> Op:
    return Op("trans", "xyz".index(axis), param, coeff, const)


# The axis a rotation named by its angle turns about: yaw about z, pitch about y, roll about x.
ANGLE_AXIS = {"yaw": "z", "pitch": "y", "roll": "x"}
PI = math.pi
