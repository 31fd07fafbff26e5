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
    return _Writer(width).layout(value, indent, used)


class _Writer:
    """One literal's layout.  Every value's one-line text is made once (``flat``, kept by
    the value's identity while the literal is written): the layout asks for a value's text
    and then for its parts', and without the memo a deep table cost time quadratic in its
    depth (seconds for a long chain's MODEL)."""

    def __init__(self, width: int):
        self.width = width
        self.memo: dict[int, str] = {}
        self.held: list = []  # the values memoised: their ids stay theirs while we write

    def layout(self, value, indent: int, used: int) -> str:
        if _is_identity(value):
            return "I4"
        flat = self.flat(value)
        if used + len(flat) <= self.width or not isinstance(value, (dict, list, tuple)):
            return flat
        if not value:
            return flat
        call = _pose_call(value)
        if call is not None:  # P4(...) past the width: its numbers filled onto lines
            name, numbers = call
            pad = " " * (indent + 4)
            return f"{name}(\n" + _fill(numbers, pad, self.width) + "\n" + " " * indent + ")"
        if isinstance(value, dict):
            return self._layout_dict(value, indent)
        return self._layout_sequence(value, indent)

    def _layout_dict(self, value: dict, indent: int) -> str:
        """A dict past the width: plain values filled onto lines, else one item a line."""
        pad = " " * (indent + 4)
        if all(not isinstance(v, (dict, list, tuple)) for v in value.values()):
            pieces = [f"{self.flat(k)}: {self.flat(v)}" for k, v in value.items()]
            return "{\n" + _fill(pieces, pad, self.width) + "\n" + " " * indent + "}"
        items = []
        for k, v in value.items():
            key = f"{self.flat(k)}: "
            inner = self.layout(v, indent + 4, indent + 4 + len(key) + 1)
            items.append(pad + key + inner)
        return "{\n" + ",\n".join(items) + ",\n" + " " * indent + "}"

    def _layout_sequence(self, value: list | tuple, indent: int) -> str:
        """A list or tuple past the width: flat elements filled onto lines, else one a
        line."""
        pad = " " * (indent + 4)
        open_, close = ("[", "]") if isinstance(value, list) else ("(", ")")
        pieces = [self.flat(v) for v in value]
        fits = all(len(pad) + len(p) + 1 <= self.width for p in pieces)
        if fits and not any(isinstance(v, dict) for v in value):
            return open_ + "\n" + _fill(pieces, pad, self.width) + "\n" + " " * indent + close
        items = [pad + self.layout(v, indent + 4, indent + 4 + 1) for v in value]
        return open_ + "\n" + ",\n".join(items) + ",\n" + " " * indent + close

    def flat(self, value) -> str:
        """``value`` on one line (the identity as ``I4``)."""
        if not isinstance(value, (dict, list, tuple)):
            return py_string(value) if isinstance(value, str) else repr(value)
        key = id(value)
        text = self.memo.get(key)
        if text is None:
            text = self.memo[key] = self._flat_container(value)
            self.held.append(value)
        return text

    def _flat_container(self, value) -> str:
        if _is_identity(value):
            return "I4"
        call = _pose_call(value)
        if call is not None:
            return f"{call[0]}({', '.join(call[1])})"
        if isinstance(value, dict):
            return (
                "{" + ", ".join(f"{self.flat(k)}: {self.flat(v)}" for k, v in value.items()) + "}"
            )
        inner = ", ".join(self.flat(v) for v in value)
        if isinstance(value, list):
            return "[" + inner + "]"
        return "(" + inner + ("," if len(value) == 1 else "") + ")"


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
