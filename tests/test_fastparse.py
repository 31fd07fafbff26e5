"""The fast parser (``syntax/fastparse.py``) against lark's, the language's reference: on
every statement it accepts, the same AST with the same positions; whatever lark refuses, it
refuses too (and lark reports)."""

from __future__ import annotations

import dataclasses

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mperl_compiler.diagnostics import SourceError
from mperl_compiler.syntax import parse as lark_parse
from mperl_compiler.syntax.fastparse import GiveUp, parse_statement

from .test_fuzz import EXAMPLES, mutated


def dump(node):
    """A node as plain data, positions included (the AST's equality leaves them out)."""
    if isinstance(node, list):
        return [dump(x) for x in node]
    if dataclasses.is_dataclass(node):
        out = {f.name: dump(getattr(node, f.name)) for f in dataclasses.fields(node)}
        out["_class"] = type(node).__name__
        return out
    return node


def same_as_lark(text: str, strict: bool = True) -> int:
    """Check every piece of ``text``; returns how many the fast parser accepted.  ``strict``:
    it must accept every piece lark accepts, too."""
    accepted = 0
    for piece in lark_parse.split_statements(text):
        chunk = text[piece.start : piece.end]
        try:
            mine = parse_statement(chunk, piece.line, piece.start)
        except GiveUp:
            if strict:
                try:
                    lark_parse._parse_piece_lark(chunk, text, piece)
                except SourceError:
                    continue
                raise AssertionError(
                    f"lark accepts what the fast parser gave up: {chunk!r}"
                ) from None
            continue
        accepted += 1
        reference = lark_parse._parse_piece_lark(chunk, text, piece)  # raises if lark refuses
        assert dump(mine) == dump(reference), chunk
    return accepted


def test_the_examples_parse_alike_and_fast():
    for name, text in EXAMPLES.items():
        pieces = lark_parse.split_statements(text)
        assert same_as_lark(text) == len(pieces), name  # every statement takes the fast path


EXPRESSIONS = [
    "1", "-x", "+-2", "2**-3**2", "-2**2", "(1+2)*3", "3*(1+2)", "((1))", "a.b.c", "D(R)[0].head",
    "Decompose(S)[1 + 1]", "f()", "f(a, b,)", "f(a=1, b in (0, 1), c)", "(1,)", "()",
    "(1, 2, 3,)", "{R0.yaw: 0.3, A.B.c: -1,}", "{}", '"a b"', "?", "A -> B -> C(x=1)",
    "1e5 + .5 - 3. * 2E-3 / 1.e+2", "sqrt(2)*sin(pi/4)", "(\n1,\n  2)", "f(a # comment\n, b)",
    "inx", "componentx",
]  # fmt: skip


@settings(max_examples=300, deadline=None, database=None)
@given(st.lists(st.sampled_from(EXPRESSIONS), min_size=1, max_size=4), st.sampled_from(
    ["X = {}\n", "Y = {} -> {}\n", "Move(RS, {}, {})\n", "component C(a, b={}) = {}\n",
     "  Z = Beam(length={})  # c\n", "\n\n# only a comment\n", "Anchor({}, {}, rpy={})"]
))  # fmt: skip
def test_generated_statements_parse_alike(parts, template):
    holes = template.count("{}")
    text = template.format(*(parts * holes)[:holes])
    same_as_lark(text)


@settings(
    max_examples=200, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow]
)
@given(mutated())
def test_mutated_examples_parse_alike(text):
    same_as_lark(text, strict=False)  # (a stray character or two: either may be refused)
