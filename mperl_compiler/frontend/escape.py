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


def py_string_body(text: str) -> str:
    """``text`` as the inside of a double-quoted (or triple-quoted) Python string: the string
    it denotes is ``text`` again; quotes and backslashes are escaped, and every character
    that is not printable (newlines, controls, surrogates) is written as an escape."""
    out = []
    for c in text:
        if c in '\\"':
            out.append("\\" + c)
        elif _visible(c):
            out.append(c)
        elif c == "\n":
            out.append("\\n")
        elif c == "\t":
            out.append("\\t")
        elif c == "\r":
            out.append("\\r")
        elif ord(c) < 0x100:
            out.append(f"\\x{ord(c):02x}")
        elif ord(c) < 0x10000:
            out.append(f"\\u{ord(c):04x}")
        else:
            out.append(f"\\U{ord(c):08x}")
    return "".join(out)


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
    out = []
    for byte in file_bytes(text):
        c = chr(byte)
        if c in '\\"?':
            out.append("\\" + c)
        elif 0x20 <= byte < 0x7F:
            out.append(c)
        else:
            out.append(f"\\{byte:03o}")
    return "".join(out)


def c_comment(text: str) -> str:
    """``text`` safe inside a ``/* ... */`` comment on one line: ``*/`` cannot end it, ``/*``
    cannot nest (gcc's -Wcomment), and what is not printable ASCII (a newline, a control
    character, non-ASCII) is shown as ``\\u`` escapes."""
    out = []
    for c in text:
        if 0x20 <= ord(c) < 0x7F:
            out.append(c)
        elif ord(c) < 0x10000:
            out.append(f"\\u{ord(c):04x}")
        else:
            out.append(f"\\U{ord(c):08x}")
    flat = "".join(out)
    while "*/" in flat or "/*" in flat:
        flat = flat.replace("*/", "* /").replace("/*", "/ *")
    return flat


def terminal(text: str) -> str:
    """``text`` for one line of a terminal: control characters (an escape sequence, a
    carriage return, a newline) shown as escapes instead of acting."""
    if all(_visible(c) or c == " " for c in text):
        return text
    return "".join(c if _visible(c) or c == " " else py_string_body(c) for c in text)
