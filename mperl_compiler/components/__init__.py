"""The component kinds: one file each, registered here by name."""

from .base import Arg, ComponentKind
from .beam import Beam
from .cable import Cable
from .flexbeam import FlexBeam
from .link import Link
from .parallelogram import Parallelogram
from .prismatic import Prismatic
from .revolute import Revolute
from .spherical import Spherical
from .universal import Universal

KINDS: dict[str, ComponentKind] = {
    kind.name: kind()
    for kind in (
        Beam,
        Link,
        Revolute,
        Prismatic,
        Spherical,
        Universal,
        Parallelogram,
        Cable,
        FlexBeam,
    )
}

__all__ = ["Arg", "ComponentKind", "KINDS"]
