"""Fuzzing: mutated example robots only ever give the compiler's own errors.

Random edits (delete, duplicate or swap characters or tokens, insert odd characters, change
numbers) of the files in ``examples/`` must either compile or be reported as source errors:
the front end raises nothing but ``SourceError``/``SourceErrors``, and ``mperlc check``
returns 0 or 1, never 3 (internal error) and never prints a traceback.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mperl_compiler import cli
from mperl_compiler.diagnostics import SourceError, SourceErrors, render
from mperl_compiler.frontend import load

from .helpers import EXAMPLES, captured

TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*|\d+\.?\d*(?:[eE][+-]?\d+)?|->|\*\*|\S")
ODD = list("()[]{},.=?:-+*/\"#\\$@!<>'\t\n ") + ["\u00a0", "\x00", "é", "\r", "->", "**", "1e999"]
NUMBERS = ["0", "-1", "1e308", "1e-320", "10**400", "1/0", "pi", "?", "(1, 2)", "-0.0"]
# Issue 14's classes: numbers at the edges of every range and past them, URDF habits, hostile
# strings (a geometry= path that would end a comment or start an escape).
NUMBERS += ["1e300", "-1.7976931348623157e308", "5e-324", "1e-7", "1000.001", "2147.49", "3000"]
ODD += [
    "axis=(0, 0, 1), ",
    "xyz=(0.1, 0, 0), rpy=(0, 0, 1), ",
    "-pitch in (-1, 1), ",
    "limit=(-1, 1), ",
    'geometry="*/\\N{x}\\u"""", ',
    'geometry="a\x01\u00e9.stl", ',
]

pytestmark = pytest.mark.skipif(not EXAMPLES, reason="no examples yet")


@st.composite
def mutated(draw) -> str:
    """An example robot with one to three random edits."""
    text = EXAMPLES[draw(st.sampled_from(sorted(EXAMPLES)))]
    for _ in range(draw(st.integers(1, 3))):
        tokens = [m.span() for m in TOKEN.finditer(text)]
        op = draw(
            st.sampled_from(
                [
                    "delete",
                    "duplicate",
                    "swap",
                    "insert",
                    "delete token",
                    "duplicate token",
                    "swap tokens",
                    "number",
                    "delete line",
                    "duplicate line",
                ]
            )
        )
        at = draw(st.integers(0, max(0, len(text) - 1)))
        if op == "delete":
            text = text[:at] + text[at + 1 :]
        elif op == "duplicate":
            text = text[:at] + text[at : at + 1] + text[at:]
        elif op == "swap" and at + 1 < len(text):
            text = text[:at] + text[at + 1] + text[at] + text[at + 2 :]
        elif op == "insert":
            text = text[:at] + draw(st.sampled_from(ODD)) + text[at:]
        elif op == "number":
            numbers = [s for s in tokens if text[s[0]].isdigit()]
            if numbers:
                a, b = draw(st.sampled_from(numbers))
                text = text[:a] + draw(st.sampled_from(NUMBERS)) + text[b:]
        elif op in ("delete line", "duplicate line"):
            lines = text.split("\n")
            i = draw(st.integers(0, len(lines) - 1))
            lines[i : i + 1] = [] if op == "delete line" else [lines[i], lines[i]]
            text = "\n".join(lines)
        elif tokens:
            i = draw(st.integers(0, len(tokens) - 1))
            a, b = tokens[i]
            if op == "delete token":
                text = text[:a] + text[b:]
            elif op == "duplicate token":
                text = text[:b] + " " + text[a:b] + text[b:]
            elif op == "swap tokens" and i + 1 < len(tokens):
                c, d = tokens[i + 1]
                text = text[:a] + text[c:d] + text[b:c] + text[a:b] + text[d:]
    return text


@settings(
    max_examples=400, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow]
)
@given(mutated())
def test_front_end_gives_only_source_errors(text):
    try:
        load("fuzz.mperl", text)
    except SourceErrors as errors:
        assert errors.errors
        for error in errors.errors:
            assert error.span is not None and error.span.line >= 1 and error.span.column >= 1
            render(error, text, "fuzz.mperl")
    except SourceError as error:
        render(error, text, "fuzz.mperl")


@settings(
    max_examples=12, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow]
)
@given(mutated())
def test_check_never_reaches_an_internal_error(text):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / 'fuzz"""\\N{x}\n*\u00e9.mperl'  # a hostile name too
        path.write_text(text, encoding="utf-8")
        with captured() as output:
            code = cli.main(["check", str(path)])
    assert code in (0, 1), output.getvalue()
    assert "internal error" not in output.getvalue()
    assert "Traceback" not in output.getvalue()
