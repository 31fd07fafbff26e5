"""The old name of :mod:`mperl_compiler.kinds` (the component kinds), kept so that code not
yet renamed still imports; new code imports ``mperl_compiler.kinds``."""

from .kinds import KINDS, Arg, ComponentKind, kind_of

__all__ = ["Arg", "ComponentKind", "KINDS", "kind_of"]
