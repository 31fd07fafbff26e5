"""The checker's driver: every statement checked in order, errors collected statement by
statement and raised together; then the whole-program checks (cycles, the home pose).

The jobs are split by module: ``names`` (built-in names, scopes, bindings, did-you-mean),
``expressions`` (the value of an expression), ``structures`` (components, chains, Clone /
Merge / Decompose, user components), ``statements`` (Anchor, EndEffector, Home, actions,
Settings), ``draft`` (the program being filled, and its size limits), ``decompose`` and
``cycles`` (the graph algorithms the language needs).
"""

from __future__ import annotations

from ...diagnostics import SourceError, SourceErrors
from ...graph.cycles import check_cycles
from ...ir import Program
from .. import ast
from .draft import Draft
from .expressions import Expressions
from .names import Bindings
from .statements import Statements
from .structures import Structures
from .values import Poisoned, TooLarge


def resolve(module: ast.Module, path: str, source: str) -> Program:
    """Check a parsed module and build its :class:`Program`; raises :class:`SourceErrors`."""
    draft = Draft()
    bindings = Bindings(module.statements)
    expressions = Expressions(bindings, source)
    structures = Structures(draft, expressions)
    expressions.builder = structures
    statements = Statements(draft, bindings, expressions, structures)
    errors = _check_statements(module.statements, statements, bindings)
    for check in (
        lambda: check_cycles(list(draft.components), draft.edges),
        statements.resolve_home,
    ):
        try:
            check()
        except SourceError as error:
            errors.append(error)
    if errors:
        raise SourceErrors(errors)
    return draft.program(path)


def _check_statements(
    module: list[ast.Statement], statements: Statements, bindings: Bindings
) -> list[SourceError]:
    """Every statement's errors; a failed one poisons the name it binds.  Past a size limit,
    raise at once."""
    errors: list[SourceError] = []
    for statement in module:
        try:
            statements.statement(statement)
        except TooLarge as stop:
            raise SourceErrors([*errors, stop.error]) from None
        except (SourceError, SourceErrors, Poisoned, RecursionError) as error:
            errors += _reported(error, statement)
            bindings.poison(statement)
    return errors


def _reported(error: Exception, statement: ast.Statement) -> list[SourceError]:
    """What a failed statement reports: its errors; nothing for a poisoned name's use."""
    if isinstance(error, SourceError):
        return [error]
    if isinstance(error, SourceErrors):
        return list(error.errors)
    if isinstance(error, RecursionError):
        return [SourceError("this statement is nested too deeply", statement.span)]
    return []
