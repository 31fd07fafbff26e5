"""The checker: the syntax tree of a file to a resolved :class:`~mperl_compiler.ir.Program`
(``checker.resolve``; the modules are listed there)."""

from ...graph.decompose import serial_chains
from .checker import resolve
from .names import RESERVED, module_name
from .statements import SETTINGS

__all__ = ["RESERVED", "SETTINGS", "module_name", "resolve", "serial_chains"]
