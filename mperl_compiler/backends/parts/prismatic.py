"""Prismatic: a rail (two 8 mm rods between end blocks) and a carriage on LM8UU bearings.

Actuated, a T8 lead screw driven from the rail's input end turns in a nut in the carriage;
sensed, a magnetic strip along the rail is read by a linear encoder.  Modelled along +x
(the rail prints flat on its base plate) and turned onto the chosen axis.
"""

from __future__ import annotations

from ...kinds import kind_of
from . import dimensions as dim
from .base import Body, Bought, Part, PartContext, PartSpec
from .housings import drive_hardware, joint_top
from .shapes import (
    box,
    cbox,
    circle_points,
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


def prismatic_part(spec: PartSpec, ctx: PartContext) -> Part:
    axis = spec.axis or "x"
    lo, hi = travel(spec, axis)
    home = spec.dynamics.get(axis, (lo + hi) / 2)
    cx, cy, cz = dim.CARRIAGE
    z_top = joint_top()  # the carriage's top face, just under the next part
    z_axis = z_top - cz / 2  # rods and screw run along x at this height
    actuated = spec.flag == "actuated"
    motor = ctx.motor

    # The rail: base plate, two end blocks, rod and screw holes.
    x0 = min(lo, home) * ctx.mm - cx / 2 - (COUPLER_ROOM if actuated else 0.0) - dim.RAIL_END
    x1 = max(hi, home) * ctx.mm + cx / 2 + dim.RAIL_END
    below = motor.body / 2 + 2 * dim.WALL if actuated and not motor.round else 0.0
    z_base = min(z_axis - cz / 2 - 1 - dim.BASE_THICK, z_axis - below)
    z_block = z_axis + dim.ROD / 2 + 3 * dim.WALL
    half_y = cy / 2
    if actuated and motor.round:  # the 28BYJ-48 stands above the screw, its ears along y
        half_y = max(half_y, motor.hole_spacing / 2 + 5)
        z_motor_top = z_axis + motor.shaft_offset + motor.body / 2 + dim.WALL
    else:
        z_motor_top = z_axis + (motor.body / 2 + dim.WALL if actuated else 0)
    rail = union(
        [
            box(x0, x1, -half_y, half_y, z_base, z_base + dim.BASE_THICK),
            box(x0, x0 + dim.RAIL_END, -half_y, half_y, z_base, max(z_block, z_motor_top)),
            box(x1 - dim.RAIL_END, x1, -cy / 2, cy / 2, z_base, z_block),
        ]
    )
    rods = [(sy * dim.ROD_SPACING / 2, z_axis) for sy in (-1, 1)]
    cutters = [xcyl(dim.ROD + 2 * dim.PRESS, x0 - 1, x1 + 1, p) for p in rods]
    cutters += screw_holes(
        dim.M3,
        [(x, sy * (half_y - 6)) for x in (x0 + 30, x1 - 30) for sy in (-1, 1)],
        z_base,
        z_base + dim.BASE_THICK,
    )
    if actuated:
        b = dim.B608
        cutters.append(xcyl(b.outer + 2 * dim.PRESS, x1 - b.width, x1 + 1, (0, z_axis)))
        cutters.append(xcyl(b.bore + 2, x1 - dim.RAIL_END - 1, x1, (0, z_axis)))
        # Motor face on the outside of the input end block: spigot and screw holes along x.
        cutters.append(
            xcyl(motor.boss + 2 * dim.CLEARANCE + 1, x0 - 1, x0 + dim.RAIL_END + 1, (0, z_axis))
        )
        if motor.round:
            mz = z_axis + motor.shaft_offset
            pts = [(sy * motor.hole_spacing / 2, mz) for sy in (-1, 1)]
        else:
            h = motor.hole_spacing / 2
            pts = [(sy * h, z_axis + sz * h) for sy in (-1, 1) for sz in (-1, 1)]
        cutters += [xcyl(motor.screw.hole, x0 - 1, x0 + dim.RAIL_END + 1, p, 16) for p in pts]
    rail_body = Body(subtract(rail, cutters), x_to(axis))

    # The carriage, centred on x = 0 in its own frame and placed at the home position.
    carriage = cbox((cx, cy, cz), (0, 0, z_axis))
    cut = [xcyl(dim.LM8UU.outer + 2 * dim.PRESS, -cx, cx, p) for p in rods]
    cut += screw_holes(
        dim.M3, [(sx * 12, sy * 8) for sx in (-1, 1) for sy in (-1, 1)], z_top - 6, z_top
    )
    if actuated:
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
    carriage_body = Body(
        subtract(carriage, cut), x_to(axis) @ translation(home * ctx.mm, 0, 0), "out"
    )

    part = Part([rail_body, carriage_body])
    if actuated:  # the motor outside the input end block, shaft along x into the screw
        centre = translation(
            x0 - motor.length / 2, 0, z_axis + (motor.shaft_offset if motor.round else 0)
        )
        size = (motor.length, motor.body, motor.body)
        part.bought.append(Bought(motor.name, motor.mass, size, rail_body.placement @ centre))
    rail_mm = round(x1 - x0)
    part.add(f"{dim.ROD:g} mm smooth rod, {rail_mm} mm", 2)
    part.add(dim.LM8UU.name, 2)
    part.add(f"{dim.M3.name}x10 screw + nut", 4 + 4)  # base plate, carriage top
    if actuated:
        part.add(f"T8 lead screw, {round(x1 - x0 - COUPLER_ROOM)} mm")
        part.add("T8 brass lead nut")
        part.add(dim.B608.name)
        part.add(dim.COUPLER)
        part.add(f"{dim.M3.name}x16 screw + nut", 4)  # lead nut
    drive_hardware(part, motor, spec.flag, linear=True)
    return part
