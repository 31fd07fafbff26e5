"""Revolute: a stepper housing when actuated, a 608 pin joint when anchored or sensed, and
between two links nothing but the bolt through their bearings (the links stack on it).

The housing's axis is the joint axis (local z, y or x for yaw, pitch, roll); it sits on the
input side of the joint plane so the beam riding on the output turns clear of it.
"""

from __future__ import annotations

from . import dimensions as dim
from .base import Body, Bought, Part, PartContext, PartSpec, motor_box
from .housings import drive_hardware, joint_top, motor_housing, pin_housing
from .shapes import ANGLE_AXES, z_to


def revolute_part(spec: PartSpec, ctx: PartContext) -> Part:
    axis = ANGLE_AXES.get(spec.axis or "yaw", "z")
    if spec.flag is None and not spec.anchored and spec.before:
        # A plain hinge between links: the links' own 608s on one bolt through their stack
        # (``stack.py`` sizes the bolt); a bearing block here would sit in their way.
        part = Part([])
        part.add("M8 bolt + nyloc nut")
        return part
    # Only an anchored housing stands on a base plate and needs its flange; one that rides
    # on a link is only the cup (the flange would sweep through the links before it).
    plate = spec.anchored
    if spec.flag == "actuated":
        # Printed as modelled, flange down: the top plate bridges the motor cavity, which
        # prints cleaner than the wide flange overhanging if it were turned over.
        body = Body(motor_housing(ctx.motor, joint_top(), plate), z_to(axis))
    else:
        sensed = spec.flag == "sensed"
        body = Body(pin_housing(joint_top(), sensed=sensed, flange_plate=plate), z_to(axis))
    part = Part([body])
    if spec.flag == "actuated":
        size, centre = motor_box(ctx.motor, joint_top())
        part.bought.append(Bought(ctx.motor.name, ctx.motor.mass, size, body.placement @ centre))
    part.add(f"{dim.M3.name}x12 screw + nut", 4)  # flange
    if spec.flag != "actuated":
        part.add(dim.B608.name)
        part.add("M8x40 bolt + nyloc nut")
    drive_hardware(part, ctx.motor, spec.flag)
    return part
