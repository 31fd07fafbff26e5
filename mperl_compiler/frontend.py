"""The front end in one call: a ``.mperl`` file to a checked :class:`~.ir.Program`.

``load`` is what the command line and the tests use; it never imports anything heavy
(no sympy, numpy, trimesh), so ``mperlc check`` starts fast.
"""

from __future__ import annotations

from pathlib import Path

from .diagnostics import SourceError, Span
from .ir import Program
from .semantics import resolve
from .syntax.parse import parse


def decode_source(raw: bytes) -> str:
    """The text of a source file; bytes that are not UTF-8 are an error at their line:col."""
    if raw.startswith(b"\xef\xbb\xbf"):  # a UTF-8 byte order mark, as some editors write
        raw = raw[3:]
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as error:
        before = raw[: error.start]
        line = before.count(b"\n") + 1
        line_start = before.rfind(b"\n") + 1
        column = len(before[line_start:].decode("utf-8")) + 1
        bad = raw[error.start : error.end]
        raise SourceError(
            f"this file is not valid UTF-8 (byte {' '.join(f'0x{b:02x}' for b in bad)});"
            " save it as UTF-8",
            Span(line, column, line, column + 1),
        ) from None


def read_source(path: str | Path) -> str:
    """Read a source file as UTF-8 (OSError propagates: the caller says what went wrong)."""
    return decode_source(Path(path).read_bytes())


def load(path: str, text: str | None = None) -> Program:
    """Parse and check ``path`` (or ``text``, reported as ``path``) into a Program.

    Raises :class:`~.diagnostics.SourceError` / :class:`~.diagnostics.SourceErrors`.
    """
    if text is None:
        text = read_source(path)
    return resolve(parse(text), str(path), text)
