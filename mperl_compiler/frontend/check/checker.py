"""The checker: the syntax tree of a file to a resolved :class:`~.ir.Program`.

It binds every name once, resolves names (with "did you mean"), builds components through
their kind's ``configure`` (which checks their arguments), names inline components
``CHAIN.KINDk``, collects the graph's edges in source order, expands Clone / Merge /
Decompose and user-defined components, and checks anchors, the end effector, the home pose,
properties and actions.  Errors are collected statement by statement and raised together.

Naming, beyond CONTRACT §2:

* An inline component is named after the binding it is written in: ``Leg1 = U1 ->
  Prismatic()`` gives ``Leg1.Prismatic1``; in ``S = Merge(A -> Beam(), ...)`` it is
  ``S.Beam1``.
* ``Arm2 = Clone(Arm1, ...)`` names the copy of ``C`` ``Arm2.C``.  A Clone that is not bound
  directly (``S = Merge(Arm1, Clone(Arm1, preserve=R2))``) is named like an inline component
  of kind ``Clone``: its copies are ``S.Clone1.R0``, ...
* A user component ``component Leg(L) = ...`` used as ``Leg1 = Leg(0.5)`` names what it builds
  as if its body were bound to ``Leg1`` (``Leg1.Revolute1``, ``Leg1.Beam1``; a body that is a
  single component is named ``Leg1`` itself); used inline in ``Arm = ... -> Leg(0.5)`` it is
  ``Arm.Leg1`` and its parts ``Arm.Leg1.Revolute1``, ...
* ``Program.chains`` lists every serial chain the file writes: a bound chain under its name,
  an unbound one under ``BINDING.ChainK`` (or its Clone's / instance's name).
* Components, chains and edges are only made in bindings; a statement's arguments only refer
  to what exists.

Meaning, where the contract leaves it open:

* ``Anchor(X, ...)`` of a chain anchors its head; ``EndEffector(X)`` of a chain is its tail;
  ``Home(X, ...)`` names the end effector (a chain: its tail; a system: the end effector it
  contains) and must agree with ``EndEffector``.
* ``L = 0.5`` and ``P1 = (1, 2, 0)`` bind a named number and a named point.
* ``Settings(scale=0.1, units="mm", clearance=0.3, infill=0.2, payload=0.0,
  gravity=(0, 0, -9.81), motor="nema17")`` fills ``Program.options`` (see ``SETTINGS``); the
  command line's ``--scale`` overrides it.
* ``Actuate`` values must lie within the parameter's limits; its keys are joint variables of
  the system it names.
* ``Decompose(RS)[i]`` counts from 0; see :func:`serial_chains` for the order.
"""

from __future__ import annotations

import difflib
import keyword
import re
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import PurePath

from ...components import KINDS, Arg
from ...diagnostics import SourceError, SourceErrors, Span, did_you_mean
from ...ir import Action, Anchor, Chain, Component, Home, Param, Program
from .. import ast
from ..evaluate import CONSTANTS, FUNCTIONS, describe, evaluate
from ..habits import negative_axis, urdf_habit
from ..limits import (
    ANGLE,
    LENGTH,
    MAX_COMPONENTS,
    MAX_JOINT_VARIABLES,
    MAX_NODES,
    SCALE_RANGE,
    scale_problem,
)

PROPERTIES = ("TransformationMatrix", "Jacobian", "GetConstraints", "GetParameters")
ACTIONS = ("Actuate", "Move")
STATEMENTS = ("Anchor", "EndEffector", "Home", *PROPERTIES, *ACTIONS, "Settings")
BUILDERS = ("Clone", "Merge", "Decompose")
RESERVED = frozenset(
    [*KINDS, *BUILDERS, *STATEMENTS, *FUNCTIONS, *CONSTANTS, "head", "tail", "actuated", "sensed"]
)

# Settings(...) keywords: name -> (check, description).  The command line overrides them.
SETTINGS: dict[str, tuple[Callable[[object], bool], str]] = {
    "scale": (
        lambda v: isinstance(v, float) and scale_problem(v) is None,
        f"a number from {SCALE_RANGE[0]:g} to {SCALE_RANGE[1]:g} (the printed size of one metre)",
    ),
    "units": (lambda v: v in ("m", "cm", "mm"), 'one of "m", "cm", "mm"'),
    # The printed parts and the statics (issue 17): millimetres of print between moving
    # parts; the slicer's infill share; kilograms at the end effector; m/s² in the world.
    "clearance": (
        lambda v: isinstance(v, float) and 0.0 <= v <= 2.0,
        "a gap in millimetres from 0 to 2",
    ),
    "infill": (lambda v: isinstance(v, float) and 0.0 <= v <= 1.0, "a share from 0 to 1"),
    "payload": (
        lambda v: isinstance(v, float) and 0.0 <= v <= 100.0,
        "a mass in kilograms from 0 to 100",
    ),
    "motor": (
        lambda v: v in ("28byj48", "nema17"),
        'a stepper of the hardware table, "28byj48" or "nema17"',
    ),
    "gravity": (
        lambda v: isinstance(v, tuple) and len(v) == 3 and sum(g * g for g in v) <= 100.0**2,
        "three accelerations (x, y, z) in m/s², at most 100 in all",
    ),
}


def module_name(path: str) -> str:
    """The controller's module name: the file's stem, every character that is not a letter,
    digit or ``_`` replaced by ``_`` (CONTRACT §3); prefixed with ``_`` where that would still
    not be an importable name (it starts with a digit, is empty, or is a Python keyword), and
    suffixed with ``_robot`` where it would shadow a module the controller imports (a
    standard-library module, numpy, pyserial's ``serial``: ``math.mperl`` -> ``math_robot``)."""
    stem = PurePath(path).name
    if stem.endswith(".mperl"):
        stem = stem[: -len(".mperl")]
    elif "." in stem[1:]:
        stem = stem.rsplit(".", 1)[0]
    name = re.sub(r"[^A-Za-z0-9_]", "_", stem)
    if not name or name[0].isdigit() or keyword.iskeyword(name):
        name = "_" + name
    if name in sys.stdlib_module_names or name in ("numpy", "serial"):
        name += "_robot"
    return name


# ---------------------------------------------------------------- values
@dataclass(eq=False)
class _ChainRec:
    """A serial chain inside a value; ``recorded`` once it is listed in ``Program.chains``
    (or when it needs no listing: a single component, a Decompose result)."""

    components: list[str]
    span: Span | None
    name: str | None = None
    hint: str | None = None
    recorded: bool = False


@dataclass(eq=False)
class Structure:
    """A component, a chain or a system: its vertices, edges and serial chains."""

    components: list[str]
    edges: list[tuple[str, str]]
    chains: list[_ChainRec]
    label: str
    decomposed: bool = False

    @property
    def serial(self) -> bool:
        return len(self.chains) == 1 and len(self.chains[0].components) == len(self.components)

    @property
    def single(self) -> str | None:
        return self.components[0] if len(self.components) == 1 else None

    @property
    def head(self) -> str:
        return self.chains[0].components[0]

    @property
    def tail(self) -> str:
        return self.chains[0].components[-1]


@dataclass(eq=False)
class UserComponent:
    node: ast.ComponentDef
    defaults: dict[str, float]


UNKNOWN = object()  # the value of `?`
POISON = object()  # a name whose definition failed: using it reports nothing more


class _TooLarge(Exception):
    """Past a size limit: checking stops at once, with this one error."""

    def __init__(self, error: SourceError):
        super().__init__(error.message)
        self.error = error


class _Poisoned(Exception):
    """Raised on use of a poisoned name; the statement is dropped without a second error."""


@dataclass
class _Scope:
    """Where inline things are named: after ``prefix`` (a binding or an instance); None in a
    statement, where nothing may be made.  ``params``: a user component's parameters."""

    prefix: str | None
    params: dict[str, float] = field(default_factory=dict)
    owner: str | None = None
    counters: dict[str, int] = field(default_factory=dict)

    def fresh(self, kind: str, span: Span | None) -> str:
        if self.prefix is None:
            raise SourceError(
                f"{kind}(...) makes something new; give it a name first (X = {kind}(...))"
                " and use the name here",
                span,
            )
        self.counters[kind] = self.counters.get(kind, 0) + 1
        return f"{self.prefix}.{kind}{self.counters[kind]}"


def _describe_value(value: object) -> str:
    if isinstance(value, float):
        return f"the number {value:g}"
    if isinstance(value, tuple):
        return f"a tuple of {len(value)}"
    if isinstance(value, str):
        return "a string"
    if value is UNKNOWN:
        return "'?'"
    if isinstance(value, UserComponent):
        return f"the component definition '{value.node.name}'"
    if isinstance(value, Structure):
        return f"'{value.label}'"
    return "something else"


def _suggest(name: str, candidates: list[str]) -> str:
    """did_you_mean, a little more willing for short names (R1 for R0, B2 for B1)."""
    hint = did_you_mean(name, candidates)
    if hint or len(name) > 3:
        return hint
    close = difflib.get_close_matches(name, candidates, n=1, cutoff=0.5)
    return f"; did you mean '{close[0]}'?" if close else ""


# ---------------------------------------------------------------- serial chains
def serial_chains(components: list[str], edges: list[tuple[str, str]]) -> list[list[str]]:
    """The serial chains of a system: paths that together cover every edge and vertex.

    Paths are found in source order: the first edge not yet covered is extended backwards to
    a vertex with no incoming edge and forwards to one with no outgoing edge, preferring
    edges not yet covered.  So each chain of a parallel robot runs from its base to the end
    effector (the dual SCARA gives its two arms), and trees give one chain per branch.
    """
    inside = set(components)
    succ: dict[str, list[str]] = {c: [] for c in components}
    pred: dict[str, list[str]] = {c: [] for c in components}
    for u, v in edges:
        if u in inside and v in inside:
            succ[u].append(v)
            pred[v].append(u)
    covered: set[tuple[str, str]] = set()
    chains: list[list[str]] = []

    def extend(start: str, nexts: dict[str, list[str]], forward: bool) -> list[str]:
        path, seen, at = [], {start}, start
        while True:
            options = [n for n in nexts[at] if n not in seen]
            fresh = [n for n in options if ((at, n) if forward else (n, at)) not in covered]
            if not options:
                return path
            at = (fresh or options)[0]
            seen.add(at)
            path.append(at)

    for u, v in edges:
        if u not in inside or v not in inside or (u, v) in covered:
            continue
        before = extend(u, pred, forward=False)
        after = extend(v, succ, forward=True)
        path = [*reversed(before), u, v, *after]
        covered.update(pairwise(path))
        chains.append(path)
    on_a_chain = {c for chain in chains for c in chain}
    chains += [[c] for c in components if c not in on_a_chain]
    return chains


# ---------------------------------------------------------------- the checker
class Checker:
    """Resolve one module; use :func:`resolve`."""

    def __init__(self, module: ast.Module, path: str, source: str):
        self.module = module
        self.path = path
        self.source = source
        self.env: dict[str, object] = {}
        self.bound_at: dict[str, Span] = {}
        self.binds_later: dict[str, Span] = {}
        self.components: dict[str, Component] = {}
        self.recipes: dict[str, tuple[str, list[Arg]]] = {}
        self.edges: dict[tuple[str, str], Span | None] = {}
        self.chains: list[Chain] = []
        self.systems: dict[str, list[str]] = {}
        self.anchors: list[Anchor] = []
        self.end_effector: str | None = None
        self.end_effector_span: Span | None = None
        self.home: tuple[Structure, tuple[float, float, float], tuple | None, Span] | None = None
        self.home_ir: Home | None = None
        self.actions: list[Action] = []
        self.options: dict[str, object] = {}
        self.option_spans: dict[str, Span] = {}
        self.expanding: list[str] = []  # user components being built (to refuse recursion)
        self.errors: list[SourceError] = []
        self.joint_count = 0  # joint variables and bus nodes so far (see count_sizes)
        self.node_count = 0

    # ------------------------------------------------------------ driver
    def run(self) -> Program:
        for statement in self.module.statements:
            if isinstance(statement, (ast.Binding, ast.ComponentDef)):
                self.binds_later.setdefault(statement.name, statement.name_span)
        for statement in self.module.statements:
            try:
                self.statement(statement)
            except _TooLarge as stop:
                raise SourceErrors([*self.errors, stop.error]) from None
            except SourceError as error:
                self.errors.append(error)
                self.poison(statement)
            except SourceErrors as errors:
                self.errors.extend(errors.errors)
                self.poison(statement)
            except _Poisoned:
                self.poison(statement)
            except RecursionError:
                self.errors.append(
                    SourceError("this statement is nested too deeply", statement.span)
                )
                self.poison(statement)
        for check in (self.check_cycles, self.resolve_home):
            try:
                check()
            except SourceError as error:
                self.errors.append(error)
        if self.errors:
            raise SourceErrors(self.errors)
        return Program(
            path=self.path,
            module=module_name(self.path),
            components=self.components,
            edges=list(self.edges),
            chains=self.chains,
            systems=self.systems,
            anchors=self.anchors,
            end_effector=self.end_effector,
            end_effector_span=self.end_effector_span,
            home=self.home_ir,
            actions=self.actions,
            options=self.options,
        )

    def poison(self, statement: ast.Statement) -> None:
        if isinstance(statement, (ast.Binding, ast.ComponentDef)):
            self.env.setdefault(statement.name, POISON)

    def text(self, node: ast.Node) -> str:
        return self.source[node.start : node.end]

    # ------------------------------------------------------------ statements
    def statement(self, statement: ast.Statement) -> None:
        if isinstance(statement, ast.Binding):
            self.check_bindable(statement.name, statement.name_span)
            scope = _Scope(statement.name)
            value = self.value(statement.value, scope, direct=statement.name)
            self.bind(statement, value, scope)
        elif isinstance(statement, ast.ComponentDef):
            self.define(statement)
        elif isinstance(statement, ast.CallStatement):
            self.call_statement(statement.call)

    def check_bindable(self, name: str, span: Span) -> None:
        if name in RESERVED:
            raise SourceError(f"'{name}' is a built-in name; choose another name", span)
        if name in self.bound_at:
            raise SourceError(
                f"'{name}' is already bound at line {self.bound_at[name].line}; a name is bound"
                " once",
                span,
            )
        self.bound_at[name] = span

    def bind(self, statement: ast.Binding, value: object, scope: _Scope) -> None:
        name = statement.name
        if isinstance(value, Structure):
            self.finalize(value, scope, direct=name)
            if value.single is None:  # a chain or system, not a component or its alias
                self.systems.setdefault(name, list(value.components))
        elif isinstance(value, float) or (
            isinstance(value, tuple) and all(isinstance(v, float) for v in value)
        ):
            pass  # a named number or point
        elif isinstance(value, UserComponent):
            raise SourceError(
                f"'{value.node.name}' is a component definition; make one with"
                f" {value.node.name}(...)",
                statement.value.span,
            )
        else:
            raise SourceError(
                f"a name stands for a component, a chain, a system, a number or a point;"
                f" not {_describe_value(value)}",
                statement.value.span,
            )
        self.env[name] = value

    def define(self, node: ast.ComponentDef) -> None:
        self.check_bindable(node.name, node.name_span)
        defaults: dict[str, float] = {}
        seen: set[str] = set()
        for param in node.params:
            if param.name in RESERVED:
                raise SourceError(f"'{param.name}' is a built-in name; choose another", param.span)
            if param.name in seen:
                raise SourceError(f"'{param.name}' is listed twice", param.span)
            seen.add(param.name)
            if param.default is not None:
                defaults[param.name] = self.number(param.default, _Scope(None))
        self.env[node.name] = UserComponent(node, defaults)

    def call_statement(self, call: ast.Call) -> None:
        handler = {
            "Anchor": self.st_anchor,
            "EndEffector": self.st_end_effector,
            "Home": self.st_home,
            "Actuate": self.st_actuate,
            "Move": self.st_move,
            "Settings": self.st_settings,
        }.get(call.func)
        if call.func in PROPERTIES:
            handler = self.st_property
        if handler is not None:
            handler(call)
            return
        if (
            call.func in KINDS
            or call.func in BUILDERS
            or isinstance(self.env.get(call.func), UserComponent)
        ):
            raise SourceError(
                f"{call.func}(...) makes a component or system; bind it to a name:"
                f" X = {call.func}(...)",
                call.func_span,
            )
        raise SourceError(
            f"unknown statement '{call.func}'{did_you_mean(call.func, STATEMENTS)}"
            f" (statements: {', '.join(STATEMENTS)})",
            call.func_span,
        )

    def signature(
        self,
        call: ast.Call,
        usage: str,
        count: tuple[int, int | None],
        keywords: tuple[str, ...] = (),
    ) -> tuple[list[ast.Expr], dict[str, ast.Keyword]]:
        """The positional and keyword arguments of a statement or builder, checked."""
        positional: list[ast.Expr] = []
        named: dict[str, ast.Keyword] = {}
        for arg in call.args:
            if isinstance(arg, ast.Positional):
                if named:
                    raise SourceError(
                        f"a positional argument after a keyword; usage: {usage}", arg.span
                    )
                positional.append(arg.value)
            elif isinstance(arg, ast.Keyword) and arg.name in keywords:
                if arg.name in named:
                    raise SourceError(f"'{arg.name}' is given twice", arg.span)
                named[arg.name] = arg
            else:
                hint = did_you_mean(arg.name, keywords)
                raise SourceError(
                    f"{call.func} has no option '{arg.name}'{hint}; usage: {usage}", arg.span
                )
        low, high = count
        if len(positional) < low or (high is not None and len(positional) > high):
            raise SourceError(f"usage: {usage}", call.span)
        return positional, named

    def st_anchor(self, call: ast.Call) -> None:
        usage = "Anchor(X, (x, y, z)) or Anchor(X, (x, y, z), rpy=(r, p, y))"
        (target, where), named = self.signature(call, usage, (2, 2), ("rpy",))
        scope = _Scope(None)
        component = self.component_of(target, scope, "head")
        position = self.point(where, scope, "a position")
        rpy = self.point(named["rpy"].value, scope, "rpy") if "rpy" in named else (0.0, 0.0, 0.0)
        for anchor in self.anchors:
            if anchor.component == component:
                raise SourceError(
                    f"'{component}' is already anchored at line {anchor.span.line}", target.span
                )
        self.anchors.append(Anchor(component, position, rpy, call.span))

    def st_end_effector(self, call: ast.Call) -> None:
        (target,), _ = self.signature(call, "EndEffector(X)", (1, 1))
        component = self.component_of(target, _Scope(None), "tail")
        if self.end_effector is not None:
            raise SourceError(
                f"the end effector is already '{self.end_effector}' (line"
                f" {self.end_effector_span.line}); a robot has one",
                call.span,
            )
        self.end_effector, self.end_effector_span = component, call.span

    def st_home(self, call: ast.Call) -> None:
        usage = "Home(X, (x, y, z)) or Home(X, (x, y, z), rpy=(r, p, y))"
        (target, where), named = self.signature(call, usage, (2, 2), ("rpy",))
        scope = _Scope(None)
        structure = self.structure(target, scope, "Home")
        position = self.point(where, scope, "a position")
        rpy = self.point(named["rpy"].value, scope, "rpy") if "rpy" in named else None
        if self.home is not None:
            raise SourceError(
                f"the home pose is already given at line {self.home[3].line}", call.span
            )
        self.home = (structure, position, rpy, call.span)

    def st_property(self, call: ast.Call) -> None:
        (target,), _ = self.signature(call, f"{call.func}(RS)", (1, 1))
        scope = _Scope(None)
        structure = self.structure(target, scope, call.func)
        self.actions.append(Action(call.func, self.system_name(target, structure), span=call.span))

    def st_actuate(self, call: ast.Call) -> None:
        usage = "Actuate(RS, {R0.yaw: 0.3, ...})"
        (target, table), _ = self.signature(call, usage, (2, 2))
        scope = _Scope(None)
        structure = self.structure(target, scope, "Actuate")
        if not isinstance(table, ast.Table):
            raise SourceError(
                f"Actuate takes a table of parameter values; usage: {usage}", table.span
            )
        values: dict[str, float] = {}
        for pair in table.items:
            param = self.parameter(pair.key, structure, scope)
            if param.name in values:
                raise SourceError(f"'{param.name}' is given twice", pair.key.span)
            value = self.number(pair.value, scope)
            if not param.lo <= value <= param.hi:
                raise SourceError(
                    f"{value:g} is outside the limits of {param.name} ({param.lo:g} to"
                    f" {param.hi:g})",
                    pair.value.span,
                )
            values[param.name] = value
        system = self.system_name(target, structure)
        self.actions.append(Action("Actuate", system, values=values, span=call.span))

    def st_move(self, call: ast.Call) -> None:
        usage = "Move(RS, (x, y, z)) or Move(RS, P1, P2, ...)"
        (target, *points), _ = self.signature(call, usage, (2, None))
        scope = _Scope(None)
        structure = self.structure(target, scope, "Move")
        targets = [self.point(p, scope, "a target") for p in points]
        system = self.system_name(target, structure)
        self.actions.append(Action("Move", system, targets=targets, span=call.span))

    def st_settings(self, call: ast.Call) -> None:
        scope = _Scope(None)
        for arg in call.args:
            if not isinstance(arg, ast.Keyword):
                raise SourceError('usage: Settings(scale=0.1, units="mm")', arg.span)
            if arg.name not in SETTINGS:
                raise SourceError(
                    f"unknown setting '{arg.name}'{did_you_mean(arg.name, SETTINGS)}"
                    f" (settings: {', '.join(SETTINGS)})",
                    arg.name_span,
                )
            if arg.name in self.option_spans:
                raise SourceError(
                    f"'{arg.name}' is already set at line {self.option_spans[arg.name].line}",
                    arg.span,
                )
            value: object
            if isinstance(arg.value, ast.String):
                value = arg.value.value
            elif isinstance(arg.value, ast.Tuple):  # gravity=(0, 0, -9.81)
                value = tuple(self.number(item, scope) for item in arg.value.items)
            else:
                value = self.number(arg.value, scope)
            check, wanted = SETTINGS[arg.name]
            if not check(value):
                raise SourceError(f"{arg.name} must be {wanted}", arg.value.span)
            self.options[arg.name] = value
            self.option_spans[arg.name] = arg.span

    # ------------------------------------------------------------ statement helpers
    def component_of(self, node: ast.Expr, scope: _Scope, end: str) -> str:
        """The component an Anchor (a chain's head) or EndEffector (its tail) refers to."""
        structure = self.structure(node, scope, "Anchor" if end == "head" else "EndEffector")
        if structure.single is not None:
            return structure.single
        if structure.serial:
            return structure.head if end == "head" else structure.tail
        raise SourceError(
            f"'{structure.label}' has {len(structure.chains)} chains; name one component"
            f" (for example {structure.label}.{end} of one of its chains)",
            node.span,
        )

    def point(self, node: ast.Expr, scope: _Scope, what: str) -> tuple[float, float, float]:
        if isinstance(node, ast.Tuple):
            values = tuple(self.number(item, scope) for item in node.items)
            spans = [item.span for item in node.items]
        elif isinstance(node, ast.Name) and isinstance(self.env.get(node.id), tuple):
            values = self.env[node.id]  # type: ignore[assignment]
            spans = [node.span] * len(values)
        else:
            raise SourceError(f"expected {what} (x, y, z), found {describe(node)}", node.span)
        if len(values) != 3:
            axes = "(roll, pitch, yaw) angles" if what == "rpy" else "coordinates (x, y, z)"
            raise SourceError(f"{what} has three {axes}, not {len(values)}", node.span)
        quantity = ANGLE if what == "rpy" else LENGTH
        for value, where in zip(values, spans):
            if not isinstance(value, float):
                raise SourceError(f"{what} holds numbers, not {_describe_value(value)}", where)
            problem = quantity.problem(value)
            if problem is not None:
                raise SourceError(f"{what}: {problem}", where)
        return values  # type: ignore[return-value]

    def parameter(self, key: ast.Expr, structure: Structure, scope: _Scope) -> Param:
        """The parameter a key of an Actuate table names: ``R0.yaw``, ``Arm2.R0.yaw``."""
        text = ast.dotted(key)
        if text is None or "." not in text:
            raise SourceError("a parameter is named COMPONENT.PARAM, for example R0.yaw", key.span)
        every = {p.name: p for c in self.components.values() for p in c.params}
        param = every.get(text)
        if param is None and isinstance(key, ast.Attribute):
            # The component may be written as an expression: Arm2.head.yaw
            try:
                owner = self.structure(key.value, scope, "a parameter")
            except (SourceError, _Poisoned):
                owner = None
            if owner is not None and owner.single is not None:
                param = every.get(f"{owner.single}.{key.attr}")
        if param is None:
            raise SourceError(f"unknown parameter '{text}'{did_you_mean(text, every)}", key.span)
        owner_name = param.name.rpartition(".")[0]
        if owner_name not in structure.components:
            raise SourceError(f"'{param.name}' is not a parameter of '{structure.label}'", key.span)
        if not param.dynamic:
            joints = [
                p.name for c in structure.components for p in self.components[c].params if p.dynamic
            ]
            example = f" (such as {joints[0]})" if joints else ""
            raise SourceError(
                f"'{param.name}' is a fixed dimension; Actuate sets joint variables{example}",
                key.span,
            )
        return param

    def system_name(self, node: ast.Expr, structure: Structure) -> str:
        """The name an action refers to its system by; unnamed ones are listed by their text."""
        name = node.id if isinstance(node, ast.Name) else self.text(node)
        self.systems.setdefault(name, list(structure.components))
        return name

    # ------------------------------------------------------------ expressions
    def value(self, node: ast.Expr, scope: _Scope, direct: str | None = None) -> object:
        """The value of an expression: a float, a tuple, a string, UNKNOWN, a Structure or a
        UserComponent.  ``direct`` is the name it is bound to when it is the whole binding."""
        if isinstance(node, (ast.Number, ast.BinOp, ast.UnaryOp)):
            return self.number(node, scope)
        if isinstance(node, ast.Name):
            return self.name(node, scope)
        if isinstance(node, ast.Call):
            return self.call(node, scope, direct)
        if isinstance(node, ast.ChainExpr):
            return self.chain(node, scope, direct)
        if isinstance(node, ast.Attribute):
            return self.attribute(node, scope)
        if isinstance(node, ast.Index):
            return self.index(node, scope)
        if isinstance(node, ast.Tuple):
            return tuple(self.value(item, scope) for item in node.items)
        if isinstance(node, ast.String):
            return node.value
        if isinstance(node, ast.Unknown):
            raise SourceError(
                "'?' stands for an unknown dimension, as in Beam(length=?)", node.span
            )
        if isinstance(node, ast.Table):
            raise SourceError(
                "a {...} table only gives the values of Actuate(RS, {...})", node.span
            )
        raise SourceError("this cannot be evaluated", node.span)  # pragma: no cover

    def number(self, node: ast.Expr, scope: _Scope) -> float:
        return evaluate(node, lambda name: self.number_named(name, scope))

    def number_named(self, node: ast.Name, scope: _Scope) -> float:
        if node.id in scope.params:
            return scope.params[node.id]
        value = self.env.get(node.id)
        if isinstance(value, float):
            return value
        if value is POISON:
            raise _Poisoned(node.id)
        if value is None:
            raise self.unknown_name(node, scope)
        raise SourceError(f"'{node.id}' is {_describe_value(value)}, not a number", node.span)

    def name(self, node: ast.Name, scope: _Scope) -> object:
        if node.id in CONSTANTS:
            return CONSTANTS[node.id]
        if node.id in scope.params:
            return scope.params[node.id]
        value = self.env.get(node.id)
        if value is POISON:
            raise _Poisoned(node.id)
        if value is None:
            raise self.unknown_name(node, scope)
        if isinstance(value, UserComponent):
            raise SourceError(
                f"'{node.id}' is a component definition; make one with {node.id}(...)", node.span
            )
        if scope.owner is not None and isinstance(value, Structure):
            raise SourceError(
                f"a component definition makes new parts; '{node.id}' is made outside"
                f" '{scope.owner}' (pass numbers as parameters instead)",
                node.span,
            )
        return value

    def unknown_name(self, node: ast.Name, scope: _Scope) -> SourceError:
        name = node.id
        later = self.binds_later.get(name)
        if later is not None and (later.line, later.column) > (node.span.line, node.span.column):
            return SourceError(
                f"'{name}' is used before it is bound (at line {later.line})", node.span
            )
        if name in KINDS or name in BUILDERS:
            return SourceError(
                f"'{name}' is a component kind; write {name}(...) to make one", node.span
            )
        if name in FUNCTIONS:
            return SourceError(f"'{name}' is a function; write {name}(...)", node.span)
        if name in STATEMENTS:
            return SourceError(f"'{name}' is a statement of its own, not a value", node.span)
        candidates = [n for n, v in self.env.items() if v is not POISON] + list(scope.params)
        return SourceError(f"'{name}' is not defined{_suggest(name, candidates)}", node.span)

    def structure(self, node: ast.Expr, scope: _Scope, role: str) -> Structure:
        """A value that must be a component, chain or system."""
        value = self.value(node, scope)
        if not isinstance(value, Structure):
            raise SourceError(
                f"{role} takes a component, chain or system, not {_describe_value(value)}",
                node.span,
            )
        return value

    def single(self, name: str, span: Span | None = None) -> Structure:
        return Structure([name], [], [_ChainRec([name], span, name, recorded=True)], name)

    def call(self, node: ast.Call, scope: _Scope, direct: str | None) -> object:
        func = node.func
        if func in FUNCTIONS:
            return self.number(node, scope)
        if func in KINDS:
            return self.make_component(node, scope, direct)
        if func == "Clone":
            return self.clone(node, scope, direct)
        if func == "Merge":
            return self.merge(node, scope, direct)
        if func == "Decompose":
            return self.decompose(node, scope, direct)
        definition = self.env.get(func)
        if isinstance(definition, UserComponent):
            return self.instantiate(definition, node, scope, direct)
        if definition is POISON:
            raise _Poisoned(func)
        if func in STATEMENTS:
            raise SourceError(f"{func}(...) is a statement of its own, not a value", node.func_span)
        if definition is not None:
            raise SourceError(
                f"'{func}' is {_describe_value(definition)}; it cannot be called", node.func_span
            )
        users = [n for n, v in self.env.items() if isinstance(v, UserComponent)]
        known = [*KINDS, *users, *BUILDERS]
        hint = did_you_mean(func, [*known, *FUNCTIONS])
        raise SourceError(
            f"unknown component kind '{func}'{hint} (kinds: {', '.join([*KINDS, *users])})",
            node.func_span,
        )

    def make_component(self, node: ast.Call, scope: _Scope, direct: str | None) -> Structure:
        kind = KINDS[node.func]
        habit = urdf_habit(node, lambda expr: self.number(expr, scope))
        if habit is not None:  # axis=, xyz=, rpy=, limit=: say what MPERL writes instead
            raise habit
        for arg in node.args:  # Revolute(-pitch): a negative axis, as URDF writes it
            if isinstance(arg, ast.Positional):
                negated = negative_axis(arg.value, node.func, node)
                if negated is not None:
                    raise negated
        args = [self.argument(arg, node.func, scope) for arg in node.args]
        name = direct or scope.fresh(node.func, node.span)
        self.add_component(kind.configure(name, args, node.span), node.func, args)
        return self.single(name, node.span)

    def add_component(self, component: Component, kind: str, args: list[Arg]) -> None:
        if component.name in self.components:
            raise SourceError(
                f"the name '{component.name}' is already taken by a component made earlier",
                component.span,
            )
        self.components[component.name] = component
        self.recipes[component.name] = (kind, args)
        self.count_sizes(component)

    def count_sizes(self, component: Component) -> None:
        """Stop at the component that takes the program past a size limit (``limits``):
        raised as a fatal error, so that a file of 10,000 components is answered at once."""
        self.joint_count += sum(p.dynamic for p in component.params)
        self.node_count += sum(
            p.role in ("actuated", "sensed", "measured") for p in component.params
        )
        problem = None
        if len(self.components) > MAX_COMPONENTS:
            problem = f"this is component {len(self.components):,}; a robot has at most {MAX_COMPONENTS:,}"
        elif self.joint_count > MAX_JOINT_VARIABLES:
            problem = (
                f"this takes the robot to {self.joint_count:,} joint variables; the solvers take"
                f" at most {MAX_JOINT_VARIABLES:,}"
            )
        elif self.node_count > MAX_NODES:
            problem = (
                f"this is the robot's motor or sensor number {self.node_count}, but the bus"
                f" addresses only {MAX_NODES} nodes (1 to {MAX_NODES}; 0 is broadcast, 127 the host)"
            )
        if problem is not None:
            raise _TooLarge(SourceError(problem, component.span))

    def argument(self, arg: ast.Argument, kind: str, scope: _Scope) -> Arg:
        """One argument of a component as written, for the kind's ``configure`` to check."""
        if isinstance(arg, ast.Positional):
            node = arg.value
            if isinstance(node, ast.Name):
                axis = KINDS[kind].axis_choice.get(node.id)
                if axis is not None:  # `Revolute(pitch)`: that axis, with its default bounds
                    return Arg("bound", node.id, axis.lo, axis.hi, span=arg.span)
                return Arg("flag", node.id, span=arg.span)
            raise SourceError(
                f"{kind} takes named arguments (such as length=1 or yaw in (lo, hi)) and flags"
                f" (actuated, sensed), not {describe(node)}",
                arg.span,
            )
        if isinstance(arg, ast.Keyword):
            node = arg.value
            if isinstance(node, ast.Unknown):
                return Arg("unknown", arg.name, span=arg.span)
            if isinstance(node, ast.String):
                return Arg("string", arg.name, value=node.value, span=arg.span)
            if isinstance(node, ast.Tuple):
                raise SourceError(
                    f"{kind}.{arg.name} takes one number; bounds are written"
                    f" '{arg.name} in (lo, hi)'",
                    node.span,
                )
            value = self.number(node, scope)
            return Arg("value", arg.name, value=value, span=arg.span, value_span=node.span)
        assert isinstance(arg, ast.Bound)
        value = (
            self.value(arg.value, scope) if isinstance(arg.value, (ast.Tuple, ast.Name)) else None
        )
        if not (
            isinstance(value, tuple)
            and len(value) == 2
            and all(isinstance(v, float) for v in value)
        ):
            raise SourceError(f"bounds are two numbers: '{arg.name} in (lo, hi)'", arg.value.span)
        if isinstance(arg.value, ast.Tuple):
            lo_span, hi_span = arg.value.items[0].span, arg.value.items[1].span
        else:  # a named pair: point at the name
            lo_span = hi_span = arg.value.span
        return Arg(
            "bound", arg.name, value[0], value[1], span=arg.span, lo_span=lo_span, hi_span=hi_span
        )

    # ------------------------------------------------------------ chains and systems
    def edge(self, a: str, b: str, span: Span | None) -> None:
        self.edges.setdefault((a, b), span)

    def chain(self, node: ast.ChainExpr, scope: _Scope, direct: str | None) -> Structure:
        if scope.prefix is None:
            raise SourceError(
                "a chain makes new connections; bind it to a name first"
                " (Arm = A -> B) and use the name here",
                node.span,
            )
        parts: list[Structure] = []
        for item in node.items:
            part = self.structure(item, scope, "a chain")
            if not part.serial:
                raise SourceError(
                    f"'{part.label}' is a system of {len(part.chains)} chains; a chain joins"
                    f" components and serial chains (use {part.label}.head, .tail or"
                    f" Decompose({part.label})[i])",
                    item.span,
                )
            parts.append(part)
        components = list(parts[0].chains[0].components)
        seen = set(components)  # (a list's membership per part was quadratic in a long chain)
        edges = list(parts[0].edges)
        for arrow, part in zip(node.arrows, parts[1:]):
            a, b = components[-1], part.head
            again = next((c for c in part.chains[0].components if c in seen), None)
            if again is not None:
                raise SourceError(
                    f"this chain passes through '{again}' twice, which makes a cycle", arrow
                )
            self.edge(a, b, arrow)
            edges += [*part.edges, (a, b)]
            components += part.chains[0].components
            seen.update(part.chains[0].components)
        label = direct or self.text(node)
        return Structure(components, edges, [_ChainRec(components, node.span)], label)

    def finalize(self, value: Structure, scope: _Scope, direct: str | None = None) -> None:
        """Give the chains written inside ``value`` their names and list them in the program."""
        for rec in value.chains:
            if rec.recorded:
                continue
            rec.recorded = True
            if rec.hint is not None:
                rec.name = rec.hint
            elif direct is not None and value.serial:
                rec.name = direct
            else:
                rec.name = scope.fresh("Chain", rec.span)
            if len(rec.components) >= 2:
                self.chains.append(Chain(rec.name, list(rec.components), rec.span))
                self.systems.setdefault(rec.name, list(rec.components))

    def clone(self, node: ast.Call, scope: _Scope, direct: str | None) -> Structure:
        usage = "Clone(RS) or Clone(RS, preserve=C) or Clone(RS, preserve=(C1, C2))"
        (target,), named = self.signature(node, usage, (1, 1), ("preserve",))
        source = self.structure(target, scope, "Clone")
        self.finalize(source, scope)
        preserved: list[str] = []
        if "preserve" in named:
            keep = named["preserve"].value
            for item in keep.items if isinstance(keep, ast.Tuple) else [keep]:
                part = self.structure(item, scope, "preserve")
                if part.single is None:
                    raise SourceError("preserve lists components, not chains", item.span)
                if part.single not in source.components:
                    raise SourceError(f"'{part.single}' is not part of '{source.label}'", item.span)
                preserved.append(part.single)
        prefix = direct or scope.fresh("Clone", node.span)
        copy = {c: c if c in preserved else f"{prefix}.{c}" for c in source.components}
        for original in source.components:
            if original in preserved:
                continue
            kind, args = self.recipes[original]
            self.add_component(KINDS[kind].configure(copy[original], args, node.span), kind, args)
        edges = [(copy[u], copy[v]) for u, v in source.edges]
        for u, v in edges:
            self.edge(u, v, node.span)
        several = len(source.chains) > 1
        chains = [
            _ChainRec(
                [copy[c] for c in rec.components],
                node.span,
                hint=f"{prefix}.{rec.name}" if several else prefix,
            )
            for rec in source.chains
        ]
        return Structure([copy[c] for c in source.components], edges, chains, prefix)

    def merge(self, node: ast.Call, scope: _Scope, direct: str | None) -> Structure:
        parts_nodes, _ = self.signature(node, "Merge(RS1, RS2, ...)", (1, None))
        components: dict[str, None] = {}
        edges: dict[tuple[str, str], None] = {}
        chains: list[_ChainRec] = []
        for item in parts_nodes:
            part = self.structure(item, scope, "Merge")
            self.finalize(part, scope)
            components.update(dict.fromkeys(part.components))
            edges.update(dict.fromkeys(part.edges))
            chains += [rec for rec in part.chains if all(rec is not c for c in chains)]
        label = direct or self.text(node)
        return Structure(list(components), list(edges), chains, label)

    def decompose(self, node: ast.Call, scope: _Scope, direct: str | None) -> Structure:
        (target,), _ = self.signature(node, "Decompose(RS)", (1, 1))
        source = self.structure(target, scope, "Decompose")
        self.finalize(source, scope)
        label = direct or self.text(node)
        chains = [
            _ChainRec(path, node.span, f"{label}[{i}]", recorded=True)
            for i, path in enumerate(serial_chains(source.components, source.edges))
        ]
        return Structure(list(source.components), list(source.edges), chains, label, True)

    def index(self, node: ast.Index, scope: _Scope) -> Structure:
        base = self.value(node.value, scope)
        if not (isinstance(base, Structure) and base.decomposed):
            raise SourceError(
                f"only Decompose(...) can be indexed, not {_describe_value(base)}",
                node.value.span,
            )
        value = self.number(node.index, scope)
        count = len(base.chains)
        if not value.is_integer():
            raise SourceError(f"an index is a whole number, not {value:g}", node.index.span)
        if not 0 <= value < count:
            raise SourceError(
                f"'{base.label}' has {count} chain{'s' if count != 1 else ''}; index"
                f" {value:g} is out of range (0 to {count - 1})",
                node.index.span,
            )
        rec = base.chains[int(value)]
        path = rec.components
        return Structure(list(path), list(pairwise(path)), [rec], rec.name or base.label)

    def attribute(self, node: ast.Attribute, scope: _Scope) -> Structure:
        full = ast.dotted(node)
        if full is not None and full in self.components and scope.owner is None:
            return self.single(full, node.span)  # a generated name: Arm2.R0, Leg1.Prismatic1
        base = self.value(node.value, scope)
        if not isinstance(base, Structure):
            raise SourceError(f"{_describe_value(base)} has no '.{node.attr}'", node.attr_span)
        if node.attr in ("head", "tail"):
            if not base.serial:
                raise SourceError(
                    f"'{base.label}' has {len(base.chains)} chains, so no single {node.attr};"
                    f" use Decompose({base.label})[i].{node.attr}",
                    node.attr_span,
                )
            return self.single(base.head if node.attr == "head" else base.tail, node.span)
        if base.single is not None:
            component = self.components[base.single]
            if any(p.local == node.attr for p in component.params):
                raise SourceError(
                    f"'{base.single}.{node.attr}' is a parameter; its value is set by"
                    " Actuate(RS, {...}), it is not a component",
                    node.span,
                )
        matches = [c for c in base.components if c == node.attr or c.endswith("." + node.attr)]
        if len(matches) == 1:
            return self.single(matches[0], node.span)
        if len(matches) > 1:
            raise SourceError(f"'{node.attr}' could be any of {', '.join(matches)}", node.attr_span)
        candidates = ["head", "tail", *(c.rpartition(".")[2] for c in base.components)]
        raise SourceError(
            f"'{base.label}' has no component '{node.attr}'{did_you_mean(node.attr, candidates)}",
            node.attr_span,
        )

    # ------------------------------------------------------------ user components
    def instantiate(
        self, definition: UserComponent, node: ast.Call, scope: _Scope, direct: str | None
    ) -> Structure:
        spec = definition.node
        if spec.name in self.expanding:
            raise SourceError(f"'{spec.name}' is built from itself", node.span)
        names = [p.name for p in spec.params]
        usage = f"{spec.name}({', '.join(names)})"
        values: dict[str, float] = {}
        positional = [a for a in node.args if isinstance(a, ast.Positional)]
        if len(positional) > len(names):
            raise SourceError(
                f"{spec.name} takes {len(names)} parameter"
                f"{'s' if len(names) != 1 else ''}; usage: {usage}",
                node.span,
            )
        for name, arg in zip(names, positional):
            values[name] = self.number(arg.value, scope)
        for arg in node.args:
            if isinstance(arg, ast.Positional):
                continue
            if not isinstance(arg, ast.Keyword) or arg.name not in names:
                raise SourceError(
                    f"{spec.name} has no parameter '{arg.name}'"
                    f"{did_you_mean(arg.name, names)}; usage: {usage}",
                    arg.span,
                )
            if arg.name in values:
                raise SourceError(f"'{arg.name}' is given twice", arg.span)
            values[arg.name] = self.number(arg.value, scope)
        for name in names:
            if name not in values:
                if name not in definition.defaults:
                    raise SourceError(
                        f"{spec.name} needs a value for '{name}'; usage: {usage}", node.span
                    )
                values[name] = definition.defaults[name]
        instance = direct or scope.fresh(spec.name, node.span)
        inner = _Scope(instance, values, owner=spec.name)
        self.expanding.append(spec.name)
        try:
            body = self.value(spec.body, inner, direct=instance)
        except SourceError as error:
            error.notes = (*error.notes, f"in {spec.name}(...) used at line {node.span.line}")
            raise
        finally:
            self.expanding.pop()
        if not isinstance(body, Structure):
            raise SourceError(
                f"a component definition is a chain of components, not {_describe_value(body)}",
                spec.body.span,
            )
        for rec in body.chains:
            if not rec.recorded and rec.hint is None:
                rec.hint = instance
        return Structure(body.components, body.edges, body.chains, instance, body.decomposed)

    # ------------------------------------------------------------ whole-program checks
    def check_cycles(self) -> None:
        """A directed cycle (A -> B -> A) has no consistent frames: report where it closes."""
        succ: dict[str, list[str]] = {}
        for u, v in self.edges:
            succ.setdefault(u, []).append(v)
        state: dict[str, int] = {}  # 1: on the current path, 2: done
        for root in [*self.components, *succ]:
            if root in state:
                continue
            path = [root]
            state[root] = 1
            stack = [iter(succ.get(root, ()))]
            while stack:
                nxt = next(stack[-1], None)
                if nxt is None:
                    stack.pop()
                    state[path.pop()] = 2
                elif state.get(nxt) == 1:
                    loop = path[path.index(nxt) :] + [nxt]
                    raise SourceError(
                        "this makes a cycle: "
                        + " -> ".join(loop)
                        + "; frames must run one way along the graph",
                        self.edges[(path[-1], nxt)],
                    )
                elif nxt not in state:
                    state[nxt] = 1
                    path.append(nxt)
                    stack.append(iter(succ.get(nxt, ())))

    def resolve_home(self) -> None:
        if self.home is None:
            return
        structure, position, rpy, span = self.home
        if structure.single is not None:
            component = structure.single
        elif self.end_effector in structure.components:
            component = self.end_effector
        elif structure.serial:
            component = structure.tail
        else:
            raise SourceError("Home gives the end effector's pose; name it: Home(X, ...)", span)
        if self.end_effector is not None and component != self.end_effector:
            raise SourceError(
                f"Home gives the end effector's pose; '{component}' is not the end effector"
                f" ('{self.end_effector}' is)",
                span,
            )
        self.home_ir = Home(component, position, rpy, span)


def resolve(module: ast.Module, path: str, source: str) -> Program:
    """Check a parsed module and build its :class:`Program`; raises :class:`SourceErrors`."""
    return Checker(module, path, source).run()


__all__ = ["RESERVED", "SETTINGS", "Structure", "module_name", "resolve", "serial_chains"]
