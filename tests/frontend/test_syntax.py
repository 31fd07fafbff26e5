"""The parser and the arithmetic evaluator: grammar coverage, positions, recovery, safety."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from mperl_compiler.diagnostics import SourceError, SourceErrors, Span
from mperl_compiler.frontend import ast
from mperl_compiler.frontend.evaluate import evaluate
from mperl_compiler.frontend.parse import grammar_text, parse, split_statements

EXAMPLES = sorted((Path(__file__).resolve().parents[2] / "examples").glob("*.mperl"))


def expr(text: str) -> ast.Expr:
    """The expression bound in ``X = text``."""
    (statement,) = parse(f"X = {text}\n").statements
    assert isinstance(statement, ast.Binding)
    return statement.value


def value(text: str) -> float:
    return evaluate(expr(text))


def errors(text: str) -> list[SourceError]:
    with pytest.raises(SourceErrors) as info:
        parse(text)
    return info.value.errors


def test_grammar_is_found_and_documents_the_language():
    text = grammar_text()
    assert "start:" in text and "component_def" in text and "Clone" in text


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_examples_parse(path):
    module = parse(path.read_text("utf-8"))
    assert module.statements
    assert all(isinstance(s, ast.Statement) for s in module.statements)


def test_statements_and_their_shapes():
    module = parse(
        "# a comment\n"
        "R0 = Revolute(yaw in (-pi/2, pi/2), actuated)  # trailing comment\n"
        "\n"
        'B = Beam(length=?, geometry="arm.stl")\n'
        "Arm = R0 -> B -> Revolute()\n"
        "component Leg(L, lo=0.1) = Revolute(actuated) -> Beam(length in (lo, L))\n"
        "Actuate(Arm, {R0.yaw: 0.3, Arm2.R0.yaw: 0.1})\n"
        "E = Decompose(S)[1].head\n"
    )
    r0, b, arm, leg, actuate, e = module.statements
    assert r0 == ast.Binding(
        "R0",
        ast.Call(
            "Revolute",
            [
                ast.Bound(
                    "yaw",
                    ast.Tuple(
                        [
                            ast.BinOp("/", ast.UnaryOp("-", ast.Name("pi")), ast.Number(2.0)),
                            ast.BinOp("/", ast.Name("pi"), ast.Number(2.0)),
                        ]
                    ),
                ),
                ast.Positional(ast.Name("actuated")),
            ],
        ),
    )
    assert b.value.args == [
        ast.Keyword("length", ast.Unknown()),
        ast.Keyword("geometry", ast.String("arm.stl")),
    ]
    assert isinstance(arm.value, ast.ChainExpr) and len(arm.value.items) == 3
    assert len(arm.value.arrows) == 2
    assert isinstance(leg, ast.ComponentDef)
    assert [p.name for p in leg.params] == ["L", "lo"]
    assert leg.params[1].default == ast.Number(0.1)
    table = actuate.call.args[1].value
    assert [ast.dotted(p.key) for p in table.items] == ["R0.yaw", "Arm2.R0.yaw"]
    assert e.value == ast.Attribute(
        ast.Index(ast.Call("Decompose", [ast.Positional(ast.Name("S"))]), ast.Number(1.0)), "head"
    )


def test_positions_are_file_positions():
    module = parse("\n\nA = Revolute()\n  \nArm = A -> Beam(length=1)\n")
    binding = module.statements[1]
    assert binding.name_span == Span(5, 1, 5, 4)
    chain = binding.value
    assert chain.arrows == [Span(5, 9, 5, 11)]
    beam = chain.items[1]
    assert (beam.span.line, beam.span.column, beam.span.end_column) == (5, 12, 26)
    source = "\n\nA = Revolute()\n  \nArm = A -> Beam(length=1)\n"
    assert source[beam.start : beam.end] == "Beam(length=1)"


def test_a_call_may_span_lines():
    module = parse("Actuate(Arm, {\n    R0.yaw: 0.3,   # first\n    R1.yaw: 0.1,\n})\nX = 1\n")
    assert len(module.statements) == 2
    assert module.statements[1].span.line == 5


def test_trailing_commas_and_tuples():
    assert expr("(1, 2, 3,)") == ast.Tuple([ast.Number(1.0), ast.Number(2.0), ast.Number(3.0)])
    assert expr("(1,)") == ast.Tuple([ast.Number(1.0)])
    assert expr("()") == ast.Tuple([])
    assert expr("(1)") == ast.Number(1.0)


@pytest.mark.parametrize(
    "text, expected",
    [
        ("1 + 2 * 3", 7.0),
        ("(1 + 2) * 3", 9.0),
        ("1 - 2 - 3", -4.0),
        ("2 ** 3 ** 2", 512.0),
        ("-2 ** 2", -4.0),
        ("2 ** -1", 0.5),
        ("--3", 3.0),
        ("+3", 3.0),
        ("8 / 4 / 2", 1.0),
        ("pi", math.pi),
        ("sqrt(2) / 2", math.sqrt(2) / 2),
        ("atan2(1, 1)", math.pi / 4),
        ("cos(2*pi/3)", math.cos(2 * math.pi / 3)),
        ("1e-3", 0.001),
        (".5", 0.5),
        ("(-8) ** 2", 64.0),
    ],
)
def test_arithmetic(text, expected):
    assert value(text) == pytest.approx(expected)


@pytest.mark.parametrize(
    "text, message, column",
    [
        ("1 / 0", "division by zero", 9),
        ("1 / (2 - 2)", "division by zero", 10),
        ("10 ** 400", "the result is too large", 5),
        ("1e999", "the number 1e999 is not a finite number", 5),
        ("1e308 * 10", "the result is not a finite number", 5),
        ("sqrt(-1)", "sqrt(-1) is undefined", 5),
        ("0 ** -1", "zero cannot be raised to a negative power", 5),
        ("(-8) ** (1/3)", "a negative number (-8) cannot be raised to a fractional power", 5),
        ("atan2(1)", "atan2 takes 2 arguments, not 1", 5),
        ("sine(1)", "'sine' is not a function of numbers; did you mean 'sin'?", 5),
        ('1 + "a"', "expected a number, found a string", 9),
    ],
)
def test_arithmetic_errors_point_at_the_cause(text, message, column):
    with pytest.raises(SourceError) as info:
        value(text)
    assert info.value.message.startswith(message)
    assert info.value.span.column == column


def test_long_and_deep_expressions_do_not_overflow_the_stack():
    assert value("+".join(["1"] * 9990)) == 9990  # within MAX_STATEMENT_TOKENS (20,000)
    assert value("(" * 3000 + "1" + ")" * 3000) == 1
    assert value("-" * 10001 + "1") == -1


def test_several_syntax_errors_in_one_run():
    found = errors("A = Beam(length=)\nB = Revolute()\nC = A -> -> B\nD = (1, 2\nE = 1\n")
    assert [(e.span.line, e.span.column) for e in found] == [(1, 17), (3, 10), (4, 5)]
    assert found[0].message == "unexpected ')'; expected an expression"
    assert found[2].message == "this '(' is never closed; expected ')'"


def test_a_forgotten_bracket_does_not_hide_the_next_statements():
    found = errors(
        "R0 = Revolute(yaw in (-1, 1), actuated\nR1 = Revolute(\nR2 = Beam(length=1 2)\n"
    )
    assert [e.span.line for e in found] == [1, 2, 3]


@pytest.mark.parametrize(
    "text, message",
    [
        (
            "R0 = Revolute(yaw in (-1, 1) actuated)\n",
            "unexpected name 'actuated'; expected ')' or ','",
        ),
        ("R0 Revolute()\n", "unexpected name 'Revolute'; expected '=' or '('"),
        ("A = B C\n", "unexpected name 'C'; expected end of line"),
        ("A = B)\n", "unexpected ')'; expected end of line"),
        ("X = 1 +\n", "unexpected end of line; expected an expression"),
        ("X = $\n", "unexpected character '$'; expected an expression"),
        ('X = "abc\n', "this string is not closed: it needs a '\"' on the same line"),
        ("component = 3\n", "'component' is a reserved word; choose another name"),
        ("X = {R0.yaw 1}\n", "unexpected number 1; expected ':'"),
        ("X = R0.\n", "unexpected end of line; expected a name"),
    ],
)
def test_syntax_error_messages(text, message):
    (error,) = errors(text)
    assert error.message == message


def test_splitting_ignores_brackets_in_strings_and_comments():
    text = 'A = Beam(geometry="(")  # (\nB = 1\n'
    pieces = split_statements(text)
    assert [(p.line, p.unclosed) for p in pieces] == [(1, ()), (2, ())]


def test_equality_ignores_layout():
    a = parse("Arm = R0 -> Beam(length = 1)\n")
    b = parse("\n\nArm   =R0->Beam(\n  length=1,\n)\n")
    assert a.statements == b.statements


def test_empty_and_comment_only_files():
    assert parse("").statements == []
    assert parse("# nothing\n\n   # here\n").statements == []
    assert len(parse("X = 1").statements) == 1  # no final newline
