"""Spherical: a printed ball on a stem that snaps into a socket with a narrowed mouth.

The socket sits in the input frame, mouth facing +x; the ball turns with the output frame.
Both print with their mounting flange down.
"""

from __future__ import annotations

import math

import numpy as np
from manifold3d import Manifold

from ...kinds import kind_of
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
STEM_TOP = dim.BALL / 2 + 14  # ball centre to the stem's flange face
SOCKET_DEPTH = dim.BALL / 2 + dim.CLEARANCE + 3 * dim.WALL  # ball centre to the socket's base


def seats(specs: list[PartSpec]) -> dict[str, tuple[float, float]]:
    """The slides whose output carries a ball socket facing along their travel (a Stewart
    leg's actuator): slide name -> (the socket's depth behind the ball centre, mm; the
    roll about the travel, radians, that turns the rail's body away from the platform the
    ball holds).  The carriage ends at the socket instead of reaching past the ball into
    the platform, and the rail passes the platform on its outside."""
    by_name = {s.name: s for s in specs}
    after = {s.before[0]: s for s in specs if s.before}
    out = {}
    for s in specs:
        feeder = by_name.get(s.before[0]) if _is_socket(s) and s.before else None
        if _slides_along_x(feeder):
            out[feeder.name] = (SOCKET_DEPTH, _roll_away(feeder, after.get(s.name)))
    return out


def _is_socket(spec: PartSpec) -> bool:
    """Whether ``spec``'s part is a ball in a socket (``ComponentKind.ball_socket``)."""
    return bool(getattr(kind_of(spec.kind), "ball_socket", False))


def _slides_along_x(spec: PartSpec | None) -> bool:
    """Whether ``spec`` is a slide along its input's +x (where a socket faces)."""
    return (
        spec is not None
        and getattr(kind_of(spec.kind), "stacking", None) == "slide"
        and (spec.axis or "x") == "x"
        and spec.axis_vector in (None, (1.0, 0.0, 0.0))
    )


def _roll_away(slide: PartSpec, bracket: PartSpec | None) -> float:
    """The roll about the slide's x that points its print frame's +z at the far end of
    ``bracket`` (the platform's centre): the rail's body (on -z) then lies outside."""
    if bracket is None:
        return 0.0
    world = np.asarray(slide.world_in, dtype=float).reshape(4, 4)
    far = np.asarray(bracket.world_out, dtype=float).reshape(4, 4)[:3, 3]
    d = world[:3, :3].T @ (far - world[:3, 3])
    if math.hypot(d[1], d[2]) < 1e-9:
        return 0.0
    return math.atan2(-d[1], d[2])


def socket_solid() -> Manifold:
    """The socket, ball centre at the origin, mouth towards +z."""
    r_cavity = dim.BALL / 2 + dim.CLEARANCE
    r_mouth = dim.BALL / 2 - dim.SOCKET_LIP
    z_mouth = math.sqrt(r_cavity**2 - r_mouth**2)
    outer_d = dim.BALL + 2 * dim.CLEARANCE + 6 * dim.WALL
    z_bottom = -SOCKET_DEPTH
    body = union([zcyl(outer_d, z_bottom, z_mouth), zcyl(FLANGE_D, z_bottom, z_bottom + FLANGE_T)])
    holes = screw_holes(dim.M3, circle_points(3, FLANGE_D / 2 - 4), z_bottom, z_bottom + FLANGE_T)
    # A cone past the mouth clears the stem through ±40° of tilt.
    cone = _cone(2 * r_mouth, 2 * r_mouth + 2 * 20 * math.tan(math.radians(40)), z_mouth, 20)
    return subtract(body, [sphere(2 * r_cavity), cone, *holes])


def _cone(d0: float, d1: float, z0: float, height: float) -> Manifold:
    return Manifold.cylinder(height, d0 / 2, d1 / 2, dim.SEGMENTS).translate((0, 0, z0))


def ball_solid() -> Manifold:
    """The ball on a stem, ball centre at the origin, stem and flange towards +z."""
    stem_top = STEM_TOP
    solid = union(
        [
            sphere(dim.BALL),
            zcyl(dim.BALL_STEM, 0, stem_top),
            zcyl(FLANGE_D, stem_top - FLANGE_T, stem_top),
        ]
    )
    holes = screw_holes(dim.M3, circle_points(3, FLANGE_D / 2 - 4), stem_top - FLANGE_T, stem_top)
    return subtract(solid, holes)


def socket_room(clearance: float) -> list[Manifold]:
    """The sphere about the ball centre that holds the socket and its flange in every
    tilt, ``clearance`` beyond: what the platform bracket holding the ball leaves free,
    so that the socket swings under it without touching (the ball's stem flange, above
    the sphere, carries the bracket)."""
    reach = math.hypot(SOCKET_DEPTH, FLANGE_D / 2)
    return [sphere(2 * (reach + clearance))]


def _x_onto(d: np.ndarray) -> np.ndarray:
    """The shortest rotation (4x4) taking +x onto the unit vector ``d``."""
    x = np.array([1.0, 0.0, 0.0])
    axis, c = np.cross(x, d), float(x @ d)
    s = float(np.linalg.norm(axis))
    out = np.eye(4)
    if s < 1e-12:
        out[:3, :3] = np.eye(3) if c > 0 else np.diag([-1.0, -1.0, 1.0])
        return out
    k = axis / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    out[:3, :3] = np.eye(3) + s * K + (1 - c) * K @ K
    return out


def spherical_part(spec: PartSpec, ctx: PartContext) -> Part:
    out = to_mm(local_out(spec), ctx.mm)
    flip = np.diag([1.0, -1.0, -1.0, 1.0])  # print the ball flange-down
    # The stem leaves the socket along its axis at home (the input's +x, in the output
    # frame): the joint starts untilted, with the mouth's whole cone to swing in.
    stem = out[:3, :3].T @ np.array([1.0, 0.0, 0.0])
    part = Part(
        [
            Body(socket_solid(), z_to("x")),
            Body(ball_solid().rotate((180, 0, 0)), out @ _x_onto(stem) @ z_to("x") @ flip, "out"),
        ]
    )
    part.keep_clear = [c.transform(z_to("x")[:3, :]) for c in socket_room(ctx.clearance)]
    part.standoff = tuple(float(v) for v in STEM_TOP * stem)  # where the bracket holds
    part.add(f"{dim.M3.name}x10 screw + nut", 6)
    drive_hardware(part, ctx.motor, spec.flag, count=3)
    return part
