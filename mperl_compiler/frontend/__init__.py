"""The front end: a ``.mperl`` source to a checked :class:`~mperl_compiler.ir.Program`.

The stages, one module each (``docs/design/frontend.md``):

* ``source``   -- read the file (UTF-8, size limits), then ``load``: the whole front end;
* ``parse``    -- text to :mod:`.ast` with lark's LALR parser (grammar ``grammar/mperl.lark``);
* ``evaluate`` -- safe arithmetic over the AST;
* ``check/``   -- the checker: names and scopes, structures (chains, Clone, Merge,
  Decompose, user components), statements; AST to ``Program``;
* ``habits``   -- URDF habits answered with what MPERL writes instead;
* ``limits``   -- the range of every quantity and the sizes of an input;
* ``escape``   -- strings made safe for generated Python, C and the terminal.

``load`` is what the command line, the API and the tests use.  The names below are loaded on
first use: ``limits`` and ``escape`` are imported by modules the checker itself imports (the
component kinds, the diagnostics), and this package must not import the checker just because
one of them is asked for.
"""

from __future__ import annotations

from importlib import import_module

_EXPORTS = {
    "load": "source",
    "read_source": "source",
    "decode_source": "source",
    "check_size": "source",
    "check_counts": "source",
    "parse": "parse",
    "resolve": "check",
    "module_name": "check",
    "RESERVED": "check",
    "SETTINGS": "check",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(f"{__name__}.{module}"), name)


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
