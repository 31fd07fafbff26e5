"""The syntax tree of an MPERL file: one dataclass per construct of ``grammar/mperl.lark``.

Every node carries its :class:`~mperl_compiler.diagnostics.Span` and its character offsets
(``start``, ``end``) in the source, so any later error can point at it and quote it.  Positions
are left out of equality, so two parses of the same text compare equal whatever the layout.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..diagnostics import NOWHERE, Span


@dataclass
class Node:
    span: Span = field(default=NOWHERE, kw_only=True, compare=False, repr=False)
    start: int = field(default=0, kw_only=True, compare=False, repr=False)
    end: int = field(default=0, kw_only=True, compare=False, repr=False)


# ---------------------------------------------------------------- expressions
@dataclass
class Expr(Node):
    pass


@dataclass
class Number(Expr):
    value: float
    text: str = field(default="", compare=False)


@dataclass
class Name(Expr):
    id: str


@dataclass
class String(Expr):
    value: str


@dataclass
class Unknown(Expr):
    """``?``: a static dimension left for synthesis."""


@dataclass
class BinOp(Expr):
    op: str  # one of + - * / **
    left: Expr
    right: Expr


@dataclass
class UnaryOp(Expr):
    op: str  # - or +
    operand: Expr


@dataclass
class Attribute(Expr):
    """``value.attr``: ``Arm2.head``, ``Arm2.R0``, ``R0.yaw`` (in an Actuate table)."""

    value: Expr
    attr: str
    attr_span: Span = field(default=NOWHERE, compare=False, repr=False)


@dataclass
class Index(Expr):
    """``value[index]``: ``Decompose(RS)[0]``."""

    value: Expr
    index: Expr


@dataclass
class Argument(Node):
    pass


@dataclass
class Positional(Argument):
    value: Expr


@dataclass
class Keyword(Argument):
    """``name=value``."""

    name: str
    value: Expr
    name_span: Span = field(default=NOWHERE, compare=False, repr=False)


@dataclass
class Bound(Argument):
    """``name in (lo, hi)``."""

    name: str
    value: Expr
    name_span: Span = field(default=NOWHERE, compare=False, repr=False)
    negated: bool = False  # `-pitch in (lo, hi)`: about (along) the negative axis


@dataclass
class Call(Expr):
    func: str
    args: list[Argument]
    func_span: Span = field(default=NOWHERE, compare=False, repr=False)

    def positional(self) -> list[Expr]:
        return [a.value for a in self.args if isinstance(a, Positional)]

    def keywords(self) -> list[Keyword]:
        return [a for a in self.args if isinstance(a, Keyword)]


@dataclass
class Tuple(Expr):
    items: list[Expr]


@dataclass
class Pair(Node):
    key: Expr
    value: Expr


@dataclass
class Table(Expr):
    """``{key: value, ...}``."""

    items: list[Pair]


@dataclass
class ChainExpr(Expr):
    """``A -> B -> C``; ``arrows[i]`` is the place of the arrow between items i and i+1."""

    items: list[Expr]
    arrows: list[Span] = field(default_factory=list, compare=False, repr=False)


# ---------------------------------------------------------------- statements
@dataclass
class Statement(Node):
    pass


@dataclass
class Binding(Statement):
    """``NAME = EXPR``."""

    name: str
    value: Expr
    name_span: Span = field(default=NOWHERE, compare=False, repr=False)


@dataclass
class ParamDecl(Node):
    name: str
    default: Expr | None = None


@dataclass
class ComponentDef(Statement):
    """``component Name(params) = CHAIN``."""

    name: str
    params: list[ParamDecl]
    body: Expr
    name_span: Span = field(default=NOWHERE, compare=False, repr=False)


@dataclass
class CallStatement(Statement):
    """A statement that is a call: ``Anchor(...)``, ``Move(...)``, ``Settings(...)``."""

    call: Call


@dataclass
class Module(Node):
    statements: list[Statement]


def dotted(expr: Expr) -> str | None:
    """``Arm2.R0.yaw`` for a chain of attributes on a name, else None."""
    parts: list[str] = []
    while isinstance(expr, Attribute):
        parts.append(expr.attr)
        expr = expr.value
    if not isinstance(expr, Name):
        return None
    parts.append(expr.id)
    return ".".join(reversed(parts))
