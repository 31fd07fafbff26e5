"""Python literals laid out the way ``ruff format`` / black would: one line if it fits,
otherwise one element per line with a trailing comma."""

from __future__ import annotations

from ..frontend.escape import py_string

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
