"""Safe arithmetic over the syntax tree: numbers, ``+ - * / **``, ``pi`` and five functions.

Nothing is handed to Python's ``eval``.  Every failure (division by zero, overflow, a math
domain error, a result that is not finite) is a :class:`SourceError` at the operation that
caused it.  The walk uses an explicit stack, so ``1+1+...+1`` with thousands of terms or
deeply nested parentheses cannot overflow Python's recursion limit.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from ..diagnostics import SourceError, did_you_mean
from . import ast

CONSTANTS: dict[str, float] = {"pi": math.pi}

# name -> (number of arguments, function)
FUNCTIONS: dict[str, tuple[int, Callable[..., float]]] = {
    "sqrt": (1, math.sqrt),
    "sin": (1, math.sin),
    "cos": (1, math.cos),
    "tan": (1, math.tan),
    "atan2": (2, math.atan2),
}

Lookup = Callable[[ast.Name], float]


_DESCRIBED: dict[type, Callable[..., str]] = {
    ast.String: lambda node: "a string",
    ast.Tuple: lambda node: f"a tuple of {len(node.items)}",
    ast.Unknown: lambda node: "'?'",
    ast.Table: lambda node: "a {...} table",
    ast.ChainExpr: lambda node: "a chain",
    ast.Call: lambda node: f"{node.func}(...)",
    ast.Attribute: lambda node: f"'{ast.dotted(node) or node.attr}'",
}


def describe(node: ast.Expr) -> str:
    """What a non-number is, for 'expected a number, found ...'."""
    words = _DESCRIBED.get(type(node))
    return words(node) if words else "something else"


def _finite(value: float, node: ast.Node, what: str = "the result") -> float:
    if not math.isfinite(value):
        raise SourceError(f"{what} is not a finite number", node.span)
    return value


def _divide(node: ast.BinOp, left: float, right: float) -> float:
    if right == 0:
        raise SourceError("division by zero", node.right.span)
    return left / right


def _power(node: ast.BinOp, left: float, right: float) -> float:
    if left == 0 and right < 0:
        raise SourceError("zero cannot be raised to a negative power", node.span)
    if left < 0 and not float(right).is_integer():
        raise SourceError(
            f"a negative number ({left:g}) cannot be raised to a fractional power ({right:g})",
            node.span,
        )
    return math.pow(left, right)


_OPERATORS: dict[str, Callable[[ast.BinOp, float, float], float]] = {
    "+": lambda node, a, b: a + b,
    "-": lambda node, a, b: a - b,
    "*": lambda node, a, b: a * b,
    "/": _divide,
    "**": _power,
}


def _apply(node: ast.BinOp, left: float, right: float) -> float:
    try:
        value = _OPERATORS[node.op](node, left, right)
    except OverflowError:
        raise SourceError("the result is too large", node.span) from None
    return _finite(value, node)


def _call(node: ast.Call, args: list[float]) -> float:
    _, function = FUNCTIONS[node.func]
    try:
        value = function(*args)
    except ValueError:
        shown = ", ".join(f"{a:g}" for a in args)
        raise SourceError(f"{node.func}({shown}) is undefined", node.span) from None
    except OverflowError:
        raise SourceError("the result is too large", node.span) from None
    return _finite(value, node)


def _check_call(node: ast.Call) -> list[ast.Expr]:
    """The argument expressions of a call to one of FUNCTIONS, checked for count and form."""
    if node.func not in FUNCTIONS:
        known = ", ".join(FUNCTIONS)
        raise SourceError(
            f"'{node.func}' is not a function of numbers{did_you_mean(node.func, FUNCTIONS)}"
            f" (functions: {known})",
            node.func_span,
        )
    count, _ = FUNCTIONS[node.func]
    named = next((arg for arg in node.args if not isinstance(arg, ast.Positional)), None)
    if named is not None:
        raise SourceError(f"{node.func} takes plain numbers, not '{named.name}='", named.span)
    if len(node.args) != count:
        plural = "s" if count > 1 else ""
        raise SourceError(
            f"{node.func} takes {count} argument{plural}, not {len(node.args)}", node.span
        )
    return [arg.value for arg in node.args]


def evaluate(expr: ast.Expr, lookup: Lookup | None = None) -> float:
    """The value of an arithmetic expression.

    ``lookup`` resolves names other than ``pi`` (named constants, a user component's
    parameters); it raises :class:`SourceError` for anything that is not a number.
    """
    values: list[float] = []
    todo: list[tuple[ast.Expr, bool]] = [(expr, False)]
    while todo:
        node, ready = todo.pop()
        step = _STEPS.get(type(node))
        if step is None:
            raise SourceError(f"expected a number, found {describe(node)}", node.span)
        step(node, ready, values, todo, lookup)
    (value,) = values
    return value


# One step of the walk for each kind of node: a leaf pushes its value; an operation first
# pushes itself (ready) and its operands, and once they are evaluated, replaces them by its
# result.  Operands are pushed right first so the left one is evaluated first.
def _number_step(node: ast.Number, ready, values, todo, lookup) -> None:
    values.append(_finite(node.value, node, f"the number {node.text or node.value}"))


def _name_step(node: ast.Name, ready, values, todo, lookup) -> None:
    if node.id in CONSTANTS:
        values.append(CONSTANTS[node.id])
    elif lookup is not None:
        values.append(float(lookup(node)))
    else:
        raise SourceError(f"'{node.id}' is not a number", node.span)


def _binop_step(node: ast.BinOp, ready, values, todo, lookup) -> None:
    if ready:
        right = values.pop()
        left = values.pop()
        values.append(_apply(node, left, right))
    else:
        todo += [(node, True), (node.right, False), (node.left, False)]


def _unary_step(node: ast.UnaryOp, ready, values, todo, lookup) -> None:
    if ready:
        operand = values.pop()
        values.append(-operand if node.op == "-" else operand)
    else:
        todo += [(node, True), (node.operand, False)]


def _call_step(node: ast.Call, ready, values, todo, lookup) -> None:
    if ready:
        count = FUNCTIONS[node.func][0]
        args = values[len(values) - count :]
        del values[len(values) - count :]
        values.append(_call(node, args))
    else:
        todo.append((node, True))
        todo += [(a, False) for a in reversed(_check_call(node))]


_STEPS = {
    ast.Number: _number_step,
    ast.Name: _name_step,
    ast.BinOp: _binop_step,
    ast.UnaryOp: _unary_step,
    ast.Call: _call_step,
}
