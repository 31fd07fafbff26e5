"""The printed parts' library: what a part is (``base``), the shape helpers (``shapes``,
``housings``, ``dimensions``), the layering (``stack``), and the geometry of the built-in
kinds (one module each, called by the kind's ``part`` method in ``kinds/``).

``build_part(spec, ctx)`` returns a :class:`Part` (bodies modelled in mm, each with its
placement in the component's input frame) or None when the component has nothing to print:
the part of ``spec``'s kind (``ComponentKind.part``; the base class prints a strut, so a new
kind never breaks the build).
"""

from __future__ import annotations

from collections.abc import Callable

from ...kinds import KINDS, kind_of
from .anchor import base_plate, footprint_of
from .base import (
    AnchorSpec,
    Body,
    Bought,
    Part,
    PartContext,
    PartSpec,
    as_matrix,
    local_out,
    to_mm,
)
from .custom import load_geometry
from .generic import generic_part

PartFunction = Callable[[PartSpec, PartContext], "Part | None"]


# Kinds whose two ends are joined by something bought, not printed (a cable's line): how far
# apart the ends are says nothing of the size of what is printed (each kind's
# ``printed_span``).
UNPRINTED_SPAN = frozenset(name for name, kind in KINDS.items() if not kind.printed_span)


def build_part(spec: PartSpec, ctx: PartContext) -> Part | None:
    """The default part of ``spec``'s kind (its kind's ``part``; a generic strut for a kind
    that is not registered)."""
    kind = kind_of(spec.kind)
    return generic_part(spec, ctx) if kind is None else kind.part(spec, ctx)


__all__ = [
    "UNPRINTED_SPAN",
    "AnchorSpec",
    "Body",
    "Bought",
    "Part",
    "PartContext",
    "PartFunction",
    "PartSpec",
    "as_matrix",
    "base_plate",
    "build_part",
    "footprint_of",
    "generic_part",
    "load_geometry",
    "local_out",
    "to_mm",
]
