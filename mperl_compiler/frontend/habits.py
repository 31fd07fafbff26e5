"""Habits from URDF, answered with what to write in MPERL instead (issue 14, item 5).

A URDF joint has an ``axis`` vector, an ``origin`` with ``xyz``/``rpy`` and a ``limit``; a
URDF-minded user writes ``Revolute(axis=(0, 0, 1))``, ``Link(xyz=(...), rpy=(...))`` or a
negative axis.  MPERL names the axis by the joint's variable (``yaw`` turns about the frame's
own z, ``pitch`` about y, ``roll`` about x; a slide moves along ``x``, ``y`` or ``z``) and puts
offsets in a ``Link`` before the joint.  ``urdf_habit`` looks at a component call as written
and, where it sees such a habit, returns the error that says exactly what to write, with the
file's own numbers filled in.

(The URDF ``rpy`` is the same rotation as a Link's: ``Rz(yaw)·Ry(pitch)·Rx(roll)``.)
"""

from __future__ import annotations

import math
from collections.abc import Callable

from ..diagnostics import SourceError
from . import ast

ANGLE_OF_AXIS = {0: "roll", 1: "pitch", 2: "yaw"}
SLIDE_OF_AXIS = {0: "x", 1: "y", 2: "z"}
# A half turn that reverses the axis: about x for y and z, about z for x.
FLIP = {0: "yaw=pi", 1: "roll=pi", 2: "roll=pi"}
UNFLIP = {0: "yaw=-pi", 1: "roll=-pi", 2: "roll=-pi"}
JOINTS = ("Revolute", "Prismatic")

Number = Callable[[ast.Expr], float]


def _g(value: float) -> str:
    text = f"{value:.6g}"
    return "0" if text == "-0" else text


def _numbers(node: ast.Expr, number: Number) -> list[float] | None:
    """The numbers of a tuple as written, or None when it is no tuple of numbers."""
    if not isinstance(node, ast.Tuple):
        return None
    try:
        return [float(number(item)) for item in node.items]
    except SourceError:
        return None


def _bounds_text(call: ast.Call, number: Number, default: str) -> str:
    """``(lo, hi)`` as the call's ``limit=``/``lower=``/``upper=`` give them, else ``default``."""
    keywords = _keywords(call)
    pair = _numbers(keywords["limit"].value, number) if "limit" in keywords else None
    if pair and len(pair) == 2:
        return f"({_g(pair[0])}, {_g(pair[1])})"
    if "lower" in keywords and "upper" in keywords:
        try:
            lower, upper = number(keywords["lower"].value), number(keywords["upper"].value)
        except SourceError:
            return default
        return f"({_g(lower)}, {_g(upper)})"
    return default


def _keywords(call: ast.Call) -> dict[str, ast.Keyword]:
    return {a.name: a for a in call.args if isinstance(a, ast.Keyword)}


def _flag_text(call: ast.Call) -> str:
    for a in call.args:
        if isinstance(a, ast.Positional) and isinstance(a.value, ast.Name):
            if a.value.id in ("actuated", "sensed"):
                return f", {a.value.id}"
    return ""


def _negated(bounds: str) -> str:
    """``(lo, hi)`` -> ``(-hi, -lo)`` for bounds written as numbers; else the pattern."""
    inner = bounds.strip()[1:-1].split(",")
    if len(inner) == 2:
        try:
            lo, hi = (float(v) for v in inner)
        except ValueError:
            return "(-hi, -lo)"
        return f"({_g(-hi)}, {_g(-lo)})"
    return "(-hi, -lo)"


def _joint_for_axis(kind: str, axis: list[float], bounds: str, flag: str) -> str:
    """What to write for a joint of ``kind`` about (along) the vector ``axis``."""
    norm = math.sqrt(sum(a * a for a in axis))
    name_of = SLIDE_OF_AXIS if kind == "Prismatic" else ANGLE_OF_AXIS
    unit = [a / norm for a in axis]
    i = next((i for i in range(3) if abs(abs(unit[i]) - 1.0) < 1e-12), None)
    if i is None:
        return _oblique_axis(kind, unit, bounds, flag)
    joint = f"{kind}({name_of[i]} in {bounds}{flag})"
    return joint if unit[i] > 0 else _reversed_axis(kind, i, joint, name_of[i], bounds, flag)


def _oblique_axis(kind: str, unit: list[float], bounds: str, flag: str) -> str:
    """Any other direction: turn the frame so that its z is the axis, move, turn back."""
    pitch = math.acos(max(-1.0, min(1.0, unit[2])))
    yaw = math.atan2(unit[1], unit[0])
    z = "z" if kind == "Prismatic" else "yaw"
    p, y = _angle(pitch), _angle(yaw)
    return (
        f"Link(pitch={p}, yaw={y}) -> {kind}({z} in {bounds}{flag})"
        f" -> Link(pitch={_negate(p)}) -> Link(yaw={_negate(y)}) (the first Link turns the"
        " frame's z onto your axis, the last two turn it back)"
    )


def _reversed_axis(kind: str, i: int, joint: str, name: str, bounds: str, flag: str) -> str:
    """A joint about (along) a negative axis: reversed by half turns, or with negated bounds."""
    value = "slide's" if kind == "Prismatic" else "joint's"
    return (
        f"Link({FLIP[i]}) -> {joint} -> Link({UNFLIP[i]}) (a half turn that reverses the"
        f" axis, and back), or {kind}({name} in {_negated(bounds)}{flag}) with the"
        f" {value} value the negative of yours"
    )


def _angle(value: float) -> str:
    """An angle as a multiple of pi where it is one (pi/4, -pi/2), else to 10 digits."""
    for den in (1, 2, 3, 4, 6, 8, 12):
        num = value * den / math.pi
        if abs(num - round(num)) < 1e-12 and round(num) != 0:
            return _pi_fraction(round(num), den)
    return f"{value:.10g}"


def _pi_fraction(n: int, den: int) -> str:
    """``n*pi/den`` as written: ``pi``, ``-pi/2``, ``3*pi/4``."""
    top = "pi" if abs(n) == 1 else f"{abs(n)}*pi"
    return ("-" if n < 0 else "") + (top if den == 1 else f"{top}/{den}")


def _negate(text: str) -> str:
    return text[1:] if text.startswith("-") else ("0" if text == "0" else f"-{text}")


def urdf_habit(call: ast.Call, number: Number) -> SourceError | None:
    """The error for a URDF habit in the component call ``call``, or None."""
    keywords = _keywords(call)
    habit = _joint_habit(call, keywords, number) if call.func in JOINTS else None
    offsets = [keywords[k] for k in ("xyz", "rpy", "origin") if k in keywords]
    if habit is None and offsets:
        habit = _offset_habit(call.func, offsets, number)
    return habit


def _joint_habit(
    call: ast.Call, keywords: dict[str, ast.Keyword], number: Number
) -> SourceError | None:
    """``axis=`` or ``limit=``/``lower=``/``upper=`` on a Revolute or Prismatic."""
    if "axis" in keywords:
        return _axis_habit(call, keywords["axis"], number)
    limit = next((keywords[k] for k in ("limit", "lower", "upper") if k in keywords), None)
    return _limit_habit(call, limit, number) if limit is not None else None


def _is_direction(axis: list[float] | None) -> bool:
    return axis is not None and len(axis) == 3 and any(axis)


def _axis_habit(call: ast.Call, arg: ast.Keyword, number: Number) -> SourceError:
    """``Revolute(axis=(0, 0, 1))``: the joint named by its variable."""
    kind = call.func
    axis = _numbers(arg.value, number)
    default = "(-pi, pi)" if kind == "Revolute" else "(0, 1)"
    bounds = _bounds_text(call, number, default)
    names = "yaw, pitch or roll" if kind == "Revolute" else "x, y or z"
    if not _is_direction(axis):
        return SourceError(
            f"{kind} has no axis=: it names its axis by its variable ({names}:"
            f" {kind}({'yaw' if kind == 'Revolute' else 'x'} in {bounds}))",
            arg.span,
        )
    what = _joint_for_axis(kind, axis, bounds, _flag_text(call))
    return SourceError(
        f"{kind} has no axis=; it {'turns about' if kind == 'Revolute' else 'moves along'}"
        f" an axis of its own frame named by its variable ({names}); for"
        f" axis=({', '.join(_g(a) for a in axis)}) write {what}",
        arg.span,
    )


def _limit_habit(call: ast.Call, arg: ast.Keyword, number: Number) -> SourceError:
    """``Revolute(limit=(lo, hi))``: the bounds go with the variable."""
    kind = call.func
    variable = "yaw" if kind == "Revolute" else "x"
    bounds = _bounds_text(call, number, "(lo, hi)")
    return SourceError(
        f"{kind} has no limit=, lower= or upper=: its bounds come with its variable, as in"
        f" {kind}({variable} in {bounds}{_flag_text(call)})",
        arg.span,
    )


def _link_keywords(arg: ast.Keyword, number: Number) -> list[str]:
    """``xyz=(0, 0, 0.1)`` as a Link's ``z=0.1`` (``rpy=``: roll, pitch, yaw)."""
    values = _numbers(arg.value, number) or []
    names = ("roll", "pitch", "yaw") if arg.name == "rpy" else ("x", "y", "z")
    if len(values) != 3:
        return [f"{n}=..." for n in names]
    return [f"{n}={_g(v)}" for n, v in zip(names, values) if v != 0]


def _offset_habit(kind: str, offsets: list[ast.Keyword], number: Number) -> SourceError:
    """``Link(xyz=..., rpy=...)``, ``Revolute(origin=...)``: a Link's own keywords."""
    parts = [part for arg in offsets for part in _link_keywords(arg, number)]
    link = f"Link({', '.join(parts)})"
    if kind == "Link":
        message = (
            f"Link takes x=, y=, z=, roll=, pitch=, yaw= (the same rotation as a URDF rpy):"
            f" write {link}"
        )
    else:
        message = (
            f"{kind} has no {offsets[0].name}=: an offset is a Link of its own before it,"
            f" as in {link} -> {kind}(...)"
        )
    return SourceError(message, offsets[0].span)


def negative_axis(node: ast.Expr, kind: str, call: ast.Call | None = None) -> SourceError | None:
    """The error for ``Revolute(-pitch)`` (a negative axis written as a positional), or None."""
    name = _negated_name(node)
    names = ANGLE_OF_AXIS if kind == "Revolute" else SLIDE_OF_AXIS
    if kind not in JOINTS or name not in names.values():
        return None
    flag = _flag_text(call) if call is not None else ""
    return negative_axis_error(kind, name, None, node.span, flag)


def _negated_name(node: ast.Expr) -> str | None:
    """``x`` of ``-x``, or None."""
    negated = isinstance(node, ast.UnaryOp) and node.op == "-"
    return node.operand.id if negated and isinstance(node.operand, ast.Name) else None


def negative_axis_error(
    kind: str, name: str, bounds: tuple[str, str] | None, span, flag: str = ""
) -> SourceError:
    """``-pitch``: what to write for a joint about (along) the negative axis ``name``."""
    names = ANGLE_OF_AXIS if kind == "Revolute" else SLIDE_OF_AXIS
    i = {v: k for k, v in names.items()}[name]
    lo, hi = bounds or ("lo", "hi")
    neg = (
        f"({_neg(hi)}, {_neg(lo)})" if bounds else "(-hi, -lo)"
    )  # the same range, seen the other way
    about = "about" if kind == "Revolute" else "along"
    return SourceError(
        f"an axis cannot be negated; for a {kind} {about} -{name} write"
        f" Link({FLIP[i]}) -> {kind}({name} in ({lo}, {hi}){flag}) -> Link({UNFLIP[i]}) (a half"
        f" turn that reverses the axis, and back), or {kind}({name} in {neg}{flag}) with the"
        " joint's value the negative of yours",
        span,
    )


def _neg(text: str) -> str:
    text = text.strip()
    if text in ("0", "0.0"):
        return text
    if text.startswith("-"):
        return text[1:].strip()
    return f"-{text}" if all(c.isalnum() or c in "._" for c in text) else f"-({text})"
