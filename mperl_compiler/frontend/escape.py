"""Text from the user (file names, component names, ``geometry=`` paths, messages) made safe
for the place it is written: a Python string literal or docstring, a C string literal or
comment, a terminal line.

A source file's name is the user's, and so is every string in it: nothing of it may end a
docstring (``\"\"\"``), start an escape (``\\N``, ``\\x``, ``\\u``), end a C comment (``*/``)
or move the terminal's cursor.  Each target has one function here; the backends use them
for every string they did not write themselves.
"""

from __future__ import annotations


def _visible(c: str) -> bool:
    """Whether ``c`` may stand as itself in generated text: printable, and no surrogate
    (a lone surrogate from an undecodable file name cannot be written as UTF-8)."""
    return c.isprintable() and not ("\ud800" <= c <= "\udfff")


_PY_ESCAPES = {"\\": "\\\\", '"': '\\"', "\n": "\\n", "\t": "\\t", "\r": "\\r"}


def _code_point(c: str) -> str:
    """``c`` as a ``\\x``, ``\\u`` or ``\\U`` escape, the shortest that holds it."""
    if ord(c) < 0x100:
        return f"\\x{ord(c):02x}"
    return _unicode_escape(c)


def _unicode_escape(c: str) -> str:
    return f"\\u{ord(c):04x}" if ord(c) < 0x10000 else f"\\U{ord(c):08x}"


def py_string_body(text: str) -> str:
    """``text`` as the inside of a double-quoted (or triple-quoted) Python string: the string
    it denotes is ``text`` again; quotes and backslashes are escaped, and every character
    that is not printable (newlines, controls, surrogates) is written as an escape."""
    return "".join(_PY_ESCAPES.get(c) or (c if _visible(c) else _code_point(c)) for c in text)


def py_string(text: str) -> str:
    """A double-quoted Python literal for ``text`` (``ruff format``'s quotes)."""
    return '"' + py_string_body(text) + '"'


def file_bytes(text: str) -> bytes:
    """``text`` as UTF-8 bytes; a surrogate that stands for an undecodable byte of a file
    name (``os.fsdecode``'s ``\\udc80``-``\\udcff``) is that byte, any other is encoded as
    it is (``surrogatepass``)."""
    return b"".join(
        bytes([ord(c) - 0xDC00])
        if "\udc80" <= c <= "\udcff"
        else c.encode("utf-8", "surrogatepass")
        for c in text
    )


def c_string_body(text: str) -> str:
    """``text`` as the inside of a C string literal holding its UTF-8 bytes: printable ASCII
    as itself (``"``, ``\\`` and ``?`` escaped, the last against trigraphs), every other byte
    as a three-digit octal escape (which, unlike ``\\x``, cannot swallow a following
    digit)."""
    return "".join(_c_byte(byte) for byte in file_bytes(text))


def _c_byte(byte: int) -> str:
    c = chr(byte)
    if c in '\\"?':
        return "\\" + c
    return c if 0x20 <= byte < 0x7F else f"\\{byte:03o}"


def c_comment(text: str) -> str:
    """``text`` safe inside a ``/* ... */`` comment on one line: ``*/`` cannot end it, ``/*``
    cannot nest (gcc's -Wcomment), and what is not printable ASCII (a newline, a control
    character, non-ASCII) is shown as ``\\u`` escapes."""
    out = [c if 0x20 <= ord(c) < 0x7F else _unicode_escape(c) for c in text]
    flat = "".join(out)
    while "*/" in flat or "/*" in flat:
        flat = flat.replace("*/", "* /").replace("/*", "/ *")
    return flat


def terminal(text: str) -> str:
    """``text`` for one line of a terminal: control characters (an escape sequence, a
    carriage return, a newline) shown as escapes instead of acting."""
    return "".join(c if _visible(c) or c == " " else py_string_body(c) for c in text)
