"""Source positions, compiler errors and their rendering.

Every error that reaches a user names a place in the source: ``file:line:col: error: message``,
then the source line and a caret under the column.  Stages raise :class:`SourceError`; the
command line collects and prints them.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field

from .frontend.escape import terminal


@dataclass(frozen=True)
class Span:
    """A place in the source: 1-based line and column of the first character."""

    line: int
    column: int
    end_line: int | None = None
    end_column: int | None = None


NOWHERE = Span(1, 1)


class CompileError(Exception):
    """Base of every error the compiler reports to a user (never a traceback)."""


@dataclass
class SourceError(CompileError):
    """An error in the user's source, with the place it refers to."""

    message: str
    span: Span | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)
    severity: str = "error"

    def __post_init__(self) -> None:
        super().__init__(self.message)

    def __str__(self) -> str:
        return self.message


class SourceErrors(CompileError):
    """Several errors found in one run (the parser and the checker recover where they can)."""

    def __init__(self, errors: list[SourceError]):
        super().__init__("; ".join(e.message for e in errors))
        self.errors = errors


def did_you_mean(name: str, candidates) -> str:
    """A ``did you mean 'X'?`` suffix for a misspelt name, or an empty string."""
    close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    return f"; did you mean '{close[0]}'?" if close else ""


def _source_and_caret(line: str, span) -> list[str]:
    """The source line of ``span`` (a window around it where the line is long) and the caret
    line under it, marking the span's width on that line."""
    # One column per character: tabs become one space, invisible characters a visible mark.
    text = "".join(c if c.isprintable() else " " if c == "\t" else "\ufffd" for c in line)
    width = 1
    if span.end_line == span.line and span.end_column and span.end_column > span.column:
        width = span.end_column - span.column
    text, column, width = _window(text, span.column - 1, width)
    return [f"    {text}", "    " + " " * column + "^" + "~" * (width - 1)]


def _window(text: str, column: int, width: int) -> tuple[str, int, int]:
    """A line longer than 120 characters cut to 100 around ``column`` (a generated line is
    not shown whole), with the column and width of the span in the cut."""
    if len(text) <= 120:
        return text, column, width
    first = max(0, column - 50)
    last = first + 100
    column = column - first + (3 if first else 0)
    text = ("..." if first else "") + text[first:last] + ("..." if last < len(text) else "")
    return text, column, max(1, min(width, len(text) - column))


def render(error: SourceError, source: str, filename: str) -> str:
    """Format one error as ``file:line:col: error: message`` plus the line and a caret."""
    span = error.span or NOWHERE
    # Lines as the parser counts them: only "\n" ends one (splitlines would also split at
    # form feeds and U+2028, and the caret would land on the wrong line).
    lines = [line.removesuffix("\r") for line in source.split("\n")]
    # The file's name and the message may hold the user's strings (a geometry= path): shown,
    # never acted on by the terminal.
    head = f"{terminal(filename)}:{span.line}:{span.column}: {error.severity}:"
    out = [f"{head} {terminal(error.message)}"]
    if 1 <= span.line <= len(lines):
        out += _source_and_caret(lines[span.line - 1], span)
    out.extend(f"note: {terminal(note)}" for note in error.notes)
    return "\n".join(out)
