"""Anchor base plate: a plate under the anchored part, screwed to the table at its corners.

It lies in the anchor frame just below the lowest point of the anchored component's part
and carries the M3 square every housing flange shares.
"""

from __future__ import annotations

import numpy as np
from manifold3d import Manifold

from . import dimensions as dim
from .base import Body, Part
from .shapes import box, screw_holes, subtract


def base_plate(footprint: tuple[float, float, float, float, float] | None) -> Part:
    """``footprint`` = (xmin, xmax, ymin, ymax, zmin) of the anchored part in the anchor
    frame (mm), or None for an anchored component without a part."""
    if footprint is None:
        footprint = (
            -dim.BASE_MIN / 2,
            dim.BASE_MIN / 2,
            -dim.BASE_MIN / 2,
            dim.BASE_MIN / 2,
            -dim.BEAM_HEIGHT / 2,
        )
    x0, x1, y0, y1, z_top = footprint
    m = dim.BASE_MARGIN
    x0, x1 = min(x0 - m, -dim.BASE_MIN / 2), max(x1 + m, dim.BASE_MIN / 2)
    y0, y1 = min(y0 - m, -dim.BASE_MIN / 2), max(y1 + m, dim.BASE_MIN / 2)
    z0 = z_top - dim.BASE_THICK
    plate = box(x0, x1, y0, y1, z0, z_top)
    inset = dim.BASE_SCREW.head / 2 + 3
    corners = [(x, y) for x in (x0 + inset, x1 - inset) for y in (y0 + inset, y1 - inset)]
    half = dim.MOUNT_HOLES / 2
    mount = [(sx * half, sy * half) for sx in (-1, 1) for sy in (-1, 1)]
    holes = screw_holes(dim.BASE_SCREW, corners, z0, z_top, counterbore_top=True)
    holes += screw_holes(dim.M3, mount, z0, z_top)
    part = Part([Body(subtract(plate, holes))])
    part.add(f"{dim.BASE_SCREW.name} wood screw", 4)
    return part


def footprint_of(bodies: list[tuple[Manifold, np.ndarray]]) -> tuple[float, ...] | None:
    """The bounding box of placed bodies (solid, placement) in their component's frame."""
    if not bodies:
        return None
    pts = []
    for solid, placement in bodies:
        x0, y0, z0, x1, y1, z1 = solid.bounding_box()
        corners = np.array([[x, y, z, 1.0] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)])
        pts.append((placement @ corners.T).T[:, :3])
    p = np.vstack(pts)
    return (p[:, 0].min(), p[:, 0].max(), p[:, 1].min(), p[:, 1].max(), p[:, 2].min())
