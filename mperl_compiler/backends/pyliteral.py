"""Python literals laid out the way ``ruff format`` / black would (``literal``: one line if
it fits, otherwise one element per line with a trailing comma), or as a compact table for
data the formatter is told to leave alone (``data_literal``, between ``# fmt: off`` and
``# fmt: on``: numbers filled onto lines, a matrix a few rows a line)."""

from __future__ import annotations

from ..escape import py_string

WIDTH = 100


def literal(value, indent: int = 0, used: int = 0, width: int = WIDTH) -> str:
    """``value`` as source, at block indentation ``indent``, ``used`` columns already taken
    on its first line."""
    flat = _flat(value)
    if used + len(flat) <= width or not isinstance(value, (dict, list, tuple)) or not value:
        return flat
    pad = " " * (indent + 4)
    if isinstance(value, dict):
        items = []
        for k, v in value.items():
            key = f"{_flat(k)}: "
            items.append(pad + key + literal(v, indent + 4, indent + 4 + len(key) + 1, width))
        return "{\n" + ",\n".join(items) + ",\n" + " " * indent + "}"
    open_, close = ("[", "]") if isinstance(value, list) else ("(", ")")
    items = [pad + literal(v, indent + 4, indent + 4 + 1, width) for v in value]
    return open_ + "\n" + ",\n".join(items) + ",\n" + " " * indent + close


def _flat(value) -> str:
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


def data_literal(value, indent: int = 0, used: int = 0, width: int = WIDTH) -> str:
    """``value`` as source like ``literal``, but lists whose elements are flat (numbers, short
    rows) filled onto lines of at most ``width`` columns, for a table of data that a formatter
    leaves as it is (``# fmt: off``)."""
    flat = _flat(value)
    if used + len(flat) <= width or not isinstance(value, (dict, list, tuple)) or not value:
        return flat
    pad = " " * (indent + 4)
    if isinstance(value, dict):
        items = []
        for k, v in value.items():
            key = f"{_flat(k)}: "
            items.append(pad + key + data_literal(v, indent + 4, indent + 4 + len(key) + 1, width))
        return "{\n" + ",\n".join(items) + ",\n" + " " * indent + "}"
    open_, close = ("[", "]") if isinstance(value, list) else ("(", ")")
    pieces = [_flat(v) for v in value]
    if all(
        len(pad) + len(p) + 1 <= width and not isinstance(v, dict) for p, v in zip(pieces, value)
    ):
        rows, line = [], ""
        for p in pieces:
            if line and len(pad) + len(line) + len(p) + 2 > width:
                rows.append(pad + line.rstrip())
                line = ""
            line += p + ", "
        rows.append(pad + line.rstrip())
        return open_ + "\n" + "\n".join(rows) + "\n" + " " * indent + close
    items = [pad + data_literal(v, indent + 4, indent + 4 + 1, width) for v in value]
    return open_ + "\n" + ",\n".join(items) + ",\n" + " " * indent + close
