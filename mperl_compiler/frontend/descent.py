"""The fast path of the parser: the grammar of ``grammar/mperl.lark`` by recursive descent.

Lark's LALR parser in Python spends about 25 µs a token (a 1,000-joint chain's 27,000 tokens:
0.6 s).  This module recognises the same language with one regular expression for the
tokens and one function per precedence level, and builds the AST with the very callbacks
lark calls (``parse._Builder``, fed lark ``Token`` objects), so the nodes and their spans
are the same by construction.  It only ever accepts: on anything it does not expect (a
syntax error, a reserved word where lark's contextual lexer would read a name, nesting too
deep for recursion) it raises :class:`Unsure` and ``parse.parse`` parses the file with lark,
which accepts or reports exactly as before.  ``tests/frontend/test_syntax.py`` compares the
two parsers' trees, spans included, on every source the tests have.
"""

from __future__ import annotations

import re

from lark import Token

# One token at a time, in lark's order of preference: numbers before the '.' they may start
# with, '->' and '**' before '-' and '*'.  (Blanks and comments are skipped; '\n' is a token.)
_TOKEN = re.compile(
    r"(?P<skip>[\t\f\r ]+|#[^\n]*)"
    r"|(?P<NL>\n)"
    r"|(?P<NUMBER>(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)"
    r"|(?P<NAME>[A-Za-z_][A-Za-z0-9_]*)"
    r'|(?P<STRING>"[^"\n]*")'
    r"|(?P<OP>->|\*\*|[-+*/=.,:?()\[\]{}])"
)
_KEYWORDS = {"in": "IN", "component": "COMPONENT"}
_DEPTH = {"(": 1, "[": 1, "{": 1, ")": -1, "]": -1, "}": -1}
END = "$END"


class Unsure(Exception):
    """The fast path does not accept this text; lark decides."""


def _token(kind: str, value: str, start: int, line: int, column: int) -> Token:
    """A one-line lark ``Token`` (what ``Token(...)`` makes, at a third of its cost)."""
    token = str.__new__(Token, value)
    token.type, token.value, token.start_pos, token.end_pos = kind, value, start, start + len(value)
    token.line, token.end_line, token.column, token.end_column = (
        line,
        line,
        column,
        column + len(value),
    )
    return token


def tokens(text: str) -> list[Token]:
    """The tokens of ``text`` as lark's lexer and post-lexer give them (line breaks inside
    brackets dropped), ending with ``$END``; operators are typed by their text."""
    out: list[Token] = []
    pos, line, line_start, depth, size = 0, 1, 0, 0, len(text)
    match = _TOKEN.match
    while pos < size:
        m = match(text, pos)
        if m is None:
            raise Unsure(pos)
        kind, value, end = m.lastgroup, m.group(), m.end()
        if kind == "NL":
            if not depth:
                out.append(_token("NL", value, pos, line, pos - line_start + 1))
            line, line_start = line + 1, end
        elif kind != "skip":
            if kind == "OP":
                kind = value
                depth = max(0, depth + _DEPTH.get(value, 0))
            elif kind == "NAME":
                kind = _KEYWORDS.get(value, "NAME")
            out.append(_token(kind, value, pos, line, pos - line_start + 1))
        pos = end
    out.append(_token(END, "", size, line, size - line_start + 1))
    return out


class Descent:
    """One parse of a token list; ``builder`` is ``parse._Builder()``."""

    def __init__(self, toks: list[Token], builder):
        self.toks, self.i, self.b = toks, 0, builder
        self.types = [t.type for t in toks] + [END]  # one more: ``peek(1)`` at the end

    # tokens -------------------------------------------------------------
    def peek(self, ahead: int = 0) -> str:
        return self.types[self.i + ahead]

    def take(self, kind: str | None = None) -> Token:
        token = self.toks[self.i]
        if kind is not None and token.type != kind:
            raise Unsure(token.start_pos)
        if token.type == END:
            raise Unsure(token.start_pos)
        self.i += 1
        return token

    # statements ---------------------------------------------------------
    def module(self):
        """``start: (_statement? _NL)*``."""
        statements = []
        while self.peek() != END:
            if self.peek() != "NL":
                statements.append(self.statement())
            self.take("NL")
        return self.b.start(statements)

    def statement(self):
        if self.peek() == "COMPONENT":
            return self.component_def()
        if self.peek() == "NAME" and self.peek(1) == "=":
            return self.b.binding([self.take(), self.take(), self.expr()])
        if self.peek() == "NAME" and self.peek(1) == "(":
            return self.b.call_statement([self.call()])
        raise Unsure(self.toks[self.i].start_pos)

    def component_def(self):
        children = [self.take(), self.take("NAME"), self.take("(")]
        children += self.listed(self.param_decl, ")")
        children += [self.take(")"), self.take("="), self.expr()]
        return self.b.component_def(children)

    def param_decl(self):
        name = self.take("NAME")
        if self.peek() != "=":
            return self.b.param_decl([name])
        return self.b.param_decl([name, self.take(), self.expr()])

    def listed(self, item, close: str) -> list:
        """``[item ("," item)* ","?]`` before ``close``: the items and commas."""
        out: list = []
        while self.peek() != close:
            out.append(item())
            if self.peek() != ",":
                break
            out.append(self.take())
        return out

    # expressions, loosest first -----------------------------------------
    def expr(self):
        first = self.sum()
        if self.peek() != "->":
            return first
        children = [first]
        while self.peek() == "->":
            children += [self.take(), self.sum()]
        return self.b.chain(children)

    def sum(self):
        left = self.product()
        while self.peek() in ("+", "-"):
            build = self.b.add if self.peek() == "+" else self.b.sub
            left = build([left, self.take(), self.product()])
        return left

    def product(self):
        left = self.unary()
        while self.peek() in ("*", "/"):
            build = self.b.mul if self.peek() == "*" else self.b.div
            left = build([left, self.take(), self.unary()])
        return left

    def unary(self):
        kind = self.peek()
        if kind == "-":
            return self.b.neg([self.take(), self.unary()])
        if kind == "+":
            return self.b.pos([self.take(), self.unary()])
        base = self.postfix()
        if self.peek() == "**":
            return self.b.pow([base, self.take(), self.unary()])
        return base

    def postfix(self):
        value = self.atom()
        while self.peek() in (".", "["):
            if self.peek() == ".":
                value = self.b.attribute([value, self.take(), self.take("NAME")])
            else:
                value = self.b.index([value, self.take(), self.expr(), self.take("]")])
        return value

    def atom(self):
        kind = self.peek()
        if kind == "NAME":
            return self.call() if self.peek(1) == "(" else self.b.name([self.take()])
        simple = {"NUMBER": self.b.number, "STRING": self.b.string, "?": self.b.unknown}
        if kind in simple:
            return simple[kind]([self.take()])
        if kind == "(":
            return self.parenthesised()
        if kind == "{":
            children = [self.take(), *self.listed(self.pair, "}"), self.take("}")]
            return self.b.table(children)
        raise Unsure(self.toks[self.i].start_pos)

    def parenthesised(self):
        """``( )``, ``(x,)``, ``(x, y, ...)`` (tuples) or ``(x)`` (a parenthesised expression)."""
        children = [self.take("(")]
        if self.peek() == ")":
            return self.b.tuple([*children, self.take()])
        children.append(self.expr())
        if self.peek() == ")":
            return self.b.paren([*children, self.take()])
        children += [self.take(","), *self.listed(self.expr, ")"), self.take(")")]
        return self.b.tuple(children)

    def pair(self):
        return self.b.pair([self.expr(), self.take(":"), self.expr()])

    def call(self):
        children = [self.take("NAME"), self.take("(")]
        children += self.listed(self.argument, ")")
        return self.b.call([*children, self.take(")")])

    def argument(self):
        if self.peek() == "NAME" and self.peek(1) == "=":
            return self.b.keyword([self.take(), self.take(), self.expr()])
        if self.peek() == "NAME" and self.peek(1) == "IN":
            return self.b.bound([self.take(), self.take(), self.expr()])
        return self.b.positional([self.expr()])


def parse_fast(text: str, builder):
    """The module of ``text`` (with the final line break lark's grammar wants), or
    :class:`Unsure`."""
    try:
        return Descent(tokens(text), builder).module()
    except RecursionError:  # nesting deeper than Python's stack: lark's parser is iterative
        raise Unsure(0) from None
