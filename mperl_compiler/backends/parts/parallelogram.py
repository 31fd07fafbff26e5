"""Parallelogram: twin printed rods with a ball cup at each end (a delta robot's forearm).

The rods lie along the direction ``R_z(yaw)·R_y(pitch)·x`` at home, spaced along the
local y; each cup snaps over a ball stud and a spring pair holds the rods together.
"""

from __future__ import annotations

import numpy as np
from manifold3d import Manifold

from ...kinds import kind_of
from . import dimensions as dim
from .base import Body, Part, PartContext, PartSpec, local_out
from .housings import drive_hardware
from .shapes import box, rotation, sphere, subtract, union, zcyl

CUP = dim.ROD_END_BALL + 2 * dim.CLEARANCE + 4 * dim.WALL
CUP_DEPTH = dim.ROD_END_BALL / 2 + dim.CLEARANCE + 2 * dim.WALL  # ball centre to the bed


def rods_solid(length_mm: float, spacing: float = dim.PARALLEL_SPACING) -> Manifold:
    """Both rods, ball centres at (0, ±s/2, 0) and (L, ±s/2, 0), lying on z = -CUP_DEPTH."""
    rods, cups = [], []
    bar = dim.PARALLEL_ROD
    for y in (-spacing / 2, spacing / 2):
        rods.append(box(0, length_mm, y - bar / 2, y + bar / 2, -CUP_DEPTH, -CUP_DEPTH + bar))
        for x in (0.0, length_mm):
            rods.append(zcyl(CUP, -CUP_DEPTH, 0, (x, y)))
            cups.append(sphere(dim.ROD_END_BALL + 2 * dim.CLEARANCE, (x, y, 0)))
    return subtract(union(rods), cups)


def _length_and_placement(spec: PartSpec, mm: float) -> tuple[float, np.ndarray]:
    """The rods' length (mm) and their print frame in the input frame at home."""
    length = spec.statics.get("length")
    if length is None:
        length = float(np.linalg.norm(local_out(spec)[:3, 3]))
    yaw, pitch = spec.dynamics.get("yaw", 0.0), spec.dynamics.get("pitch", 0.0)
    return length * mm, rotation("z", yaw) @ rotation("y", pitch)


def cups_room(length_mm: float, spacing: float, clearance: float) -> list[Manifold]:
    """Where the far cups are, ``clearance`` around them, in the rods' print frame: what
    the platform that carries their ball studs must leave free."""
    d, depth = CUP + 2 * clearance, CUP_DEPTH + clearance
    return [zcyl(d, -depth, clearance, (length_mm, y)) for y in (-spacing / 2, spacing / 2)]


def rod_spacing(specs: list[PartSpec], mm: float, clearance: float) -> float:
    """The widest twin rod spacing (mm, at most ``PARALLEL_SPACING``) at which no two
    parallelograms' rods and cups come within ``clearance`` of each other at home (a small
    delta platform brings the cups of neighbouring legs together).  One spacing for all,
    so that the legs stay alike."""
    rods = [s for s in specs if getattr(kind_of(s.kind), "twin_rods", False)]
    if len(rods) < 2:
        return dim.PARALLEL_SPACING
    poses = []
    for s in rods:
        length, placement = _length_and_placement(s, mm)
        world = np.asarray(s.world_in, dtype=float).reshape(4, 4)
        world[:3, 3] *= mm
        poses.append((length, world @ placement))
    narrowest = CUP + 2 * dim.WALL  # two cups of one pair side by side
    for spacing in np.arange(dim.PARALLEL_SPACING, narrowest - 1e-9, -1.0):
        if _rods_clear(poses, float(spacing), clearance):
            return float(spacing)
    return narrowest


def _rods_clear(poses, spacing: float, clearance: float) -> bool:
    """Whether the rods of every pair of parallelograms keep ``clearance`` apart."""
    solids = []
    for length, pose in poses:
        grown = union([rods_solid(length, spacing), *cups_room(length, spacing, clearance)])
        solids.append(grown.transform(pose[:3, :]))
    return all((a ^ b).volume() < 1e-3 for i, a in enumerate(solids) for b in solids[i + 1 :])


def parallelogram_part(spec: PartSpec, ctx: PartContext) -> Part:
    length, placement = _length_and_placement(spec, ctx.mm)
    spacing = ctx.rod_spacing
    part = Part([Body(rods_solid(length, spacing), placement, "pitch")])
    part.keep_clear = [
        c.transform(placement[:3, :]) for c in cups_room(length, spacing, ctx.clearance)
    ]
    part.add(dim.ROD_END_BALL_STUD, 4)
    part.add(dim.PARALLEL_SPRING, 2)
    drive_hardware(part, ctx.motor, spec.flag, count=2)
    return part
