"""Names: the built-in ones, where inline things are named (scopes), what a name is bound to,
and "did you mean" when it is bound to nothing.

Every name is bound once.  An inline component is named after the binding (or user component
instance) it is written in, ``PREFIX.KINDk``; a statement has no prefix, so nothing can be
made there.  A name whose definition failed is *poisoned*: using it drops the statement
without a second error.
"""

from __future__ import annotations

import difflib
import keyword
import re
import sys
from dataclasses import dataclass, field
from pathlib import PurePath

from ...diagnostics import SourceError, Span, did_you_mean
from ...kinds import KINDS
from .. import ast
from ..evaluate import CONSTANTS, FUNCTIONS
from .values import POISON, Poisoned, Structure, UserComponent, describe_value

PROPERTIES = ("TransformationMatrix", "Jacobian", "GetConstraints", "GetParameters")
ACTIONS = ("Actuate", "Move")
STATEMENTS = ("Anchor", "EndEffector", "Home", *PROPERTIES, *ACTIONS, "Settings")
BUILDERS = ("Clone", "Merge", "Decompose")
RESERVED = frozenset(
    [*KINDS, *BUILDERS, *STATEMENTS, *FUNCTIONS, *CONSTANTS, "head", "tail", "actuated", "sensed"]
)


def module_name(path: str) -> str:
    """The controller's module name: the file's stem, every character that is not a letter,
    digit or ``_`` replaced by ``_`` (CONTRACT §3); prefixed with ``_`` where that would still
    not be an importable name (it starts with a digit, is empty, or is a Python keyword), and
    suffixed with ``_robot`` where it would shadow a module the controller imports (a
    standard-library module, numpy, pyserial's ``serial``: ``math.mperl`` -> ``math_robot``)."""
    name = re.sub(r"[^A-Za-z0-9_]", "_", _stem(path))
    if not name or name[0].isdigit() or keyword.iskeyword(name):
        name = "_" + name
    if name in sys.stdlib_module_names or name in ("numpy", "serial"):
        name += "_robot"
    return name


def _stem(path: str) -> str:
    """The file's name without ``.mperl`` (or another extension; a dot file keeps its dot)."""
    stem = PurePath(path).name
    if stem.endswith(".mperl"):
        return stem[: -len(".mperl")]
    return stem.rsplit(".", 1)[0] if "." in stem[1:] else stem


@dataclass
class Scope:
    """Where inline things are named: after ``prefix`` (a binding or an instance); None in a
    statement, where nothing may be made.  ``params``: a user component's parameters."""

    prefix: str | None
    params: dict[str, float] = field(default_factory=dict)
    owner: str | None = None
    counters: dict[str, int] = field(default_factory=dict)

    def fresh(self, kind: str, span: Span | None) -> str:
        """The next inline name of ``kind`` in this scope: ``PREFIX.KINDk``."""
        if self.prefix is None:
            raise SourceError(
                f"{kind}(...) makes something new; give it a name first (X = {kind}(...))"
                " and use the name here",
                span,
            )
        self.counters[kind] = self.counters.get(kind, 0) + 1
        return f"{self.prefix}.{kind}{self.counters[kind]}"


def suggest(name: str, candidates: list[str]) -> str:
    """did_you_mean, a little more willing for short names (R1 for R0, B2 for B1)."""
    hint = did_you_mean(name, candidates)
    if hint or len(name) > 3:
        return hint
    close = difflib.get_close_matches(name, candidates, n=1, cutoff=0.5)
    return f"; did you mean '{close[0]}'?" if close else ""


class Bindings:
    """What each name of the file is bound to, and where."""

    def __init__(self, statements: list[ast.Statement]):
        self.env: dict[str, object] = {}
        self.bound_at: dict[str, Span] = {}
        self.binds_later: dict[str, Span] = {}  # every binding, to say "used before bound"
        for statement in statements:
            if isinstance(statement, (ast.Binding, ast.ComponentDef)):
                self.binds_later.setdefault(statement.name, statement.name_span)

    def check_bindable(self, name: str, span: Span) -> None:
        """Refuse a built-in name or one already bound."""
        if name in RESERVED:
            raise SourceError(f"'{name}' is a built-in name; choose another name", span)
        if name in self.bound_at:
            raise SourceError(
                f"'{name}' is already bound at line {self.bound_at[name].line}; a name is bound"
                " once",
                span,
            )
        self.bound_at[name] = span

    def poison(self, statement: ast.Statement) -> None:
        """Mark the name a failed statement would have bound."""
        if isinstance(statement, (ast.Binding, ast.ComponentDef)):
            self.env.setdefault(statement.name, POISON)

    def bound(self, node: ast.Name, scope: Scope) -> object:
        """The value ``node`` names (parameters first), or raise: poisoned or unknown."""
        if node.id in scope.params:
            return scope.params[node.id]
        value = self.env.get(node.id)
        if value is POISON:
            raise Poisoned(node.id)
        if value is None:
            raise self.unknown(node, scope)
        return value

    def number(self, node: ast.Name, scope: Scope) -> float:
        """The number ``node`` names."""
        value = self.bound(node, scope)
        if isinstance(value, float):
            return value
        raise SourceError(f"'{node.id}' is {describe_value(value)}, not a number", node.span)

    def value(self, node: ast.Name, scope: Scope) -> object:
        """What ``node`` names, as an expression's value."""
        if node.id in CONSTANTS:
            return CONSTANTS[node.id]
        value = self.bound(node, scope)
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

    def unknown(self, node: ast.Name, scope: Scope) -> SourceError:
        """The error for a name bound to nothing: bound later, a built-in, or a misspelling."""
        name = node.id
        later = self.binds_later.get(name)
        if later is not None and (later.line, later.column) > (node.span.line, node.span.column):
            return SourceError(
                f"'{name}' is used before it is bound (at line {later.line})", node.span
            )
        builtin = _builtin_misuse(name)
        if builtin is not None:
            return SourceError(builtin, node.span)
        candidates = [n for n, v in self.env.items() if v is not POISON] + list(scope.params)
        return SourceError(f"'{name}' is not defined{suggest(name, candidates)}", node.span)

    def user_components(self) -> list[str]:
        return [n for n, v in self.env.items() if isinstance(v, UserComponent)]


def _builtin_misuse(name: str) -> str | None:
    """What to say of a built-in used as a plain value, or None."""
    if name in KINDS or name in BUILDERS:
        return f"'{name}' is a component kind; write {name}(...) to make one"
    if name in FUNCTIONS:
        return f"'{name}' is a function; write {name}(...)"
    if name in STATEMENTS:
        return f"'{name}' is a statement of its own, not a value"
    return None


def _option(
    arg: ast.Argument, call: ast.Call, usage: str, keywords: tuple[str, ...], named: dict
) -> ast.Keyword:
    """A keyword argument of a statement or builder, checked against its options."""
    if not (isinstance(arg, ast.Keyword) and arg.name in keywords):
        hint = did_you_mean(arg.name, keywords)
        raise SourceError(f"{call.func} has no option '{arg.name}'{hint}; usage: {usage}", arg.span)
    if arg.name in named:
        raise SourceError(f"'{arg.name}' is given twice", arg.span)
    return arg


def signature(
    call: ast.Call,
    usage: str,
    count: tuple[int, int | None],
    keywords: tuple[str, ...] = (),
) -> tuple[list[ast.Expr], dict[str, ast.Keyword]]:
    """The positional and keyword arguments of a statement or builder, checked."""
    positional: list[ast.Expr] = []
    named: dict[str, ast.Keyword] = {}
    for arg in call.args:
        if not isinstance(arg, ast.Positional):
            named[arg.name] = _option(arg, call, usage, keywords, named)
        elif named:
            raise SourceError(f"a positional argument after a keyword; usage: {usage}", arg.span)
        else:
            positional.append(arg.value)
    low, high = count
    if not low <= len(positional) <= (len(positional) if high is None else high):
        raise SourceError(f"usage: {usage}", call.span)
    return positional, named
