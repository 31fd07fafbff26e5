"""Spherical: a printed ball on a stem that snaps into a socket with a narrowed mouth.

The socket sits in the input frame, mouth facing +x; the ball turns with the output frame.
Both print with their mounting flange down.
"""

from __future__ import annotations

import math

import numpy as np
from manifold3d import Manifold

from . import dimensions as dim
from .base import Body, Part, PartContext, PartSpec, local_out, to_mm
from .housings import drive_hardware
from .shapes import (
    circle_points,
    screw_holes,
    sphere,
    subtract,
    union,
    z_to,
    zcyl,
)

FLANGE_D = 30.0
FLANGE_T = 4.0


def socket_solid() -> Manifold:
    """The socket, ball centre at the origin, mouth towards +z."""
    r_cavity = dim.BALL / 2 + dim.CLEARANCE
    r_mouth = dim.BALL / 2 - dim.SOCKET_LIP
    z_mouth = math.sqrt(r_cavity**2 - r_mouth**2)
    outer_d = dim.BALL + 2 * dim.CLEARANCE + 6 * dim.WALL
    z_bottom = -(r_cavity + 3 * dim.WALL)
    body = union([zcyl(outer_d, z_bottom, z_mouth), zcyl(FLANGE_D, z_bottom, z_bottom + FLANGE_T)])
    holes = screw_holes(dim.M3, circle_points(3, FLANGE_D / 2 - 4), z_bottom, z_bottom + FLANGE_T)
    # A cone past the mouth clears the stem through ±40° of tilt.
    cone = _cone(2 * r_mouth, 2 * r_mouth + 2 * 20 * math.tan(math.radians(40)), z_mouth, 20)
    return subtract(body, [sphere(2 * r_cavity), cone, *holes])


def _cone(d0: float, d1: float, z0: float, height: float) -> Manifold:
    return Manifold.cylinder(height, d0 / 2, d1 / 2, dim.SEGMENTS).translate((0, 0, z0))


def ball_solid() -> Manifold:
    """The ball on a stem, ball centre at the origin, stem and flange towards +z."""
    stem_top = dim.BALL / 2 + 14
    solid = union(
        [
            sphere(dim.BALL),
            zcyl(dim.BALL_STEM, 0, stem_top),
            zcyl(FLANGE_D, stem_top - FLANGE_T, stem_top),
        ]
    )
    holes = screw_holes(dim.M3, circle_points(3, FLANGE_D / 2 - 4), stem_top - FLANGE_T, stem_top)
    return subtract(solid, holes)


def spherical_part(spec: PartSpec, ctx: PartContext) -> Part:
    out = to_mm(local_out(spec), ctx.mm)
    flip = np.diag([1.0, -1.0, -1.0, 1.0])  # print the ball flange-down
    part = Part(
        [
            Body(socket_solid(), z_to("x")),
            Body(ball_solid().rotate((180, 0, 0)), out @ z_to("x") @ flip, "out"),
        ]
    )
    part.add(f"{dim.M3.name}x10 screw + nut", 6)
    drive_hardware(part, ctx.motor, spec.flag, count=3)
    return part
