"""What an expression of the checker stands for, besides a number, a tuple or a string: a
structure (a component, a chain, a system), a user component's definition, ``?``, or a name
whose definition failed."""

from __future__ import annotations

from dataclasses import dataclass

from ...diagnostics import SourceError, Span
from .. import ast


@dataclass(eq=False)
class ChainRec:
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
    chains: list[ChainRec]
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


def single(name: str, span: Span | None = None) -> Structure:
    """The structure of one component."""
    return Structure([name], [], [ChainRec([name], span, name, recorded=True)], name)


@dataclass(eq=False)
class UserComponent:
    """``component Name(params) = ...``: its definition and its parameters' defaults."""

    node: ast.ComponentDef
    defaults: dict[str, float]


UNKNOWN = object()  # the value of `?`
POISON = object()  # a name whose definition failed: using it reports nothing more


class TooLarge(Exception):
    """Past a size limit: checking stops at once, with this one error."""

    def __init__(self, error: SourceError):
        super().__init__(error.message)
        self.error = error


class Poisoned(Exception):
    """Raised on use of a poisoned name; the statement is dropped without a second error."""


_DESCRIBED = (
    (float, lambda v: f"the number {v:g}"),
    (tuple, lambda v: f"a tuple of {len(v)}"),
    (str, lambda v: "a string"),
    (UserComponent, lambda v: f"the component definition '{v.node.name}'"),
    (Structure, lambda v: f"'{v.label}'"),
)


def describe_value(value: object) -> str:
    """What a value is, for messages ("expected a number, not ...")."""
    if value is UNKNOWN:
        return "'?'"
    for kind, words in _DESCRIBED:
        if isinstance(value, kind):
            return words(value)
    return "something else"
