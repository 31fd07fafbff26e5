"""Joint housings shared by Revolute, Prismatic and Cable: a stepper cup or a bearing pin.

Every housing is modelled with its joint axis along +z through the origin and its top face
at ``z_top``; the body hangs below, ending in a square flange whose M3 holes sit on
:data:`~.dimensions.MOUNT_HOLES` so any housing bolts to any base plate.
"""

from __future__ import annotations

from manifold3d import Manifold

from . import dimensions as dim
from .shapes import box, cbox, screw_holes, subtract, union, zcyl


def flange(z_bottom: float) -> tuple[Manifold, list[Manifold]]:
    """The square mounting flange on ``z_bottom`` and its four holes."""
    half = dim.MOUNT_HOLES / 2
    pts = [(sx * half, sy * half) for sx in (-1, 1) for sy in (-1, 1)]
    plate = cbox(
        (dim.FLANGE, dim.FLANGE, dim.FLANGE_THICK), (0, 0, z_bottom + dim.FLANGE_THICK / 2)
    )
    return plate, screw_holes(dim.M3, pts, z_bottom, z_bottom + dim.FLANGE_THICK)


def motor_housing(motor: dim.Motor, z_top: float, flange_plate: bool = True) -> Manifold:
    """A cup the stepper slides into from below, shaft up through the top plate at the
    origin; screws through the plate into the motor's ears (or face holes).
    ``flange_plate``: the square flange that bolts it to a base plate (a housing that
    rides on a link has none: slimmer, out of the way of what turns past it)."""
    clear, wall = dim.CLEARANCE, 2 * dim.WALL
    z_bottom = z_top - dim.PLATE - motor.length
    z_cavity = z_top - dim.PLATE
    if motor.round:
        cy = -motor.shaft_offset  # body centre: the shaft sits off-centre on +y
        ear = motor.hole_spacing / 2
        outer = union(
            [
                zcyl(motor.body + 2 * (clear + wall), z_bottom, z_top, (0, cy)),
                box(-ear - 6, ear + 6, cy - 5, cy + 5, z_bottom, z_top),
                box(
                    -motor.tab / 2 - wall,
                    motor.tab / 2 + wall,
                    cy - motor.body / 2 - 6,
                    cy,
                    z_bottom,
                    z_top,
                ),
            ]
        )
        cavity = [
            zcyl(motor.body + 2 * clear, z_bottom - 1, z_cavity, (0, cy)),
            box(
                -ear - 3.5 - clear,
                ear + 3.5 + clear,
                cy - 3.5 - clear,
                cy + 3.5 + clear,
                z_bottom - 1,
                z_cavity,
            ),
            box(
                -motor.tab / 2 - clear,
                motor.tab / 2 + clear,
                cy - motor.body / 2 - 4,
                cy,
                z_bottom - 1,
                z_cavity,
            ),  # the wire box
        ]
        holes = screw_holes(motor.screw, [(-ear, cy), (ear, cy)], z_cavity, z_top)
    else:
        side = motor.body + 2 * (clear + wall)
        outer = cbox((side, side, z_top - z_bottom), (0, 0, (z_top + z_bottom) / 2))
        cavity = [
            cbox(
                (motor.body + 2 * clear,) * 2 + (motor.length + 1,),
                (0, 0, z_cavity - (motor.length + 1) / 2),
            )
        ]
        h = motor.hole_spacing / 2
        holes = screw_holes(
            motor.screw, [(sx * h, sy * h) for sx in (-1, 1) for sy in (-1, 1)], z_cavity, z_top
        )
    spigot = zcyl(motor.boss + 2 * clear + 1, z_cavity - 1, z_top + 1)
    if not flange_plate:
        return subtract(outer, [*cavity, *holes, spigot])
    plate, flange_holes = flange(z_bottom)
    return subtract(union([outer, plate]), [*cavity, *holes, spigot, *flange_holes])


def pin_housing(z_top: float, sensed: bool, flange_plate: bool = True) -> Manifold:
    """A passive pin joint: a 608 seated from the top, an M8 pin through it; a sensed joint
    adds a pocket underneath for a potentiometer turned by the pin's end (``flange_plate``:
    as for :func:`motor_housing`)."""
    b = dim.B608
    encoder = dim.POT_BODY[1] + 2 * dim.WALL if sensed else 0.0
    z_bottom = z_top - b.width - dim.PLATE - dim.FLANGE_THICK - encoder
    body = zcyl(b.outer + 6 * dim.WALL + 4, z_bottom, z_top)
    plate, flange_holes = flange(z_bottom) if flange_plate else (body, [])
    cutters = [
        zcyl(b.outer + 2 * dim.PRESS, z_top - b.width, z_top + 1),
        zcyl(dim.PIN + 2 + 2 * dim.CLEARANCE, z_bottom - 1, z_top),  # inner race clearance
        *flange_holes,
    ]
    if sensed:
        pot_d, pot_h = dim.POT_BODY
        cutters.append(zcyl(pot_d + 2 * dim.CLEARANCE, z_bottom - 1, z_bottom + pot_h))
        cutters.append(box(0, dim.FLANGE, -3, 3, z_bottom - 1, z_bottom + pot_h))  # wires out
    return subtract(union([body, plate]), cutters)


def joint_top() -> float:
    """Where a housing's top face sits: just under a beam centred on the joint plane."""
    return -(dim.BEAM_HEIGHT / 2 + dim.JOINT_GAP)


def drive_hardware(
    part, motor: dim.Motor, flag: str | None, count: int = 1, linear: bool = False
) -> None:
    """Add what drives or reads ``count`` joint variables to ``part``'s hardware."""
    if flag == "actuated":
        part.add(motor.name, count)
        part.add(motor.driver, count)
        part.add(f"{motor.screw.name}x10 screw + nut", count * (2 if motor.round else 4))
    elif flag == "sensed":
        part.add(dim.LINEAR_ENCODER if linear else dim.ENCODER, count)
