"""The component kinds: one module each in this package, found by discovery.

Every module here but ``base`` is imported once, and every :class:`ComponentKind` subclass
it defines is registered under its ``name``: adding a kind is adding a file (see
``docs/design/kinds.md``).  :data:`KINDS` lists them in their ``order`` (then by name), the
order the error messages and the README list them in.
"""

from __future__ import annotations

import importlib
import pkgutil

from .base import Arg, ComponentKind


def _discover() -> dict[str, ComponentKind]:
    found: dict[str, ComponentKind] = {}
    for info in pkgutil.iter_modules(__path__):
        if info.name == "base" or info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        for value in vars(module).values():
            if (
                isinstance(value, type)
                and issubclass(value, ComponentKind)
                and value.__module__ == module.__name__  # defined here, not imported
            ):
                if value.name in found:
                    raise RuntimeError(f"two component kinds are named {value.name!r}")
                found[value.name] = value()
    return dict(sorted(found.items(), key=lambda item: (item[1].order, item[0])))


KINDS: dict[str, ComponentKind] = _discover()


def kind_of(name: str) -> ComponentKind | None:
    """The kind named ``name`` (a :attr:`~..ir.Component.kind`), None for an unknown one."""
    return KINDS.get(name)


__all__ = ["Arg", "ComponentKind", "KINDS", "kind_of"]
