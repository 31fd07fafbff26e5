"""Reading a source and the front end in one call: a ``.mperl`` file to a checked
:class:`~mperl_compiler.ir.Program`.

``load`` is what the command line and the tests use; it never imports anything heavy
(no sympy, numpy, trimesh), so ``mperlc check`` starts fast.
"""

from __future__ import annotations

import re
from pathlib import Path

from ..diagnostics import SourceError, Span
from ..ir import Program
from ..kinds import KINDS
from .check import resolve
from .limits import (
    MAX_COMPONENTS,
    MAX_JOINT_VARIABLES,
    MAX_LINES,
    MAX_NODES,
    MAX_SOURCE_BYTES,
)
from .parse import parse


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
    """Read a source file as UTF-8 (OSError propagates: the caller says what went wrong).
    A file past the size limit is refused having read no more than the limit."""
    with open(path, "rb") as file:
        raw = file.read(MAX_SOURCE_BYTES + 1)
    if len(raw) > MAX_SOURCE_BYTES:
        raise _too_long(raw)
    return decode_source(raw)


def load(path: str, text: str | None = None) -> Program:
    """Parse and check ``path`` (or ``text``, reported as ``path``) into a Program.

    Raises :class:`~.diagnostics.SourceError` / :class:`~.diagnostics.SourceErrors`.
    """
    if text is None:
        text = read_source(path)
    check_size(text)
    check_counts(text)
    return resolve(parse(text), str(path), text)


def check_size(text: str) -> None:
    """Refuse, at once, a source past the size limits (``limits``): before any parsing, so
    that a generated file gone wrong gets its answer in milliseconds."""
    if len(text) > MAX_SOURCE_BYTES:  # (a cheap test first: characters are 1 to 4 bytes)
        raw = text.encode("utf-8", "surrogatepass")
        if len(raw) > MAX_SOURCE_BYTES:
            raise _too_long(raw)
    lines = text.count("\n") + (0 if text.endswith("\n") or not text else 1)
    if lines > MAX_LINES:
        raise SourceError(
            f"this file has more than {MAX_LINES:,} lines, the most a source may have",
            Span(MAX_LINES + 1, 1),
        )


def check_counts(text: str) -> None:
    """Before parsing: refuse a file whose component calls (``Beam(``, ...) or motor and sensor
    flags alone pass ``MAX_COMPONENTS`` or ``MAX_NODES``, at the call or flag past it.  Each
    such call outside a ``component`` definition makes at least one component, each flag at
    least one node, so these counts never exceed the real ones; the checker counts exactly
    later.  (Parsing 10,000 components first would take seconds.)"""
    components = nodes = joints = 0
    for m in _COUNTABLE.finditer(text):
        kind, flag = m.group("kind"), m.group("flag")
        if kind in _JOINT_VARIABLES:  # a component kind's call
            components += 1
            joints += _JOINT_VARIABLES[kind]
            problem = _component_count_problem(components, joints)
            if problem is not None:
                raise _at(text, m.start("kind"), problem)
        elif flag is not None:
            nodes += 1
            if nodes > MAX_NODES:
                raise _at(
                    text,
                    m.start("flag"),
                    f"this is motor or sensor number {nodes}, but"
                    f" the bus addresses only {MAX_NODES} nodes (1 to {MAX_NODES}; 0 is"
                    " broadcast, 127 the host)",
                )


def _component_count_problem(components: int, joints: int) -> str | None:
    if joints > MAX_JOINT_VARIABLES:
        return (
            f"this takes the robot to {joints:,} joint variables or more; the solvers"
            f" take at most {MAX_JOINT_VARIABLES:,}"
        )
    if components > MAX_COMPONENTS:
        return f"this is component {components:,}; a robot has at most {MAX_COMPONENTS:,}"
    return None


# Each kind's joint variables (its axis, if it chooses one, and its other dynamics).
_JOINT_VARIABLES = {
    name: len(kind.dynamics) + (1 if kind.axis_choice else 0) for name, kind in KINDS.items()
}
# Comments, strings and component definitions are skipped (matched, not counted).
_COUNTABLE = re.compile(
    r'#[^\n]*|"[^"\n]*"|^component\b[^\n]*'
    r"|(?<![\w.])(?P<kind>[A-Z][A-Za-z]*)[ \t]*\(|(?<![\w.])(?P<flag>actuated|sensed)(?!\w)",
    re.MULTILINE,
)


def _at(text: str, at: int, message: str) -> SourceError:
    line = text.count("\n", 0, at) + 1
    column = at - (text.rfind("\n", 0, at) + 1) + 1
    return SourceError(message, Span(line, column))


def _too_long(raw: bytes) -> SourceError:
    head = raw[:MAX_SOURCE_BYTES].decode("utf-8", "ignore")
    line = head.count("\n") + 1
    column = len(head) - (head.rfind("\n") + 1) + 1
    return SourceError(
        f"this file is longer than {MAX_SOURCE_BYTES:,} bytes, the most a source may be"
        " (a robot is a page of text); it goes on past here",
        Span(line, column),
    )
