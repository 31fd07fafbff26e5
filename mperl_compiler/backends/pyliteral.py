"""Python literals as a compact table for data the formatter is told to leave alone
(``data_literal``, between ``# fmt: off`` and ``# fmt: on``): one line where it fits,
else one element per line with a trailing comma as ``ruff format`` would, except that flat
elements (numbers, short rows, a dict's plain values) are filled onto lines.  A 4x4 pose is
written ``I4`` (the identity), ``T4(x, y, z)`` (a translation) or ``P4(...)`` (its top three
rows), names the generated module defines; a table of frames is mostly poses, and four
lines each made half of a controller's MODEL."""

from __future__ import annotations

from ..frontend.escape import py_string

WIDTH = 100
IDENTITY = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]


def data_literal(value, indent: int = 0, used: int = 0, width: int = WIDTH) -> str:
    """``value`` as source at block indentation ``indent`` (``used`` columns taken on its
    first line), compact, for a table of data that a formatter leaves as it is: lists of
    flat elements (numbers, short rows) and dicts of flat values filled onto lines of at
    most ``width`` columns, and the 4x4 identity written ``I4`` (a name the generated
    module defines)."""
    return _layout(value, indent, used, width)


def _layout(value, indent: int, used: int, width: int) -> str:
    if _is_identity(value):
        return "I4"
    flat = _flat(value)
    if used + len(flat) <= width or not isinstance(value, (dict, list, tuple)) or not value:
        return flat
    pad = " " * (indent + 4)
    call = _pose_call(value)
    if call is not None:  # P4(...) past the width: its numbers filled onto lines
        name, numbers = call
        return f"{name}(\n" + _fill(numbers, pad, width) + "\n" + " " * indent + ")"
    if isinstance(value, dict):
        return _layout_dict(value, indent, width)
    return _layout_sequence(value, indent, width)


def _layout_dict(value: dict, indent: int, width: int) -> str:
    """A dict past the width: plain values filled onto lines, else one item a line."""
    pad = " " * (indent + 4)
    if all(not isinstance(v, (dict, list, tuple)) for v in value.values()):
        pieces = [f"{_flat(k)}: {_flat(v)}" for k, v in value.items()]
        return "{\n" + _fill(pieces, pad, width) + "\n" + " " * indent + "}"
    items = []
    for k, v in value.items():
        key = f"{_flat(k)}: "
        inner = _layout(v, indent + 4, indent + 4 + len(key) + 1, width)
        items.append(pad + key + inner)
    return "{\n" + ",\n".join(items) + ",\n" + " " * indent + "}"


def _layout_sequence(value: list | tuple, indent: int, width: int) -> str:
    """A list or tuple past the width: flat elements filled onto lines, else one a line."""
    pad = " " * (indent + 4)
    open_, close = ("[", "]") if isinstance(value, list) else ("(", ")")
    pieces = [_flat(v) for v in value]
    fits = all(len(pad) + len(p) + 1 <= width for p in pieces)
    if fits and not any(isinstance(v, dict) for v in value):
        return open_ + "\n" + _fill(pieces, pad, width) + "\n" + " " * indent + close
    items = [pad + _layout(v, indent + 4, indent + 4 + 1, width) for v in value]
    return open_ + "\n" + ",\n".join(items) + ",\n" + " " * indent + close


def _is_matrix4(value) -> bool:
    """A 4x4 of floats, as nested lists."""
    rows = value if isinstance(value, list) and len(value) == 4 else []
    return bool(rows) and all(_is_row4(r) for r in rows)


def _is_row4(row) -> bool:
    return isinstance(row, list) and len(row) == 4 and all(type(v) is float for v in row)


def _is_identity(value) -> bool:
    return _is_matrix4(value) and value == IDENTITY


def _pose_call(value) -> tuple[str, list[str]] | None:
    """A 4x4 pose (floats, last row exactly 0, 0, 0, 1) as ``("T4", [x, y, z])`` where its
    rotation is exactly the identity, else ``("P4", its top three rows)``; None otherwise.
    Exactly: the numbers are compared by their text, so that -0.0 stays -0.0."""
    if not _is_matrix4(value):
        return None
    text = [[repr(v) for v in row] for row in value]
    if text[3] != ["0.0", "0.0", "0.0", "1.0"]:
        return None
    if [row[:3] for row in text[:3]] == _IDENTITY_TEXT:
        return "T4", [row[3] for row in text[:3]]
    return "P4", [v for row in text[:3] for v in row]


_IDENTITY_TEXT = [["1.0", "0.0", "0.0"], ["0.0", "1.0", "0.0"], ["0.0", "0.0", "1.0"]]


def _fill(pieces: list[str], pad: str, width: int) -> str:
    """``pieces`` joined by ``, `` onto lines indented by ``pad``, each at most ``width``."""
    rows, line = [], ""
    for p in pieces:
        if line and len(pad) + len(line) + len(p) + 1 > width:
            rows.append(pad + line.rstrip())
            line = ""
        line += p + ", "
    rows.append(pad + line.rstrip())
    return "\n".join(rows)


def _flat(value) -> str:
    """``value`` on one line (the identity as ``I4``)."""
    if _is_identity(value):
        return "I4"
    call = _pose_call(value)
    if call is not None:
        return f"{call[0]}({', '.join(call[1])})"
    if isinstance(value, str):
        return py_string(value)
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_flat(k)}: {_flat(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(_flat(v) for v in value) + "]"
    if isinstance(value, tuple):
        inner = ", ".join(_flat(v) for v in value)
        return "(" + inner + ("," if len(value) == 1 else "") + ")"
    return repr(value)
