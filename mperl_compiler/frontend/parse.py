"""Source text to :class:`~.ast.Module`, with syntax errors a user can act on.

A well-formed file is parsed in one go, the AST built inside lark's LALR parser.  A broken one
is cut into statements (a line break outside brackets ends one) and each is parsed again on
its own, so one run reports a syntax error in every broken statement instead of stopping at
the first; positions are shifted back to the whole file.  Lark's ``UnexpectedInput`` never escapes: it becomes a :class:`SourceError` that
says in plain words what was expected ("expected ')' or ','").
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache

from lark import Lark, Token, Transformer
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken
from lark.lark import PostLex

from ..diagnostics import SourceError, SourceErrors, Span
from ..resources import data_text
from . import ast
from .habits import negative_axis_error
from .limits import MAX_STATEMENT_TOKENS, MAX_TOKENS

OPEN = {"(": ")", "[": "]", "{": "}"}
CLOSE = set(OPEN.values())
_DEPTH = {"LPAR": 1, "LSQB": 1, "LBRACE": 1, "RPAR": -1, "RSQB": -1, "RBRACE": -1}


def grammar_text() -> str:
    """The grammar, ``grammar/mperl.lark`` of the running code's tree."""
    return data_text("grammar", "mperl.lark")


class _Brackets(PostLex):
    """Drop line breaks inside brackets, so a call may span several lines."""

    always_accept = ("_NL",)

    def process(self, stream):
        depth = 0
        for token in stream:  # (once per token of the file: brackets are the rare case)
            kind = token.type
            if kind != "_NL":
                if kind in _DEPTH:
                    depth = max(0, depth + _DEPTH[kind])
                yield token
            elif not depth:
                yield token


@lru_cache(maxsize=1)
def parser() -> Lark:
    """The LALR parser for the grammar, built once per process; lark keeps the built tables
    in a cache file (keyed by the grammar's hash) so a new process loads them in ~20 ms
    instead of building them in ~250 ms."""
    return Lark(
        grammar_text(),
        parser="lalr",
        lexer="contextual",
        postlex=_Brackets(),
        keep_all_tokens=True,  # positions from the tokens (see _Builder)
        maybe_placeholders=True,
        transformer=_Builder(),
        cache=True,
    )


# ---------------------------------------------------------------- cutting into statements
@dataclass(frozen=True)
class Piece:
    """One statement's text: ``text[start:end]``, beginning at the start of line ``line``.

    ``unclosed`` lists the offsets of brackets still open at its end."""

    start: int
    end: int
    line: int
    unclosed: tuple[int, ...] = ()


# A line that starts, unindented, like a new statement: `Name =`, `Name(` or `component`.
_STATEMENT_START = re.compile(r"(component\b|[A-Za-z_][A-Za-z0-9_]*\s*(=(?!=)|\())")


def split_statements(
    text: str, start: int = 0, end: int | None = None, line: int = 1, guess: bool = False
) -> list[Piece]:
    """Cut ``text[start:end]`` at every line break outside brackets, strings and comments.

    With ``guess``, an unindented line that looks like a new statement also ends an
    unclosed one: that keeps a forgotten ')' from swallowing the rest of the file.  It is only
    used to report errors, never to accept a file.
    """
    end = len(text) if end is None else end
    pieces: list[Piece] = []
    stack: list[int] = []
    piece_start, piece_line = start, line
    # From one character that matters to the next; a comment or a string is one match.
    for m in _MARK.finditer(text, start, end):
        c, i = m.group()[0], m.start()
        if c in OPEN:
            stack.append(i)
        elif c in CLOSE and stack:
            stack.pop()
        elif c == "\n":
            line += 1
            if _ends_statement(text, i, end, stack, guess):
                pieces.append(Piece(piece_start, i + 1, piece_line, tuple(stack)))
                stack = []
                piece_start, piece_line = i + 1, line
    if piece_start < end:
        pieces.append(Piece(piece_start, end, piece_line, tuple(stack)))
    return pieces


def _ends_statement(text: str, i: int, end: int, stack: list[int], guess: bool) -> bool:
    """Whether the line break at ``i`` ends a statement: outside brackets, or (``guess``)
    before a line that looks like a new statement."""
    return not stack or bool(guess and _STATEMENT_START.match(text, i + 1, end))


# A comment (to the end of its line), a string (to its closing quote or the end of its line),
# a bracket or a line break.
_MARK = re.compile(r'#[^\n]*|"[^"\n]*"?|[()\[\]{}\n]')


# ---------------------------------------------------------------- parse tree to AST
# The builder runs inside lark's LALR parser (``transformer=``): each reduction makes its AST
# node at once, so no parse tree is built and walked.  Positions are taken from the tokens
# (``keep_all_tokens``, so a call's ')' is there to end its span) instead of lark's
# ``propagate_positions``, which cost a third of the parse.  A node's span runs from the start
# of its first child to the end of its last; a parenthesised expression keeps its own span,
# but a node that contains it starts or ends at its parentheses, as lark's ``meta`` did.


class _Paren:
    """``( expr )``: the expression, and the parentheses its parent's span includes."""

    __slots__ = ("node", "open", "close")

    def __init__(self, node: ast.Expr, open_: Token, close: Token):
        self.node, self.open, self.close = node, open_, close


def _value(child):
    return child.node if type(child) is _Paren else child


def _begin(child) -> tuple[int, int, int]:
    """(line, column, offset) where a child starts."""
    if isinstance(child, Token):
        return child.line, child.column, child.start_pos
    if type(child) is _Paren:
        return _begin(child.open)
    return child.span.line, child.span.column, child.start


def _finish(child) -> tuple[int, int, int]:
    """(line, column, offset) where a child ends."""
    if isinstance(child, Token):
        return child.end_line, child.end_column, child.end_pos
    if type(child) is _Paren:
        return _finish(child.close)
    return child.span.end_line, child.span.end_column, child.end


def _place(children: list) -> dict:
    """The span and offsets of a node made of ``children`` (None placeholders skipped)."""
    first, last = children[0], children[-1]  # (no rule starts with an optional part)
    if last is None:  # `param_decl` without its default
        last = next(c for c in reversed(children) if c is not None)
    line, column, start = _begin(first)
    end_line, end_column, end = _finish(last)
    return {"span": Span(line, column, end_line, end_column), "start": start, "end": end}


def _place_token(token: Token) -> dict:
    """``_place([token])`` for a node of one token (a number, a name: most nodes of a file),
    without the walk over its children."""
    span = Span(token.line, token.column, token.end_line, token.end_column)
    return {"span": span, "start": token.start_pos, "end": token.end_pos}


def _tok(token: Token) -> Span:
    return Span(token.line, token.column, token.end_line, token.end_column)


def _nodes(children: list, kind: type) -> list:
    return [_value(c) for c in children if isinstance(_value(c), kind)]


class _Builder(Transformer):
    """Lark's reductions to AST nodes, with every token kept (see above)."""

    # statements ---------------------------------------------------------
    def start(self, children):
        return ast.Module(_nodes(children, ast.Statement))

    def binding(self, children):
        name, _, value = children
        return ast.Binding(str(name), _value(value), name_span=_tok(name), **_place(children))

    def component_def(self, children):
        name = children[1]
        return ast.ComponentDef(
            str(name),
            _nodes(children[2:-1], ast.ParamDecl),
            _value(children[-1]),
            name_span=_tok(name),
            **_place(children),
        )

    def param_decl(self, children):
        default = children[2] if len(children) > 2 else None
        return ast.ParamDecl(str(children[0]), _value(default), **_place(children))

    def call_statement(self, children):
        return ast.CallStatement(children[0], **_place(children))

    # expressions --------------------------------------------------------
    def chain(self, children):
        items = [_value(c) for c in children[0::2]]
        arrows = [_tok(t) for t in children[1::2]]
        return ast.ChainExpr(items, arrows, **_place(children))

    def _binop(op):  # a factory for the operator callbacks below, not a method
        def build(self, children):
            left, _, right = children
            return ast.BinOp(op, _value(left), _value(right), **_place(children))

        return build

    add = _binop("+")
    sub = _binop("-")
    mul = _binop("*")
    div = _binop("/")
    pow = _binop("**")

    def neg(self, children):
        return ast.UnaryOp("-", _value(children[1]), **_place(children))

    def pos(self, children):
        return ast.UnaryOp("+", _value(children[1]), **_place(children))

    def paren(self, children):
        return _Paren(_value(children[1]), children[0], children[2])

    def attribute(self, children):
        value, _, name = children
        return ast.Attribute(_value(value), str(name), attr_span=_tok(name), **_place(children))

    def index(self, children):
        return ast.Index(_value(children[0]), _value(children[2]), **_place(children))

    def number(self, children):
        text = str(children[0])
        return ast.Number(float(text), text, **_place_token(children[0]))

    def name(self, children):
        return ast.Name(str(children[0]), **_place_token(children[0]))

    def string(self, children):
        return ast.String(str(children[0])[1:-1], **_place_token(children[0]))

    def unknown(self, children):
        return ast.Unknown(**_place_token(children[0]))

    def call(self, children):
        name = children[0]
        return ast.Call(
            str(name),
            _nodes(children[2:-1], ast.Argument),
            func_span=_tok(name),
            **_place(children),
        )

    def positional(self, children):
        return ast.Positional(_value(children[0]), **_place(children))

    def keyword(self, children):
        name, _, value = children
        return ast.Keyword(str(name), _value(value), name_span=_tok(name), **_place(children))

    def bound(self, children):
        name, _, value = children
        return ast.Bound(str(name), _value(value), name_span=_tok(name), **_place(children))

    def neg_bound(self, children):
        _, name, _, value = children
        return ast.Bound(
            str(name), _value(value), name_span=_tok(name), negated=True, **_place(children)
        )

    def tuple(self, children):
        items = [_value(c) for c in children[1:-1] if c is not None and not isinstance(c, Token)]
        return ast.Tuple(items, **_place(children))

    def table(self, children):
        return ast.Table(_nodes(children[1:-1], ast.Pair), **_place(children))

    def pair(self, children):
        key, _, value = children
        return ast.Pair(_value(key), _value(value), **_place(children))


# ---------------------------------------------------------------- errors in plain words
_WORDS = {
    "NAME": "a name",
    "NUMBER": "a number",
    "STRING": "a string",
    "_NL": "end of line",
    "$END": "end of file",
    "ARROW": "'->'",
}
# Tokens that can begin an expression: listed together as "an expression".
_EXPRESSION_START = {"NAME", "NUMBER", "STRING", "LPAR", "LBRACE", "MINUS", "PLUS", "QMARK"}


_RESERVED_BINDING = re.compile(r"\s*(component|in)\s*$")


def _terminal_words(name: str) -> str:
    if name in _WORDS:
        return _WORDS[name]
    try:
        pattern = parser().get_terminal(name).pattern
    except KeyError:
        return name.lower()
    if pattern.type == "str":
        return f"'{pattern.value}'"
    return name.lower()


def _is_continuation(name: str) -> bool:
    try:
        value = parser().get_terminal(name).pattern.value
    except KeyError:
        return False
    return value in {"->", "+", "-", "*", "/", "**", ".", "[", "("}


_FIRST = ["RPAR", "RSQB", "RBRACE", "COMMA", "COLON", "EQUAL"]  # said first, in this order
_ENDS = {"RPAR", "RSQB", "RBRACE", "COMMA", "_NL", "$END", "COLON"}


def _rank(name: str) -> tuple:
    first = name in _FIRST
    return (not first, _FIRST.index(name) if first else 0, name == "_NL", _terminal_words(name))


def _expected(names: set[str]) -> str:
    """What the parser expected, in words: "')' or ','", "an expression"."""
    names = set(names)
    words: list[str] = []
    if "NUMBER" in names:  # a place where any expression may stand
        names -= _EXPRESSION_START
        words.append("an expression")
    if names & _ENDS:  # where the expression may end, do not list what could continue it
        names = {n for n in names if not _is_continuation(n)}
    if "_NL" in names:
        names.discard("$END")
    words = [_terminal_words(n) for n in sorted(names, key=_rank)] + words
    if len(words) > 6:
        words = words[:5] + ["..."]
    return _either(words)


def _either(words: list[str]) -> str:
    """``a, b or c``."""
    if len(words) <= 1:
        return "".join(words)
    return ", ".join(words[:-1]) + " or " + words[-1]


_TOKEN_WORDS = {
    "_NL": lambda token: "end of line",
    "$END": lambda token: "end of file",
    "NAME": lambda token: f"name '{token}'",
    "NUMBER": lambda token: f"number {token}",
    "STRING": lambda token: f"string {token}",
}


def _describe(token: Token) -> str:
    words = _TOKEN_WORDS.get(token.type)
    return words(token) if words else f"'{token}'"


def describe_char(ch: str) -> str:
    """A character as a user can recognise it, even when it is invisible."""
    if ch.isprintable() and not ch.isspace():
        return f"'{ch}'"
    return f"U+{ord(ch):04X}"


_NEGATED_AXIS = re.compile(
    r"\b(Revolute|Prismatic)\s*\((?:[^()]|\([^()]*\))*?-\s*(yaw|pitch|roll|x|y|z)\s*$"
)
_PAIR = re.compile(r"\s*\(([^(),]+),([^(),]+)\)")


def _negated_axis(text: str, piece: Piece, negated: re.Match, token: Token) -> SourceError:
    """``Revolute(-pitch in (lo, hi))``: say what to write, with the bounds as written."""

    after = text[piece.start + token.end_pos : piece.end]
    pair = _PAIR.match(after)
    bounds = (pair.group(1).strip(), pair.group(2).strip()) if pair else None
    start = piece.start + negated.start(2)
    line = text.count("\n", 0, start) + 1
    column = start - (text.rfind("\n", 0, start) + 1) + 1
    # The '-' before the name: the place to point at.
    minus = text.rfind("-", piece.start, start)
    if minus >= 0:
        column -= start - minus
    span = Span(
        line, column, line, column + (start - minus if minus >= 0 else 0) + len(negated.group(2))
    )
    flag = re.search(r"\b(actuated|sensed)\b", text[piece.start : piece.end])
    flag_text = f", {flag.group(1)}" if flag else ""
    return negative_axis_error(negated.group(1), negated.group(2), bounds, span, flag_text)


def _syntax_error(err: UnexpectedInput, text: str, piece: Piece) -> SourceError:
    """Turn lark's exception into a SourceError with a plain message, in file positions."""
    if isinstance(err, UnexpectedCharacters):
        return _character_error(err, text, piece)
    if isinstance(err, UnexpectedToken):
        return _token_error(err, text, piece)
    if isinstance(err, UnexpectedEOF):
        return _unclosed(text, piece, _expected(set(err.expected)))
    return SourceError("syntax error", Span(piece.line, 1))  # pragma: no cover - lark's other kinds


def _character_error(err: UnexpectedCharacters, text: str, piece: Piece) -> SourceError:
    """A character no token starts with (or an unclosed string)."""
    dl = piece.line - 1
    at = piece.start + err.pos_in_stream
    ch = text[at : at + 1]
    span = Span(err.line + dl, err.column, err.line + dl, err.column + 1)
    if ch == '"':
        return SourceError("this string is not closed: it needs a '\"' on the same line", span)
    allowed = _expected(set(err.allowed or ()) - {"_NL"})
    if at > 0 and text[at - 1 : at + 1] == "->":  # '->' where it cannot stand
        return SourceError(
            f"unexpected '->'; expected {allowed or 'something else'}",
            Span(span.line, span.column - 1, span.line, span.column + 1),
        )
    message = f"unexpected character {describe_char(ch)}" + _ARITHMETIC.get(ch, "")
    return SourceError(message + (f"; expected {allowed}" if allowed else ""), span)


_ARITHMETIC = dict.fromkeys(("^", "%", ""), " (MPERL has only + - * / ** for arithmetic)")


def _token_error(err: UnexpectedToken, text: str, piece: Piece) -> SourceError:
    """A token where it cannot stand: said in words, or the habit it shows answered."""
    token = err.token
    expected = _expected(set(err.accepts or err.expected))
    if _ends_early(token, piece):
        return _unclosed(text, piece, expected)
    line = (token.line or 1) + piece.line - 1
    habit = _habit_error(token, text, piece, line)
    if habit is not None:
        return habit
    message = f"unexpected {_describe(token)}"
    return SourceError(
        message + (f"; expected {expected}" if expected else ""), _token_span(token, line)
    )


def _ends_early(token: Token, piece: Piece) -> bool:
    """The file, or a statement with a bracket open, ends where a token was expected."""
    return token.type == "$END" or (token.type == "_NL" and bool(piece.unclosed))


def _token_span(token: Token, line: int) -> Span:
    column = token.column or 1
    width = 1 if token.type == "_NL" else max(1, len(str(token)))
    return Span(line, column, line, column + width)


def _habit_error(token: Token, text: str, piece: Piece, line: int) -> SourceError | None:
    """A reserved word bound (``in = 1``) or an axis negated (``Revolute(-pitch in ...)``)."""
    before = text[piece.start : piece.start + (token.start_pos or 0)]
    reserved = _RESERVED_BINDING.match(before) if token.type == "EQUAL" else None
    if reserved:
        return SourceError(
            f"'{reserved.group(1)}' is a reserved word; choose another name",
            Span(line, reserved.start(1) + 1, line, reserved.end(1) + 1),
        )
    negated = _NEGATED_AXIS.search(before) if token.type == "IN" else None
    if negated:  # URDF's negative axis: Revolute(-pitch in (...))
        return _negated_axis(text, piece, negated, token)
    return None


def _unclosed(text: str, piece: Piece, expected: str) -> SourceError:
    if piece.unclosed:
        at = piece.unclosed[-1]
        line = text.count("\n", 0, at) + 1
        column = at - (text.rfind("\n", 0, at) + 1) + 1
        return SourceError(
            f"this '{text[at]}' is never closed; expected '{OPEN[text[at]]}'",
            Span(line, column, line, column + 1),
        )
    end = piece.end
    while end > piece.start and text[end - 1] in " \t\r\n\f":
        end -= 1
    line = text.count("\n", 0, end) + 1
    column = end - (text.rfind("\n", 0, end) + 1) + 1
    return SourceError(
        "unexpected end of the statement" + (f"; expected {expected}" if expected else ""),
        Span(line, column),
    )


# ---------------------------------------------------------------- entry point
def _parse_piece(text: str, piece: Piece) -> None:
    """Parse one statement on its own, only to find its syntax error (raised as SourceError)."""
    chunk = text[piece.start : piece.end]
    if chunk.isspace():  # a blank line (a tenth of the time of the tokenizer)
        return
    try:
        parser().parse(chunk + "\n")
    except UnexpectedInput as err:
        raise _syntax_error(err, text, piece) from None


def _errors(text: str, pieces: list[Piece]) -> list[SourceError]:
    """The syntax error of every broken statement, each parsed on its own."""
    errors: list[SourceError] = []
    for piece in pieces:
        try:
            _parse_piece(text, piece)
        except SourceError as first:
            if not piece.unclosed:
                errors.append(first)
                continue
            # An unclosed bracket: cut the piece where new statements seem to begin, so the
            # statements after a forgotten ')' are still checked.
            for sub in split_statements(text, piece.start, piece.end, piece.line, guess=True):
                try:
                    _parse_piece(text, sub)
                except SourceError as err:
                    errors.append(err)
    return errors


# The language's tokens, roughly (a stray character counts as one; a comment matches as an
# empty group and is not counted): to count them before parsing.
_COUNTED = re.compile(
    r"#[^\n]*|((?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?|[A-Za-z_][A-Za-z0-9_]*|\"[^\"\n]*\"|->|\*\*|\S)"
)


def count_tokens(text: str, start: int = 0, end: int | None = None) -> int:
    """The tokens of ``text[start:end]`` as the token limits count them (comments not)."""
    end = len(text) if end is None else end
    return sum(1 for token in _COUNTED.findall(text, start, end) if token)


def check_tokens(text: str, pieces: list[Piece]) -> None:
    """Refuse a file with more tokens than ``MAX_TOKENS`` or a statement with more than
    ``MAX_STATEMENT_TOKENS``, at the token past the limit, before parsing any of it."""
    total = 0
    for piece in pieces:
        count = count_tokens(text, piece.start, piece.end)
        if count > MAX_STATEMENT_TOKENS or total + count > MAX_TOKENS:
            _too_many_tokens(text, piece, total)
        total += count


def _too_many_tokens(text: str, piece: Piece, total: int) -> None:
    """Raise the error at the token of ``piece`` past a limit (``total``: the tokens before)."""
    count = 0
    for m in _COUNTED.finditer(text, piece.start, piece.end):
        if m.group(1) is None:  # a comment
            continue
        count += 1
        total += 1
        if count > MAX_STATEMENT_TOKENS or total > MAX_TOKENS:
            at = m.start()
            line = text.count("\n", 0, at) + 1
            column = at - (text.rfind("\n", 0, at) + 1) + 1
            what = (
                f"this statement has more than {MAX_STATEMENT_TOKENS:,} tokens, the most one"
                " may have; split it (a Merge of Merges, named sums)"
                if count > MAX_STATEMENT_TOKENS
                else f"this file has more than {MAX_TOKENS:,} tokens, the most a source may have"
            )
            raise SourceError(what, Span(line, column))


def parse(text: str) -> ast.Module:
    """Parse a whole file.  Raises :class:`SourceErrors` listing every broken statement.

    A well-formed file is parsed in one go (positions are the file's own); only a broken one
    is parsed again statement by statement, to report every broken statement, not the first.
    The two agree: the statements are cut where the grammar's line breaks fall (outside
    brackets, strings and comments), and each starts the parser afresh."""
    pieces = split_statements(text)
    check_tokens(text, pieces)
    try:
        module = parser().parse(text + "\n")
    except UnexpectedInput as whole:
        errors = _errors(text, pieces)
        if not errors:  # (not expected: the statements parse alone but not together)
            errors = [_syntax_error(whole, text, Piece(0, len(text), 1))]
        raise SourceErrors(errors) from None
    return ast.Module(module.statements, span=Span(1, 1), start=0, end=len(text))
