"""Universal: two printed yokes on a printed cross (spider) with 5 mm pins.

The input yoke holds the cross's yaw pins (local z), the output yoke its pitch pins; the
cross turns with the yaw, the output yoke with yaw and pitch.  A yoke prints base-down, the
cross flat.
"""

from __future__ import annotations

import numpy as np
from manifold3d import Manifold

from . import dimensions as dim
from .base import Body, Part, PartContext, PartSpec, local_out, to_mm
from .housings import drive_hardware
from .shapes import box, cbox, rotation, screw_holes, subtract, union, xcyl, ycyl

ARM_IN = dim.CROSS_ARM / 2 - dim.YOKE_THICK + 1.0  # inner face of a yoke arm
ARM_OUT = ARM_IN + dim.YOKE_THICK
HUB = 2 * ARM_IN - 2 * dim.CLEARANCE - 2.0  # the cross's centre block
REACH = 18.0  # pin centre to the yoke's base

# Print frame -> component frame of the three pieces (columns: where print x, y, z go).
IN_YOKE = np.array([[0, 0, 1, 0], [0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1]], dtype=float)
OUT_YOKE = np.array([[0, 0, -1, 0], [1, 0, 0, 0], [0, -1, 0, 0], [0, 0, 0, 1]], dtype=float)
CROSS = np.array([[0, 0, -1, 0], [0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1]], dtype=float)


def yoke_solid() -> Manifold:
    """A fork: base below (-z), two arms at x = ±ARM_IN..ARM_OUT, pin holes along x."""
    w = 12.0
    base_top = -REACH
    solid = union(
        [
            box(-ARM_OUT, ARM_OUT, -w / 2, w / 2, base_top - 6, base_top),
            *[
                box(s0, s1, -w / 2, w / 2, base_top, 0)
                for s0, s1 in ((-ARM_OUT, -ARM_IN), (ARM_IN, ARM_OUT))
            ],
            xcyl(w, -ARM_OUT, -ARM_IN),
            xcyl(w, ARM_IN, ARM_OUT),
        ]
    )
    holes = [xcyl(dim.CROSS_PIN + 2 * dim.CLEARANCE, -ARM_OUT - 1, ARM_OUT + 1)]
    holes += screw_holes(dim.M3, [(0, 0)], base_top - 6, base_top)
    return subtract(solid, holes)


def cross_solid() -> Manifold:
    """The spider: a hub and pins along x and y, lying flat on z = -pin/2."""
    half = dim.CROSS_ARM / 2
    return union(
        [
            cbox((HUB, HUB, dim.CROSS_PIN)),
            xcyl(dim.CROSS_PIN, -half, half),
            ycyl(dim.CROSS_PIN, -half, half),
        ]
    )


def universal_part(spec: PartSpec, ctx: PartContext) -> Part:
    yaw = spec.dynamics.get("yaw", 0.0)
    out = to_mm(local_out(spec), ctx.mm)
    part = Part(
        [
            Body(yoke_solid(), IN_YOKE),
            Body(cross_solid(), rotation("z", yaw) @ CROSS, "yaw"),
            Body(yoke_solid(), out @ OUT_YOKE, "out"),
        ]
    )
    part.add(f"{dim.M3.name}x20 screw + nut", 2)
    drive_hardware(part, ctx.motor, spec.flag, count=2)
    return part
