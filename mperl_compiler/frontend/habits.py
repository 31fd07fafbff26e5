"""Habits from URDF, answered with what to write in MPERL instead (issue 14, item 5).

A URDF joint has an ``axis`` vector, an ``origin`` with ``xyz``/``rpy`` and a ``limit``; a
URDF-minded user writes ``Revolute(limit=(lo, hi))``, ``Link(xyz=(...), rpy=(...))`` or
negative axis.  MPERL names the axis by the joint's variable (``yaw`` turns about the frame's
own z, ``pitch`` about y, ``roll`` about x; a slide moves along ``x``, ``y`` or ``z``) and puts
offsets in a ``Link`` before the joint.  ``urdf_habit`` looks at a component call as written
and, where it sees such a habit, returns the error that says exactly what to write, with the
file's own numbers filled in.

(The URDF ``rpy`` is the same rotation as a Link's: ``Rz(yaw)·Ry(pitch)·Rx(roll)``.)
"""

from __future__ import annotations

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
    """``limit=``/``lower=``/``upper=`` on a Revolute or Prismatic (``axis=(ax, ay, az)``
    is MPERL now: ``kinds/base.py`` checks it)."""
    limit = next((keywords[k] for k in ("limit", "lower", "upper") if k in keywords), None)
    return _limit_habit(call, limit, number) if limit is not None else None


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
