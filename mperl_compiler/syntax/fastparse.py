"""A hand-written parser for well-formed statements: the same AST as lark's, 20 times faster.

Lark's LALR parser (``parse.py``, ``grammar/mperl.lark``) stays the language's reference and
its error reporter; it costs about 80 µs a token, so a 1,000-joint chain spent 2 s in it and
a sum of 100,000 terms 40 s.  This parser reads one statement (a piece cut by
``split_statements``) by recursive descent with the grammar's precedence, and builds the
same nodes with the same positions; on anything it does not accept -- a syntax error, a
character it does not know, nesting deeper than it wants to recurse -- it gives up
(:class:`GiveUp`) and the statement goes to lark, which accepts it or says what is wrong.
``tests/test_syntax.py`` holds the two parsers to the same AST, positions included.

Positions follow lark's ``propagate_positions``: a rule's span runs from its first token to
its last, the brackets of a call or tuple included, while a parenthesised expression keeps
the span of what is inside (lark inlines ``"(" expr ")"``).
"""

from __future__ import annotations

import re

from ..diagnostics import Span
from . import ast


class GiveUp(Exception):
    """The statement is not one this parser accepts: let lark parse it (and report)."""


_TOKEN = re.compile(
    r"""
    (?P<ws>[\t\f\r ]+)
  | (?P<comment>\#[^\n]*)
  | (?P<nl>(?:\n[\t\f\r ]*)+)
  | (?P<NUMBER>(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)
  | (?P<NAME>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<STRING>"[^"\n]*")
  | (?P<op>->|\*\*|[()\[\]{},.=?:+\-*/])
    """,
    re.VERBOSE,
)
_KEYWORDS = {"in": "IN", "component": "COMPONENT"}
MAX_DEPTH = 200  # deeper nesting goes to lark, whose parser and builder do not recurse


class _Tok:
    __slots__ = ("type", "text", "start", "end", "line", "column", "end_line", "end_column")

    def __init__(self, type_, text, start, end, line, column, end_line, end_column):
        self.type = type_
        self.text = text
        self.start = start
        self.end = end
        self.line = line
        self.column = column
        self.end_line = end_line
        self.end_column = end_column


def _tokens(chunk: str, line: int, pos: int) -> list[_Tok]:
    """The tokens of ``chunk`` (one statement), positions in the whole file: ``line`` is its
    first line, ``pos`` its offset.  Line breaks inside brackets are dropped, as lark's
    post-lexer does; a trailing one ends the statement and is dropped too."""
    out: list[_Tok] = []
    line_start = 0  # offset in chunk of the current line's first character
    depth = 0
    i, n = 0, len(chunk)
    for m in _TOKEN.finditer(chunk):
        if m.start() != i:
            raise GiveUp  # a character the language has no token for
        kind = m.lastgroup
        j = m.end()
        if kind == "nl":
            text = m.group()
            line += text.count("\n")
            line_start = i + text.rfind("\n") + 1
            if not depth and j < n and chunk[j:].strip(" \t\f\r\n"):
                raise GiveUp  # two statements in one piece: not what split_statements cuts
        elif kind not in ("ws", "comment"):
            text = m.group()
            if kind == "op":
                kind = text
                if text in "([{":
                    depth += 1
                elif text in ")]}":
                    depth = max(0, depth - 1)
            elif kind == "NAME":
                kind = _KEYWORDS.get(text, "NAME")
            column = i - line_start + 1
            out.append(_Tok(kind, text, pos + i, pos + j, line, column, line, column + (j - i)))
        i = j
    if i != n:
        raise GiveUp  # after the last token, something that is none
    return out


class _Parser:
    def __init__(self, tokens: list[_Tok]):
        self.toks = tokens
        self.types = [t.type for t in tokens] + [None, None]  # two past the end: no checks
        self.i = 0
        self.depth = 0
        # Parenthesised expressions: id(node) -> the extent of "(" ... ")" around it.
        self.extent: dict[int, tuple] = {}

    # tokens -----------------------------------------------------------------
    def peek(self, k: int = 0) -> str | None:
        return self.types[self.i + k]

    def take(self, kind: str) -> _Tok:
        i = self.i
        if self.types[i] != kind:
            raise GiveUp
        self.i = i + 1
        return self.toks[i]

    @staticmethod
    def _tok_span(tok: _Tok) -> Span:
        return Span(tok.line, tok.column, tok.end_line, tok.end_column)

    def _pos(self, first, last) -> dict:
        """Span and offsets from ``first`` to ``last`` (tokens or nodes): a node counts with
        the brackets around it, as lark's positions count every token a rule consumed."""
        if isinstance(first, ast.Node):
            line, column, start = self.extent.get(id(first), (None, None, None))[:3]
            if line is None:
                line, column, start = first.span.line, first.span.column, first.start
        else:
            line, column, start = first.line, first.column, first.start
        if isinstance(last, ast.Node):
            tail = self.extent.get(id(last))
            if tail is not None:
                end_line, end_column, end = tail[3:]
            else:
                end_line, end_column, end = last.span.end_line, last.span.end_column, last.end
        else:
            end_line, end_column, end = last.end_line, last.end_column, last.end
        return {"span": Span(line, column, end_line, end_column), "start": start, "end": end}

    # statements ---------------------------------------------------------------
    def statement(self) -> list[ast.Statement]:
        if not self.toks:
            return []
        kind = self.peek()
        if kind == "COMPONENT":
            out = self.component_def()
        elif kind == "NAME" and self.peek(1) == "=":
            name = self.take("NAME")
            self.take("=")
            value = self.expr()
            out = ast.Binding(
                name.text, value, name_span=self._tok_span(name), **self._pos(name, value)
            )
        elif kind == "NAME" and self.peek(1) == "(":
            call = self.call()
            out = ast.CallStatement(call, **self._pos(call, call))
        else:
            raise GiveUp
        if self.i != len(self.toks):
            raise GiveUp
        return [out]

    def component_def(self) -> ast.ComponentDef:
        first = self.take("COMPONENT")
        name = self.take("NAME")
        self.take("(")
        params: list[ast.ParamDecl] = []
        while self.peek() != ")":
            pname = self.take("NAME")
            default = None
            if self.peek() == "=":
                self.take("=")
                default = self.expr()
            params.append(ast.ParamDecl(pname.text, default, **self._pos(pname, default or pname)))
            if self.peek() != ")":
                self.take(",")
        self.take(")")
        self.take("=")
        body = self.expr()
        return ast.ComponentDef(
            name.text, params, body, name_span=self._tok_span(name), **self._pos(first, body)
        )

    # expressions ----------------------------------------------------------------
    def expr(self) -> ast.Expr:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise GiveUp
        try:
            first = self.sum()
            if self.peek() != "->":
                return first
            items, arrows = [first], []
            while self.peek() == "->":
                arrows.append(self._tok_span(self.take("->")))
                items.append(self.sum())
            return ast.ChainExpr(items, arrows, **self._pos(first, items[-1]))
        finally:
            self.depth -= 1

    def sum(self) -> ast.Expr:
        left = self.product()
        while self.peek() in ("+", "-"):
            op = self.take(self.peek()).text
            right = self.product()
            left = ast.BinOp(op, left, right, **self._pos(left, right))
        return left

    def product(self) -> ast.Expr:
        left = self.unary()
        while self.peek() in ("*", "/"):
            op = self.take(self.peek()).text
            right = self.unary()
            left = ast.BinOp(op, left, right, **self._pos(left, right))
        return left

    def unary(self) -> ast.Expr:
        kind = self.peek()
        if kind in ("-", "+"):
            self.depth += 1
            if self.depth > MAX_DEPTH:
                raise GiveUp
            sign = self.take(kind)
            operand = self.unary()
            self.depth -= 1
            return ast.UnaryOp(kind, operand, **self._pos(sign, operand))
        base = self.postfix()
        if self.peek() == "**":
            self.take("**")
            self.depth += 1
            if self.depth > MAX_DEPTH:
                raise GiveUp
            exponent = self.unary()
            self.depth -= 1
            return ast.BinOp("**", base, exponent, **self._pos(base, exponent))
        return base

    def postfix(self) -> ast.Expr:
        value = self.atom()
        while True:
            kind = self.peek()
            if kind == ".":
                self.take(".")
                name = self.take("NAME")
                value = ast.Attribute(
                    value, name.text, attr_span=self._tok_span(name), **self._pos(value, name)
                )
            elif kind == "[":
                self.take("[")
                index = self.expr()
                close = self.take("]")
                value = ast.Index(value, index, **self._pos(value, close))
            else:
                return value

    def atom(self) -> ast.Expr:
        kind = self.peek()
        if kind == "NUMBER":
            tok = self.take("NUMBER")
            return ast.Number(float(tok.text), tok.text, **self._pos(tok, tok))
        if kind == "NAME":
            if self.peek(1) == "(":
                return self.call()
            tok = self.take("NAME")
            return ast.Name(tok.text, **self._pos(tok, tok))
        if kind == "STRING":
            tok = self.take("STRING")
            return ast.String(tok.text[1:-1], **self._pos(tok, tok))
        if kind == "?":
            tok = self.take("?")
            return ast.Unknown(**self._pos(tok, tok))
        if kind == "(":
            return self.parenthesised()
        if kind == "{":
            return self.table()
        raise GiveUp

    def parenthesised(self) -> ast.Expr:
        open_ = self.take("(")
        if self.peek() == ")":
            close = self.take(")")
            return ast.Tuple([], **self._pos(open_, close))
        first = self.expr()
        if self.peek() == ")":
            close = self.take(")")
            # lark inlines "(" expr ")": the node keeps its span, what contains it counts the
            # brackets too
            self.extent[id(first)] = (
                open_.line,
                open_.column,
                open_.start,
                close.end_line,
                close.end_column,
                close.end,
            )
            return first
        items = [first]
        while self.peek() == ",":
            self.take(",")
            if self.peek() == ")":
                break
            items.append(self.expr())
        close = self.take(")")
        return ast.Tuple(items, **self._pos(open_, close))

    def table(self) -> ast.Table:
        open_ = self.take("{")
        pairs: list[ast.Pair] = []
        while self.peek() != "}":
            key = self.expr()
            self.take(":")
            value = self.expr()
            pairs.append(ast.Pair(key, value, **self._pos(key, value)))
            if self.peek() != "}":
                self.take(",")
        close = self.take("}")
        return ast.Table(pairs, **self._pos(open_, close))

    def call(self) -> ast.Call:
        name = self.take("NAME")
        self.take("(")
        args: list[ast.Argument] = []
        while self.peek() != ")":
            args.append(self.argument())
            if self.peek() != ")":
                self.take(",")
        close = self.take(")")
        return ast.Call(name.text, args, func_span=self._tok_span(name), **self._pos(name, close))

    def argument(self) -> ast.Argument:
        if self.peek() == "NAME" and self.peek(1) in ("=", "IN"):
            name = self.take("NAME")
            form = self.take(self.peek()).type
            value = self.expr()
            cls = ast.Keyword if form == "=" else ast.Bound
            return cls(name.text, value, name_span=self._tok_span(name), **self._pos(name, value))
        value = self.expr()
        return ast.Positional(value, **self._pos(value, value))


def parse_statement(chunk: str, line: int, pos: int) -> list[ast.Statement]:
    """The statements of one piece (none for a blank or comment line, else one); raises
    :class:`GiveUp` for anything lark should look at."""
    try:
        return _Parser(_tokens(chunk, line, pos)).statement()
    except RecursionError:
        raise GiveUp from None
