"""The resolved program: plain dataclasses handed from the front end to every later stage.

The front end (``syntax`` + ``semantics``) produces a :class:`Program`; nothing after it ever
looks at source text or the AST again.  Positions survive as :class:`~.diagnostics.Span` so a
later stage (mobility, synthesis, reachability) can still point at the line responsible.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Literal

from .diagnostics import Span

Role = Literal["actuated", "sensed", "passive", "measured", "static"]
OpKind = Literal["rot", "trans"]


@dataclass(frozen=True)
class Op:
    """One elementary motion of a component's state: a rotation or translation along a local
    axis (0 = x, 1 = y, 2 = z) by ``coeff * [scale] * param + const`` (``const`` alone when
    no param).

    ``scale`` names a static parameter whose value multiplies the coefficient (a helical
    joint's slide is ``lead/2π`` times its angle: ``coeff = 1/2π``, ``scale = "H.lead"``);
    :meth:`coefficient` folds it in once the statics are known.  A component's state
    ``S(P)`` is the product of its ops, left to right.
    """

    kind: OpKind
    axis: int
    param: str | None = None
    coeff: float = 1.0
    const: float = 0.0
    scale: str | None = None

    def coefficient(self, statics: Mapping[str, float | None]) -> float:
        """``coeff`` times the value of ``scale`` (``coeff`` where there is none)."""
        if self.scale is None:
            return self.coeff
        value = statics.get(self.scale)
        if value is None:
            raise KeyError(f"{self.scale} has no value")
        return self.coeff * float(value)

    def value(self, q: float, statics: Mapping[str, float | None]) -> float:
        """The motion's amount (rad or m) where its parameter is ``q``."""
        return self.const + self.coefficient(statics) * q

    def renamed(self, rename: Mapping[str, str]) -> Op:
        """The same motion with its parameter (and scale) renamed by ``rename``."""
        return replace(
            self,
            param=rename.get(self.param, self.param) if self.param else None,
            scale=rename.get(self.scale, self.scale) if self.scale else None,
        )


@dataclass
class Param:
    """A parameter ``COMPONENT.PARAM``.

    ``role``: ``actuated`` (a motor sets it), ``sensed`` (an encoder reads it, the mechanism
    sets it), ``passive`` (the mechanism sets it, nobody reads it), ``measured`` (set by the
    environment and read by a sensor, e.g. a FlexBeam's deflection: never solved for), or
    ``static`` (a fixed dimension; ``value`` None means unknown, to be synthesised within
    ``lo``..``hi``).
    """

    name: str
    local: str
    role: Role
    lo: float
    hi: float
    value: float | None = None
    unit: Literal["rad", "m"] = "rad"
    span: Span | None = None
    # Whether an angle whose range spans a turn wraps round (False: a screw's angle).
    periodic: bool = True

    @property
    def dynamic(self) -> bool:
        return self.role != "static"


@dataclass
class Component:
    """One physical (or purely geometric) building block, a vertex of the graph."""

    name: str
    kind: str
    params: list[Param]
    ops: list[Op]
    transmits: str  # "pose" | "position" | "position+axis" | "generic" (see graph.passes.meet)
    geometry: str | None = None
    span: Span | None = None
    attrs: dict[str, object] = field(default_factory=dict)

    def param(self, local: str) -> Param:
        for p in self.params:
            if p.local == local:
                return p
        raise KeyError(local)


@dataclass
class Chain:
    """A named serial chain as written (``Arm1 = R0 -> B0 -> R1``), components in order."""

    name: str
    components: list[str]
    span: Span | None = None


@dataclass
class Anchor:
    """``Anchor(X, (x,y,z), rpy=(r,p,y))``: X's input frame is fixed in the world."""

    component: str
    position: tuple[float, float, float]
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    span: Span | None = None


@dataclass
class Home:
    """``Home(X, (x,y,z), rpy=...)``: the end effector's pose at start-up."""

    component: str
    position: tuple[float, float, float]
    rpy: tuple[float, float, float] | None = None
    span: Span | None = None


@dataclass
class Action:
    """A compile-time property or action, run as a simulation.

    ``kind``: ``TransformationMatrix``, ``Jacobian``, ``GetConstraints``, ``GetParameters``,
    ``Actuate`` (``values``: parameter name -> value) or ``Move`` (``targets``: points).
    ``system`` names the chain or system it applies to.
    """

    kind: str
    system: str
    values: dict[str, float] = field(default_factory=dict)
    targets: list[tuple[float, float, float]] = field(default_factory=list)
    span: Span | None = None


@dataclass
class Program:
    """Everything the source file says, names resolved and arguments checked."""

    path: str
    module: str
    components: dict[str, Component]  # in definition order
    edges: list[tuple[str, str]]  # (A, B): B's input frame sits on A's output frame; source order
    chains: list[Chain]
    systems: dict[str, list[str]]  # every bound chain/system name -> its component names
    anchors: list[Anchor]
    end_effector: str | None = None
    end_effector_span: Span | None = None
    # ``EndEffector(X, task=(z, roll, pitch))``: the motions the motors control, named
    # (None: chosen from the structure, ``analysis/task.py``).
    task: tuple[str, ...] | None = None
    task_span: Span | None = None
    home: Home | None = None
    actions: list[Action] = field(default_factory=list)
    options: dict[str, object] = field(default_factory=dict)  # e.g. scale, units

    def params(self) -> list[Param]:
        return [p for c in self.components.values() for p in c.params]

    def param(self, name: str) -> Param:
        component, _, local = name.rpartition(".")
        return self.components[component].param(local)
