"""The value of an expression: a number, a tuple, a string, or a structure (a component, a
chain, a system) built by :class:`~.structures.Structures`.  ``direct`` is the name an
expression is bound to when it is the whole binding (``Arm = R0 -> B0``): what it makes is
named after it."""

from __future__ import annotations

from typing import Protocol

from ...diagnostics import SourceError, did_you_mean
from ...kinds import KINDS
from .. import ast
from ..evaluate import FUNCTIONS, evaluate
from .names import BUILDERS, STATEMENTS, Bindings, Scope
from .values import POISON, Poisoned, Structure, UserComponent, describe_value


class Builds(Protocol):
    """What makes structures (``structures.Structures``)."""

    def component(self, node: ast.Call, scope: Scope, direct: str | None) -> Structure: ...
    def clone(self, node: ast.Call, scope: Scope, direct: str | None) -> Structure: ...
    def merge(self, node: ast.Call, scope: Scope, direct: str | None) -> Structure: ...
    def decompose(self, node: ast.Call, scope: Scope, direct: str | None) -> Structure: ...
    def chain(self, node: ast.ChainExpr, scope: Scope, direct: str | None) -> Structure: ...
    def attribute(self, node: ast.Attribute, scope: Scope) -> Structure: ...
    def index(self, node: ast.Index, scope: Scope) -> Structure: ...
    def instantiate(
        self, definition: UserComponent, node: ast.Call, scope: Scope, direct: str | None
    ) -> Structure: ...


class Expressions:
    """Evaluates expressions against the file's bindings; structures go to ``builder``."""

    def __init__(self, bindings: Bindings, source: str):
        self.bindings = bindings
        self.source = source
        self.builder: Builds | None = None  # set once the Structures exist (they use us too)

    def text(self, node: ast.Node) -> str:
        """The source text of ``node``: the label of an unnamed chain or system."""
        return self.source[node.start : node.end]

    def value(self, node: ast.Expr, scope: Scope, direct: str | None = None) -> object:
        """The value of an expression: a float, a tuple, a string, a Structure or a
        UserComponent."""
        if isinstance(node, (ast.Number, ast.BinOp, ast.UnaryOp)):
            return self.number(node, scope)
        if isinstance(node, ast.Tuple):
            return tuple(self.value(item, scope) for item in node.items)
        handler = self._HANDLERS.get(type(node))
        if handler is None:  # pragma: no cover - every kind of node is listed
            raise SourceError("this cannot be evaluated", node.span)
        return handler(self, node, scope, direct)

    def number(self, node: ast.Expr, scope: Scope) -> float:
        """The value of an arithmetic expression (names: numbers bound or parameters)."""
        return evaluate(node, lambda name: self.bindings.number(name, scope))

    def structure(self, node: ast.Expr, scope: Scope, role: str) -> Structure:
        """A value that must be a component, chain or system."""
        value = self.value(node, scope)
        if not isinstance(value, Structure):
            raise SourceError(
                f"{role} takes a component, chain or system, not {describe_value(value)}",
                node.span,
            )
        return value

    # ------------------------------------------------------------ one per kind of node
    def _name(self, node: ast.Name, scope: Scope, direct: str | None) -> object:
        return self.bindings.value(node, scope)

    def _string(self, node: ast.String, scope: Scope, direct: str | None) -> object:
        return node.value

    def _unknown(self, node: ast.Unknown, scope: Scope, direct: str | None) -> object:
        raise SourceError("'?' stands for an unknown dimension, as in Beam(length=?)", node.span)

    def _table(self, node: ast.Table, scope: Scope, direct: str | None) -> object:
        raise SourceError("a {...} table only gives the values of Actuate(RS, {...})", node.span)

    def _chain(self, node: ast.ChainExpr, scope: Scope, direct: str | None) -> object:
        return self.builder.chain(node, scope, direct)

    def _attribute(self, node: ast.Attribute, scope: Scope, direct: str | None) -> object:
        return self.builder.attribute(node, scope)

    def _index(self, node: ast.Index, scope: Scope, direct: str | None) -> object:
        return self.builder.index(node, scope)

    def _call(self, node: ast.Call, scope: Scope, direct: str | None) -> object:
        func = node.func
        if func in FUNCTIONS:
            return self.number(node, scope)
        if func in KINDS:
            return self.builder.component(node, scope, direct)
        if func in BUILDERS:
            build = {"Clone": self.builder.clone, "Merge": self.builder.merge}
            return build.get(func, self.builder.decompose)(node, scope, direct)
        definition = self.bindings.env.get(func)
        if isinstance(definition, UserComponent):
            return self.builder.instantiate(definition, node, scope, direct)
        raise self._not_callable(node, definition)

    def _not_callable(self, node: ast.Call, definition: object) -> Exception:
        func = node.func
        if definition is POISON:
            return Poisoned(func)
        if func in STATEMENTS:
            return SourceError(
                f"{func}(...) is a statement of its own, not a value", node.func_span
            )
        if definition is not None:
            return SourceError(
                f"'{func}' is {describe_value(definition)}; it cannot be called", node.func_span
            )
        users = self.bindings.user_components()
        known = [*KINDS, *users, *BUILDERS]
        hint = did_you_mean(func, [*known, *FUNCTIONS])
        return SourceError(
            f"unknown component kind '{func}'{hint} (kinds: {', '.join([*KINDS, *users])})",
            node.func_span,
        )

    _HANDLERS = {
        ast.Name: _name,
        ast.Call: _call,
        ast.ChainExpr: _chain,
        ast.Attribute: _attribute,
        ast.Index: _index,
        ast.String: _string,
        ast.Unknown: _unknown,
        ast.Table: _table,
    }
