"""``Helical(lead=L, yaw in (lo, hi), FLAG)``: a screw joint about z.

One variable, two motions: a turn by ``yaw`` about z and a slide along z by
``lead · yaw / 2π`` (``R_z(yaw)·T(0, 0, lead·yaw/2π)``; the two commute).  A positive lead is
a right-handed thread (turning by the right-hand rule about z advances along +z), a negative
one left-handed.  The lead is a static that scales the slide's coefficient (``Op.scale``),
so the runtime frame data is ``[0, 2, yaw, 1, 0]`` and ``[1, 2, yaw, lead/2π, 0]``.

The angle does not wrap round: a turn more is a lead further.  Drive train: a rotary stepper
turns it, a rotary encoder reads it (the hardware table's stock ones).  Printed part: a
threaded nut on a stand fixed to the input frame and a screw riding on the output frame, the
thread's pitch the lead (at the print scale); actuated, the motor stands under the nut and
turns the screw through a sliding key.  See docs/design/kinds.md.
"""

from __future__ import annotations

import math

from ..diagnostics import SourceError
from .base import PI, ComponentKind, Dynamic, Static, rot, trans

SCREW = 10.0  # mm, the thread's outer diameter
NUT_HEIGHT = 12.0  # mm, along the axis
NUT_SIDE = 22.0  # mm, the nut block's square section
COLLAR = 4.0  # mm, the screw's top flange (where the next part bolts on)
MIN_PITCH = 1.0  # mm: a finer printed thread does not print (a note says so)


class Helical(ComponentKind):
    name = "Helical"
    colour = "#3b9bc4"  # its printed parts in the 3-D page
    statics = {"lead": Static(0.008, "m")}  # a T8 screw, for tests; ``configure`` wants it given
    dynamics = {"yaw": Dynamic(-2 * PI, 2 * PI, "rad", periodic=False)}
    transmits = "generic"
    summary = "screw joint: turns about z and advances by lead per turn"
    order = 190

    def ops(self, p):
        return [
            rot("z", p["yaw"]),
            trans("z", p["yaw"], coeff=1.0 / (2 * math.pi), scale=p["lead"]),
        ]

    def configure(self, name, args, span):
        leads = [a for a in args if a.name == "lead"]
        example = f"{self.name}(lead=0.008, yaw in (-6.28, 6.28))"
        if not leads:
            raise SourceError(
                f"{self.name} {name} needs its lead (metres it advances per turn): {example}",
                span,
            )
        lead = leads[0]
        if lead.form != "value":  # ``?`` or bounds: a lead to synthesise scales an op
            raise SourceError(
                f"{name}.lead must be a number (a lead cannot be synthesised): {example}",
                lead.span,
            )
        if isinstance(lead.value, (int, float)) and lead.value == 0:
            raise SourceError(
                f"{name}.lead must not be zero (a screw of lead 0 is a Revolute)",
                lead.value_span or lead.span,
            )
        return super().configure(name, args, span)

    def part(self, spec, ctx):
        return _helical_part(spec, ctx)


def _thread(lead_mm: float, z0: float, z1: float, diameter: float, grow: float = 0.0):
    """A single-start round thread along z from ``z0`` to ``z1`` (mm): a circle off the axis
    by the thread's depth, its offset pointing at angle ``2π·z/lead`` at height ``z`` (one
    turn per lead, counterclockwise upwards for a positive lead), the same helix wherever it
    is cut: a screw and a nut made by it mesh.  ``grow`` widens the profile (a nut's bore)."""
    from manifold3d import CrossSection, Manifold

    from ..backends.parts import dimensions as dim

    depth = min(0.3 * abs(lead_mm), 1.2)
    profile = CrossSection.circle(diameter / 2 - depth / 2 + grow, dim.SEGMENTS)
    profile = profile.translate((depth / 2, 0.0))
    height = z1 - z0
    turns = height / abs(lead_mm)
    twist = 360.0 * height / lead_mm  # signed: a left-handed lead twists the other way
    helix = Manifold.extrude(profile, height, max(1, math.ceil(turns * 24)), twist)
    # extruded from 0, its phase is 2π(z - z0)/lead: turned back to 2π·z/lead
    return helix.translate((0, 0, z0)).rotate((0, 0, 360.0 * z0 / lead_mm))


def _helical_part(spec, ctx):
    """The nut (input frame): a threaded block on a sleeve that the screw's lower end runs
    in, standing on a flange, or on a motor cup when actuated (the motor turns the screw
    through a sliding key: the screw both turns and advances); and the screw (output frame):
    a thread below a collar whose top face sits just under the next part, long enough to
    fill the nut over the whole travel."""
    from ..backends.parts import dimensions as dim
    from ..backends.parts.base import Body, Bought, Part, local_out, motor_box, to_mm
    from ..backends.parts.housings import drive_hardware, flange, joint_top, motor_housing
    from ..backends.parts.shapes import box, screw_holes, subtract, union, zcyl

    lead = spec.statics["lead"]
    lead_mm = lead * ctx.mm
    default = Helical.dynamics["yaw"]
    lo, hi = spec.bounds.get("yaw", (default.lo, default.hi))
    ends = sorted((lead * lo / (2 * math.pi), lead * hi / (2 * math.pi)))
    t_lo, travel = ends[0] * ctx.mm, (ends[1] - ends[0]) * ctx.mm
    collar_top = joint_top()  # in the output frame, as a housing's top under a beam
    gap = COLLAR + dim.CLEARANCE + 1.0  # the collar at its lowest stays clear of the nut
    nut_top = t_lo + collar_top - gap  # in the input frame
    z0 = nut_top - NUT_HEIGHT
    length = travel + gap + NUT_HEIGHT + 2.0  # thread below the collar
    z_low = t_lo + collar_top - COLLAR - length - 2.0  # under the screw's lowest reach

    half = NUT_SIDE / 2
    sleeve = subtract(zcyl(NUT_SIDE, z_low, z0 + 0.5), [zcyl(SCREW + 2, z_low, z0 + 1)])
    if spec.flag == "actuated":
        stand = motor_housing(ctx.motor, z_low)
    else:
        plate, plate_holes = flange(z_low - dim.FLANGE_THICK)
        stand = subtract(plate, plate_holes)
    block = box(-half, half, -half, half, z0, nut_top)
    bore = _thread(lead_mm, z0 - 1, nut_top + 1, SCREW, grow=dim.CLEARANCE)
    nut = Body(subtract(union([block, sleeve, stand]), [bore]))

    collar = zcyl(SCREW + 12, collar_top - COLLAR, collar_top)
    thread = _thread(lead_mm, collar_top - COLLAR - length, collar_top - COLLAR + 0.5, SCREW)
    holes = screw_holes(
        dim.M3, [(sx * (SCREW / 2 + 3.5), 0) for sx in (-1, 1)], collar_top - COLLAR, collar_top
    )
    # In the input frame a turn θ and a rise lead·θ/2π leave its helix where it was: it
    # meshes with the nut at every angle.
    screw = Body(subtract(union([thread, collar]), holes), to_mm(local_out(spec), ctx.mm), "out")
    part = Part([nut, screw])
    if abs(lead_mm) < MIN_PITCH:
        part.notes.append(
            f"{spec.name}: its thread's pitch is {abs(lead_mm):.2f} mm at scale {ctx.scale:g},"
            f" finer than {MIN_PITCH:g} mm prints; raise the scale or buy a lead screw and nut"
        )
    if spec.flag == "actuated":
        size, centre = motor_box(ctx.motor, z_low)
        part.bought.append(Bought(ctx.motor.name, ctx.motor.mass, size, centre))
    part.add(f"{dim.M3.name}x12 screw + nut", 4 + 2)  # the flange, the collar
    drive_hardware(part, ctx.motor, spec.flag)
    return part
