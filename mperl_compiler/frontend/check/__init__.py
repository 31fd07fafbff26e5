"""The checker: the syntax tree of a file to a resolved :class:`~mperl_compiler.ir.Program`."""

from .checker import RESERVED, SETTINGS, module_name, resolve, serial_chains

__all__ = ["RESERVED", "SETTINGS", "module_name", "resolve", "serial_chains"]
