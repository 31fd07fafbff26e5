"""Default printable parts: one module per component kind, registered here by kind name.

``build_part(spec, ctx)`` returns a :class:`Part` (bodies modelled in mm, each with its
placement in the component's input frame) or None when the component has nothing to print.
A kind missing from :data:`PARTS` gets :func:`generic_part`, so a new kind never breaks the
build.
"""

from __future__ import annotations

from collections.abc import Callable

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
from .beam import beam_part
from .cable import cable_part
from .custom import load_geometry
from .flexbeam import flexbeam_part
from .generic import generic_part
from .link import link_part
from .parallelogram import parallelogram_part
from .prismatic import prismatic_part
from .revolute import revolute_part
from .spherical import spherical_part
from .universal import universal_part

PartFunction = Callable[[PartSpec, PartContext], "Part | None"]

PARTS: dict[str, PartFunction] = {
    "Beam": beam_part,
    "Link": link_part,
    "Revolute": revolute_part,
    "Prismatic": prismatic_part,
    "Spherical": spherical_part,
    "Universal": universal_part,
    "Parallelogram": parallelogram_part,
    "Cable": cable_part,
    "FlexBeam": flexbeam_part,
}

# Kinds whose two ends are joined by something bought, not printed (a cable's line): how far
# apart the ends are says nothing of the size of what is printed.
UNPRINTED_SPAN = frozenset({"Cable"})


def build_part(spec: PartSpec, ctx: PartContext) -> Part | None:
    """The default part of ``spec``'s kind (a generic strut for an unknown kind)."""
    return PARTS.get(spec.kind, generic_part)(spec, ctx)


__all__ = [
    "PARTS",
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
