"""Primitive solids and poses shared by the part modules (mm, degrees for Manifold)."""

from __future__ import annotations

import math

import numpy as np
from manifold3d import Manifold

from ...runtime.se3 import axis_rotation4
from . import dimensions as dim


def box(x0: float, x1: float, y0: float, y1: float, z0: float, z1: float) -> Manifold:
    """An axis-aligned box by its extents."""
    return Manifold.cube((x1 - x0, y1 - y0, z1 - z0)).translate((x0, y0, z0))


def cbox(size: tuple[float, float, float], at: tuple[float, float, float] = (0, 0, 0)) -> Manifold:
    """A box of ``size`` centred at ``at``."""
    return Manifold.cube(size, True).translate(at)


def zcyl(
    d: float,
    z0: float,
    z1: float,
    at: tuple[float, float] = (0.0, 0.0),
    segments: int = dim.SEGMENTS,
) -> Manifold:
    """A cylinder of diameter ``d`` along z from ``z0`` to ``z1`` at ``at`` = (x, y)."""
    return Manifold.cylinder(z1 - z0, d / 2, d / 2, segments).translate((at[0], at[1], z0))


def xcyl(
    d: float,
    x0: float,
    x1: float,
    at: tuple[float, float] = (0.0, 0.0),
    segments: int = dim.SEGMENTS,
) -> Manifold:
    """A cylinder along x from ``x0`` to ``x1`` through (y, z) = ``at``."""
    c = Manifold.cylinder(x1 - x0, d / 2, d / 2, segments).rotate((0, 90, 0))
    return c.translate((x0, at[0], at[1]))


def ycyl(
    d: float,
    y0: float,
    y1: float,
    at: tuple[float, float] = (0.0, 0.0),
    segments: int = dim.SEGMENTS,
) -> Manifold:
    """A cylinder along y from ``y0`` to ``y1`` through (x, z) = ``at``."""
    c = Manifold.cylinder(y1 - y0, d / 2, d / 2, segments).rotate((-90, 0, 0))
    return c.translate((at[0], y0, at[1]))


def sphere(d: float, at: tuple[float, float, float] = (0, 0, 0)) -> Manifold:
    return Manifold.sphere(d / 2, dim.BALL_SEGMENTS).translate(at)


def union(solids: list[Manifold]) -> Manifold:
    """One boolean union of many solids (faster than chaining ``+``)."""
    return Manifold.batch_boolean(solids, _op("Add")) if len(solids) > 1 else solids[0]


def subtract(solid: Manifold, cutters: list[Manifold]) -> Manifold:
    """``solid`` minus all ``cutters`` in one boolean."""
    if not cutters:
        return solid
    return Manifold.batch_boolean([solid, *cutters], _op("Subtract"))


def _op(name: str):
    from manifold3d import OpType

    return getattr(OpType, name)


def screw_holes(
    screw: dim.Screw,
    points: list[tuple[float, float]],
    z0: float,
    z1: float,
    counterbore_top: bool = False,
) -> list[Manifold]:
    """Clearance holes along z through ``z0..z1`` (optionally head counterbores at the top)."""
    d = screw.hole
    holes = [zcyl(d, z0 - 1, z1 + 1, p, 16) for p in points]
    if counterbore_top:
        holes += [
            zcyl(screw.head + 2 * dim.CLEARANCE, z1 - screw.head_height, z1 + 1, p, 24)
            for p in points
        ]
    return holes


def circle_points(
    n: int, radius: float, phase: float = 0.0, centre: tuple[float, float] = (0.0, 0.0)
) -> list[tuple[float, float]]:
    return [
        (
            centre[0] + radius * math.cos(phase + 2 * math.pi * i / n),
            centre[1] + radius * math.sin(phase + 2 * math.pi * i / n),
        )
        for i in range(n)
    ]


def bearing_seat(bearing: dim.Bearing, z_top: float) -> list[Manifold]:
    """A press-fit pocket for ``bearing`` from ``z_top`` down, and the bore through below."""
    od = bearing.outer + 2 * dim.PRESS
    return [
        zcyl(od, z_top - bearing.width, z_top + 1),
        zcyl(bearing.bore + 2 + 2 * dim.CLEARANCE, z_top - 200, z_top),  # shaft clearance
    ]


# ------------------------------------------------------------------ poses (4x4, mm)
ANGLE_AXES = {"yaw": "z", "pitch": "y", "roll": "x"}  # the axis a named angle turns about


def translation(x: float, y: float, z: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def rotation(axis: str, angle: float) -> np.ndarray:
    """A rotation by ``angle`` radians about the local x, y or z axis."""
    return axis_rotation4("xyz".index(axis), angle)


def z_to(axis: str) -> np.ndarray:
    """The rotation taking a model's +z (its joint axis as printed) onto local ``axis``."""
    if axis == "x":
        return rotation("y", math.pi / 2)
    if axis == "y":
        return rotation("x", -math.pi / 2)
    return np.eye(4)


def x_to(axis: str) -> np.ndarray:
    """The rotation taking a model's +x (a rail as printed) onto local ``axis``."""
    if axis == "y":
        return rotation("z", math.pi / 2)
    if axis == "z":
        return rotation("y", -math.pi / 2)
    return np.eye(4)
