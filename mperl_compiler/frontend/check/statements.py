"""Statements: bindings, component definitions, and the calls that stand alone -- Anchor,
EndEffector, Home, the properties, Actuate, Move, Settings.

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
* Components, chains and edges are only made in bindings; a statement's arguments only refer
  to what exists.
"""

from __future__ import annotations

from collections.abc import Callable

from ...diagnostics import SourceError, Span, did_you_mean
from ...ir import Action, Anchor, Home, Param
from ...kinds import KINDS
from ...tasks import task_names
from .. import ast
from ..evaluate import describe
from ..limits import ANGLE, LENGTH, SCALE_RANGE, scale_problem
from .draft import Draft
from .expressions import Expressions
from .names import BUILDERS, PROPERTIES, RESERVED, STATEMENTS, Bindings, Scope, signature
from .structures import Structures
from .values import Poisoned, Structure, UserComponent, describe_value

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


class Statements:
    """Checks each statement into the draft program."""

    def __init__(
        self, draft: Draft, bindings: Bindings, expressions: Expressions, structures: Structures
    ):
        self.draft = draft
        self.bindings = bindings
        self.expr = expressions
        self.structures = structures
        self.nowhere = Scope(None)  # a statement's arguments: nothing may be made there
        # The home pose as written, resolved once every statement is read (resolve_home).
        self.home: tuple[Structure, tuple[float, float, float], tuple | None, Span] | None = None

    def statement(self, statement: ast.Statement) -> None:
        if isinstance(statement, ast.Binding):
            self.bindings.check_bindable(statement.name, statement.name_span)
            scope = Scope(statement.name)
            value = self.expr.value(statement.value, scope, direct=statement.name)
            self.bind(statement, value, scope)
        elif isinstance(statement, ast.ComponentDef):
            self.define(statement)
        elif isinstance(statement, ast.CallStatement):
            self.call_statement(statement.call)

    def bind(self, statement: ast.Binding, value: object, scope: Scope) -> None:
        name = statement.name
        if isinstance(value, Structure):
            self.structures.finalize(value, scope, direct=name)
            if value.single is None:  # a chain or system, not a component or its alias
                self.draft.systems.setdefault(name, list(value.components))
        elif not _number_or_point(value):
            raise SourceError(_unbindable(value), statement.value.span)
        self.bindings.env[name] = value

    def define(self, node: ast.ComponentDef) -> None:
        self.bindings.check_bindable(node.name, node.name_span)
        defaults: dict[str, float] = {}
        seen: set[str] = set()
        for param in node.params:
            if param.name in RESERVED:
                raise SourceError(f"'{param.name}' is a built-in name; choose another", param.span)
            if param.name in seen:
                raise SourceError(f"'{param.name}' is listed twice", param.span)
            seen.add(param.name)
            if param.default is not None:
                defaults[param.name] = self.expr.number(param.default, Scope(None))
        self.bindings.env[node.name] = UserComponent(node, defaults)

    def call_statement(self, call: ast.Call) -> None:
        handler = self._HANDLERS.get(call.func)
        if call.func in PROPERTIES:
            handler = Statements.st_property
        if handler is not None:
            handler(self, call)
            return
        if self._makes_something(call.func):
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

    def _makes_something(self, func: str) -> bool:
        """A component kind, a builder or a user component: not a statement."""
        made = (*KINDS, *BUILDERS, *self.bindings.user_components())
        return func in made

    # ------------------------------------------------------------ the statements
    def st_anchor(self, call: ast.Call) -> None:
        usage = "Anchor(X, (x, y, z)) or Anchor(X, (x, y, z), rpy=(r, p, y))"
        (target, where), named = signature(call, usage, (2, 2), ("rpy",))
        component = self.component_of(target, "head")
        position = self.point(where, "a position")
        rpy = self.point(named["rpy"].value, "rpy") if "rpy" in named else (0.0, 0.0, 0.0)
        for anchor in self.draft.anchors:
            if anchor.component == component:
                raise SourceError(
                    f"'{component}' is already anchored at line {anchor.span.line}", target.span
                )
        self.draft.anchors.append(Anchor(component, position, rpy, call.span))

    def st_end_effector(self, call: ast.Call) -> None:
        usage = "EndEffector(X) or EndEffector(X, task=(z, roll, pitch))"
        (target,), named = signature(call, usage, (1, 1), ("task",))
        component = self.component_of(target, "tail")
        if "task" in named:  # the motions it controls, named (analysis/task.py checks them)
            self.draft.task, self.draft.task_span = task_names(named["task"]), named["task"].span
        if self.draft.end_effector is not None:
            raise SourceError(
                f"the end effector is already '{self.draft.end_effector}' (line"
                f" {self.draft.end_effector_span.line}); a robot has one",
                call.span,
            )
        self.draft.end_effector, self.draft.end_effector_span = component, call.span

    def st_home(self, call: ast.Call) -> None:
        usage = "Home(X, (x, y, z)) or Home(X, (x, y, z), rpy=(r, p, y))"
        (target, where), named = signature(call, usage, (2, 2), ("rpy",))
        structure = self.expr.structure(target, self.nowhere, "Home")
        position = self.point(where, "a position")
        rpy = self.point(named["rpy"].value, "rpy") if "rpy" in named else None
        if self.home is not None:
            raise SourceError(
                f"the home pose is already given at line {self.home[3].line}", call.span
            )
        self.home = (structure, position, rpy, call.span)

    def st_property(self, call: ast.Call) -> None:
        (target,), _ = signature(call, f"{call.func}(RS)", (1, 1))
        structure = self.expr.structure(target, self.nowhere, call.func)
        system = self.system_name(target, structure)
        self.draft.actions.append(Action(call.func, system, span=call.span))

    def st_actuate(self, call: ast.Call) -> None:
        usage = "Actuate(RS, {R0.yaw: 0.3, ...})"
        (target, table), _ = signature(call, usage, (2, 2))
        structure = self.expr.structure(target, self.nowhere, "Actuate")
        if not isinstance(table, ast.Table):
            raise SourceError(
                f"Actuate takes a table of parameter values; usage: {usage}", table.span
            )
        values: dict[str, float] = {}
        for pair in table.items:
            param = self.parameter(pair.key, structure)
            if param.name in values:
                raise SourceError(f"'{param.name}' is given twice", pair.key.span)
            values[param.name] = self._setting_of(param, pair.value)
        system = self.system_name(target, structure)
        self.draft.actions.append(Action("Actuate", system, values=values, span=call.span))

    def _setting_of(self, param: Param, node: ast.Expr) -> float:
        value = self.expr.number(node, self.nowhere)
        if not param.lo <= value <= param.hi:
            raise SourceError(
                f"{value:g} is outside the limits of {param.name} ({param.lo:g} to {param.hi:g})",
                node.span,
            )
        return value

    def st_move(self, call: ast.Call) -> None:
        usage = "Move(RS, (x, y, z)) or Move(RS, P1, P2, ...)"
        (target, *points), _ = signature(call, usage, (2, None))
        structure = self.expr.structure(target, self.nowhere, "Move")
        targets = [self.point(p, "a target") for p in points]
        system = self.system_name(target, structure)
        self.draft.actions.append(Action("Move", system, targets=targets, span=call.span))

    def st_settings(self, call: ast.Call) -> None:
        for arg in call.args:
            if not isinstance(arg, ast.Keyword):
                raise SourceError('usage: Settings(scale=0.1, units="mm")', arg.span)
            self._setting(arg)

    def _setting(self, arg: ast.Keyword) -> None:
        if arg.name not in SETTINGS:
            raise SourceError(
                f"unknown setting '{arg.name}'{did_you_mean(arg.name, SETTINGS)}"
                f" (settings: {', '.join(SETTINGS)})",
                arg.name_span,
            )
        if arg.name in self.draft.option_spans:
            raise SourceError(
                f"'{arg.name}' is already set at line {self.draft.option_spans[arg.name].line}",
                arg.span,
            )
        value = self._setting_value(arg.value)
        check, wanted = SETTINGS[arg.name]
        if not check(value):
            raise SourceError(f"{arg.name} must be {wanted}", arg.value.span)
        self.draft.options[arg.name] = value
        self.draft.option_spans[arg.name] = arg.span

    def _setting_value(self, node: ast.Expr) -> object:
        """A setting's value: a string, numbers (gravity=(0, 0, -9.81)) or a number."""
        if isinstance(node, ast.String):
            return node.value
        if isinstance(node, ast.Tuple):
            return tuple(self.expr.number(item, self.nowhere) for item in node.items)
        return self.expr.number(node, self.nowhere)

    _HANDLERS = {
        "Anchor": st_anchor,
        "EndEffector": st_end_effector,
        "Home": st_home,
        "Actuate": st_actuate,
        "Move": st_move,
        "Settings": st_settings,
    }

    # ------------------------------------------------------------ their arguments
    def component_of(self, node: ast.Expr, end: str) -> str:
        """The component an Anchor (a chain's head) or EndEffector (its tail) refers to."""
        role = "Anchor" if end == "head" else "EndEffector"
        structure = self.expr.structure(node, self.nowhere, role)
        if structure.single is not None:
            return structure.single
        if structure.serial:
            return structure.head if end == "head" else structure.tail
        raise SourceError(
            f"'{structure.label}' has {len(structure.chains)} chains; name one component"
            f" (for example {structure.label}.{end} of one of its chains)",
            node.span,
        )

    def point(self, node: ast.Expr, what: str) -> tuple[float, float, float]:
        """Three numbers ``(x, y, z)`` (or a named point), each within its quantity's range."""
        values, spans = self._point_values(node, what)
        if len(values) != 3:
            axes = "(roll, pitch, yaw) angles" if what == "rpy" else "coordinates (x, y, z)"
            raise SourceError(f"{what} has three {axes}, not {len(values)}", node.span)
        quantity = ANGLE if what == "rpy" else LENGTH
        for value, where in zip(values, spans):
            _check_coordinate(value, where, what, quantity)
        return values  # type: ignore[return-value]

    def _point_values(self, node: ast.Expr, what: str) -> tuple[tuple, list]:
        if isinstance(node, ast.Tuple):
            values = tuple(self.expr.number(item, self.nowhere) for item in node.items)
            return values, [item.span for item in node.items]
        if isinstance(node, ast.Name) and isinstance(self.bindings.env.get(node.id), tuple):
            values = self.bindings.env[node.id]
            return values, [node.span] * len(values)  # type: ignore[arg-type]
        raise SourceError(f"expected {what} (x, y, z), found {describe(node)}", node.span)

    def parameter(self, key: ast.Expr, structure: Structure) -> Param:
        """The parameter a key of an Actuate table names: ``R0.yaw``, ``Arm2.R0.yaw``."""
        text = ast.dotted(key)
        if text is None or "." not in text:
            raise SourceError("a parameter is named COMPONENT.PARAM, for example R0.yaw", key.span)
        every = self.draft.parameters()
        param = every.get(text)
        if param is None and isinstance(key, ast.Attribute):
            param = self._parameter_of_expression(key, every)
        if param is None:
            raise SourceError(f"unknown parameter '{text}'{did_you_mean(text, every)}", key.span)
        self._settable(param, structure, key)
        return param

    def _settable(self, param: Param, structure: Structure, key: ast.Expr) -> None:
        """Refuse a parameter outside the action's system, or a fixed dimension."""
        owner_name = param.name.rpartition(".")[0]
        if owner_name not in structure.components:
            raise SourceError(f"'{param.name}' is not a parameter of '{structure.label}'", key.span)
        if not param.dynamic:
            raise SourceError(self._fixed(param, structure), key.span)

    def _parameter_of_expression(self, key: ast.Attribute, every: dict[str, Param]):
        """The component written as an expression: ``Arm2.head.yaw``."""
        try:
            owner = self.expr.structure(key.value, self.nowhere, "a parameter")
        except (SourceError, Poisoned):
            return None
        if owner.single is None:
            return None
        return every.get(f"{owner.single}.{key.attr}")

    def _fixed(self, param: Param, structure: Structure) -> str:
        joints = [
            p.name
            for c in structure.components
            for p in self.draft.components[c].params
            if p.dynamic
        ]
        example = f" (such as {joints[0]})" if joints else ""
        return f"'{param.name}' is a fixed dimension; Actuate sets joint variables{example}"

    def system_name(self, node: ast.Expr, structure: Structure) -> str:
        """The name an action refers to its system by; unnamed ones are listed by their text."""
        name = node.id if isinstance(node, ast.Name) else self.expr.text(node)
        self.draft.systems.setdefault(name, list(structure.components))
        return name

    # ------------------------------------------------------------ once every statement is read
    def resolve_home(self) -> None:
        """The home pose's component: the end effector, named or found in the system."""
        if self.home is None:
            return
        structure, position, rpy, span = self.home
        component = self._home_component(structure, span)
        end_effector = self.draft.end_effector
        if end_effector is not None and component != end_effector:
            raise SourceError(
                f"Home gives the end effector's pose; '{component}' is not the end effector"
                f" ('{end_effector}' is)",
                span,
            )
        self.draft.home_ir = Home(component, position, rpy, span)

    def _home_component(self, structure: Structure, span: Span) -> str:
        if structure.single is not None:
            return structure.single
        if self.draft.end_effector in structure.components:
            return self.draft.end_effector
        if structure.serial:
            return structure.tail
        raise SourceError("Home gives the end effector's pose; name it: Home(X, ...)", span)


def _check_coordinate(value: object, where: Span, what: str, quantity) -> None:
    """One number of a point or an ``rpy``, within its quantity's range."""
    if not isinstance(value, float):
        raise SourceError(f"{what} holds numbers, not {describe_value(value)}", where)
    problem = quantity.problem(value)
    if problem is not None:
        raise SourceError(f"{what}: {problem}", where)


def _number_or_point(value: object) -> bool:
    return isinstance(value, float) or (
        isinstance(value, tuple) and all(isinstance(v, float) for v in value)
    )


def _unbindable(value: object) -> str:
    if isinstance(value, UserComponent):
        return (
            f"'{value.node.name}' is a component definition; make one with {value.node.name}(...)"
        )
    return (
        f"a name stands for a component, a chain, a system, a number or a point;"
        f" not {describe_value(value)}"
    )
