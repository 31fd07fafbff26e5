"""Beam: a bar along +x with a 608 seat and an M3 bolt circle at each joint end."""

from __future__ import annotations

import math

import numpy as np

from . import dimensions as dim
from .base import Body, Part, PartContext, PartSpec, local_out
from .shapes import bearing_seat, box, circle_points, screw_holes, subtract, union, zcyl

BOLT_CIRCLE = dim.B608.outer / 2 + dim.WALL + dim.M3.hole / 2 + 0.5
BOSS = 2 * (BOLT_CIRCLE + dim.M3.hole / 2 + dim.WALL + 0.5)


def beam_length(spec: PartSpec) -> float:
    """The beam's length in metres: its static value, else the home pose's distance."""
    length = spec.statics.get("length")
    if length is None:
        length = float(np.linalg.norm(local_out(spec)[:3, 3]))
    return length


def beam_body(length_mm: float) -> Body:
    """The bar, centred on the x axis (z = 0 is the joint plane); prints flat as modelled."""
    h = dim.BEAM_HEIGHT / 2
    ends = (0.0, length_mm)
    solid = union(
        [
            box(0, length_mm, -dim.BEAM_WIDTH / 2, dim.BEAM_WIDTH / 2, -h, h),
            *[zcyl(BOSS, -h, h, (x, 0)) for x in ends],
        ]
    )
    cutters = []
    for x, phase in zip(ends, (math.pi / 3, 0.0)):  # keep the bolts off the bar's centre line
        cutters += [c.translate((x, 0, 0)) for c in bearing_seat(dim.B608, h)]
        cutters += screw_holes(dim.M3, circle_points(3, BOLT_CIRCLE, phase, (x, 0)), -h, h)
    # Accessory holes along the bar (cable ties, sensors), where there is room.
    first, last = BOSS / 2 + dim.M3.hole, length_mm - BOSS / 2 - dim.M3.hole
    n = int((last - first) // dim.BOLT_PITCH) + 1 if last > first else 0
    cutters += screw_holes(dim.M3, [(first + i * dim.BOLT_PITCH, 0.0) for i in range(n)], -h, h)
    return Body(subtract(solid, cutters))


def beam_part(spec: PartSpec, ctx: PartContext) -> Part:
    part = Part([beam_body(beam_length(spec) * ctx.mm)])
    part.add(dim.B608.name, 2)
    part.add(f"{dim.M3.name}x16 screw + nut", 6)
    return part
