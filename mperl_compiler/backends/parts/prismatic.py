"""Prismatic: a rail (two 8 mm rods between end blocks) and a carriage on LM8UU bearings.

Actuated, a T8 lead screw driven from the rail's input end turns in a nut in the carriage;
sensed, a magnetic strip along the rail is read by a linear encoder.  Modelled along +x
(the rail prints flat on its base plate) and turned onto the chosen axis.
"""

from __future__ import annotations

from dataclasses import dataclass

from ...kinds import kind_of
from . import dimensions as dim
from .base import Body, Bought, Part, PartContext, PartSpec
from .housings import drive_hardware, joint_top
from .shapes import (
    box,
    cbox,
    circle_points,
    rotation,
    screw_holes,
    subtract,
    translation,
    union,
    x_to,
    xcyl,
)

COUPLER_ROOM = 25.0  # between the motor end block and the carriage's lowest position


def travel(spec: PartSpec, name: str) -> tuple[float, float]:
    """The joint variable's bounds (metres): given, else the kind's default."""
    if name in spec.bounds:
        return spec.bounds[name]
    decl = kind_of(spec.kind).axis_choice[name]  # type: ignore[union-attr]
    return decl.lo, decl.hi


@dataclass(frozen=True)
class _Rail:
    """Where a rail's pieces go (mm, the rail's print frame: x along the travel)."""

    x0: float
    x1: float
    z_axis: float  # rods and screw run along x at this height
    z_base: float
    z_block: float
    z_motor_top: float
    half_y: float
    back: float  # the carriage's centre behind the output frame (``carriage_back``)
    roll: float  # about x: the rail and carriage turned off the platform (set back only)


def _rail_geometry(spec: PartSpec, ctx: PartContext, lo: float, hi: float, home: float) -> _Rail:
    cx, _, cz = dim.CARRIAGE
    z_axis = joint_top() - cz / 2
    actuated = spec.flag == "actuated"
    motor = ctx.motor
    back = carriage_back(ctx, lo, home)
    x0 = min(lo, home) * ctx.mm - back - cx / 2 - (COUPLER_ROOM if actuated else 0.0) - dim.RAIL_END
    x1 = max(hi, home) * ctx.mm - back + cx / 2 + dim.RAIL_END
    below = motor.body / 2 + 2 * dim.WALL if actuated and not motor.round else 0.0
    z_base = min(z_axis - cz / 2 - 1 - dim.BASE_THICK, z_axis - below)
    z_block = z_axis + dim.ROD / 2 + 3 * dim.WALL
    half_y = dim.CARRIAGE[1] / 2
    if actuated and motor.round:  # the 28BYJ-48 stands above the screw, its ears along y
        half_y = max(half_y, motor.hole_spacing / 2 + 5)
        z_motor_top = z_axis + motor.shaft_offset + motor.body / 2 + dim.WALL
    else:
        z_motor_top = z_axis + (motor.body / 2 + dim.WALL if actuated else 0)
    # Only a set-back carriage's rail is rolled off the platform: a leg too short for it
    # keeps the plain rail (rolled, it would swing into the neighbouring joints).
    roll = ctx.roll if back > 0 else 0.0
    return _Rail(x0, x1, z_axis, z_base, z_block, z_motor_top, half_y, back, roll)


def carriage_back(ctx: PartContext, lo: float, home: float) -> float:
    """How far (mm) the carriage's centre sits behind the output frame along the travel:
    so far that its end face is the base of the ball socket seated on it, where the rail
    still starts in front of its input frame (else 0: it would reach back through the
    joint before it)."""
    if ctx.seat <= 0:
        return 0.0
    cx = dim.CARRIAGE[0]
    back = ctx.seat + cx / 2
    near = min(lo, home) * ctx.mm - back - cx / 2 - COUPLER_ROOM - dim.RAIL_END
    return back if near >= 0 else 0.0


def _rods(r: _Rail) -> list[tuple[float, float]]:
    return [(sy * dim.ROD_SPACING / 2, r.z_axis) for sy in (-1, 1)]


def _rail_body(r: _Rail, motor, actuated: bool, axis: str, roll: float = 0.0) -> Body:
    """The rail: base plate, two end blocks, rod and screw holes (and the motor's face)."""
    cy = dim.CARRIAGE[1]
    rail = union(
        [
            box(r.x0, r.x1, -r.half_y, r.half_y, r.z_base, r.z_base + dim.BASE_THICK),
            box(
                r.x0,
                r.x0 + dim.RAIL_END,
                -r.half_y,
                r.half_y,
                r.z_base,
                max(r.z_block, r.z_motor_top),
            ),
            box(r.x1 - dim.RAIL_END, r.x1, -cy / 2, cy / 2, r.z_base, r.z_block),
        ]
    )
    cutters = [xcyl(dim.ROD + 2 * dim.PRESS, r.x0 - 1, r.x1 + 1, p) for p in _rods(r)]
    cutters += screw_holes(
        dim.M3,
        [(x, sy * (r.half_y - 6)) for x in (r.x0 + 30, r.x1 - 30) for sy in (-1, 1)],
        r.z_base,
        r.z_base + dim.BASE_THICK,
    )
    if actuated:
        cutters += _drive_cutters(r, motor)
    return Body(subtract(rail, cutters), x_to(axis) @ rotation("x", roll))


def _drive_cutters(r: _Rail, motor) -> list:
    """The screw's bearing at the far end, the motor's spigot and screws at the near end."""
    b = dim.B608
    z_axis, x0, x1 = r.z_axis, r.x0, r.x1
    cutters = [
        xcyl(b.outer + 2 * dim.PRESS, x1 - b.width, x1 + 1, (0, z_axis)),
        xcyl(b.bore + 2, x1 - dim.RAIL_END - 1, x1, (0, z_axis)),
        # Motor face on the outside of the input end block: spigot and screw holes along x.
        xcyl(motor.boss + 2 * dim.CLEARANCE + 1, x0 - 1, x0 + dim.RAIL_END + 1, (0, z_axis)),
    ]
    if motor.round:
        mz = z_axis + motor.shaft_offset
        pts = [(sy * motor.hole_spacing / 2, mz) for sy in (-1, 1)]
    else:
        h = motor.hole_spacing / 2
        pts = [(sy * h, z_axis + sz * h) for sy in (-1, 1) for sz in (-1, 1)]
    return cutters + [xcyl(motor.screw.hole, x0 - 1, x0 + dim.RAIL_END + 1, p, 16) for p in pts]


def _carriage_body(r: _Rail, spec: PartSpec, ctx: PartContext, home: float, axis: str) -> Body:
    """The carriage, centred on x = 0 in its own frame and placed at the home position."""
    cx, cy, cz = dim.CARRIAGE
    z_axis, z_top = r.z_axis, joint_top()
    carriage = cbox((cx, cy, cz), (0, 0, z_axis))
    cut = [xcyl(dim.LM8UU.outer + 2 * dim.PRESS, -cx, cx, p) for p in _rods(r)]
    cut += screw_holes(
        dim.M3, [(sx * 12, sy * 8) for sx in (-1, 1) for sy in (-1, 1)], z_top - 6, z_top
    )
    if spec.flag == "actuated":
        cut.append(xcyl(dim.LEADNUT_BODY + 2 * dim.CLEARANCE, -cx, cx, (0, z_axis)))
        cut.append(
            xcyl(
                dim.LEADNUT_FLANGE + 2 * dim.CLEARANCE,
                cx / 2 - dim.LEADNUT_FLANGE_THICK,
                cx,
                (0, z_axis),
            )
        )
        cut += [
            xcyl(dim.M3.hole, 0, cx, p, 16)
            for p in circle_points(4, dim.LEADNUT_BOLT_CIRCLE / 2, 0.785, (0, z_axis))
        ]
    if spec.flag == "sensed":  # the slide pot's knob rides in a slot under the carriage
        cut.append(box(-2, 2, -3, 3, z_axis - cz / 2 - 1, z_axis - cz / 2 + 6))
    # Centred on the output frame, or set back behind the socket seated on its end face.
    at = translation(home * ctx.mm - r.back, 0, 0)
    return Body(subtract(carriage, cut), x_to(axis) @ rotation("x", r.roll) @ at, "out")


def _rail_hardware(part: Part, r: _Rail, motor, flag: str | None) -> None:
    rail_mm = round(r.x1 - r.x0)
    part.add(f"{dim.ROD:g} mm smooth rod, {rail_mm} mm", 2)
    part.add(dim.LM8UU.name, 2)
    part.add(f"{dim.M3.name}x10 screw + nut", 4 + 4)  # base plate, carriage top
    if flag == "actuated":
        part.add(f"T8 lead screw, {round(r.x1 - r.x0 - COUPLER_ROOM)} mm")
        part.add("T8 brass lead nut")
        part.add(dim.B608.name)
        part.add(dim.COUPLER)
        part.add(f"{dim.M3.name}x16 screw + nut", 4)  # lead nut
    drive_hardware(part, motor, flag, linear=True)


def prismatic_part(spec: PartSpec, ctx: PartContext) -> Part:
    axis = spec.axis or "x"
    lo, hi = travel(spec, axis)
    home = spec.dynamics.get(axis, (lo + hi) / 2)
    actuated = spec.flag == "actuated"
    motor = ctx.motor
    r = _rail_geometry(spec, ctx, lo, hi, home)
    rail_body = _rail_body(r, motor, actuated, axis, r.roll)
    part = Part([rail_body, _carriage_body(r, spec, ctx, home, axis)])
    if actuated:  # the motor outside the input end block, shaft along x into the screw
        centre = translation(
            r.x0 - motor.length / 2, 0, r.z_axis + (motor.shaft_offset if motor.round else 0)
        )
        size = (motor.length, motor.body, motor.body)
        part.bought.append(Bought(motor.name, motor.mass, size, rail_body.placement @ centre))
    _rail_hardware(part, r, motor, spec.flag)
    return part
