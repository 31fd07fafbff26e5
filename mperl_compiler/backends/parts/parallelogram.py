"""Parallelogram: twin printed rods with a ball cup at each end (a delta robot's forearm).

The rods lie along the direction ``R_z(yaw)·R_y(pitch)·x`` at home, spaced along the
local y; each cup snaps over a ball stud and a spring pair holds the rods together.
"""

from __future__ import annotations

import numpy as np
from manifold3d import Manifold

from . import dimensions as dim
from .base import Body, Part, PartContext, PartSpec, local_out
from .housings import drive_hardware
from .shapes import box, rotation, sphere, subtract, union, zcyl

CUP = dim.ROD_END_BALL + 2 * dim.CLEARANCE + 4 * dim.WALL
CUP_DEPTH = dim.ROD_END_BALL / 2 + dim.CLEARANCE + 2 * dim.WALL  # ball centre to the bed


def rods_solid(length_mm: float) -> Manifold:
    """Both rods, ball centres at (0, ±s/2, 0) and (L, ±s/2, 0), lying on z = -CUP_DEPTH."""
    rods, cups = [], []
    bar = dim.PARALLEL_ROD
    for y in (-dim.PARALLEL_SPACING / 2, dim.PARALLEL_SPACING / 2):
        rods.append(box(0, length_mm, y - bar / 2, y + bar / 2, -CUP_DEPTH, -CUP_DEPTH + bar))
        for x in (0.0, length_mm):
            rods.append(zcyl(CUP, -CUP_DEPTH, 0, (x, y)))
            cups.append(sphere(dim.ROD_END_BALL + 2 * dim.CLEARANCE, (x, y, 0)))
    return subtract(union(rods), cups)


def parallelogram_part(spec: PartSpec, ctx: PartContext) -> Part:
    length = spec.statics.get("length")
    if length is None:
        length = float(np.linalg.norm(local_out(spec)[:3, 3]))
    yaw, pitch = spec.dynamics.get("yaw", 0.0), spec.dynamics.get("pitch", 0.0)
    placement = rotation("z", yaw) @ rotation("y", pitch)
    part = Part([Body(rods_solid(length * ctx.mm), placement, "pitch")])
    part.add(dim.ROD_END_BALL_STUD, 4)
    part.add(dim.PARALLEL_SPRING, 2)
    drive_hardware(part, ctx.motor, spec.flag, count=2)
    return part
