"""Cable: a winch (stepper + spool) behind a guide eyelet when actuated, a bare eyelet when
passive, a spool on a pin with an encoder when sensed; a tie-off eyelet at the far end.

The eyelet at the input origin is where the cable pivots: the kinematic model's first
spherical joint.  The far eyelet sits on the output frame.
"""

from __future__ import annotations

from manifold3d import Manifold

from ...kinds import kind_of
from . import dimensions as dim
from .base import Body, Bought, Part, PartContext, PartSpec, local_out, motor_box, to_mm
from .housings import drive_hardware, motor_housing, pin_housing
from .shapes import box, screw_holes, subtract, translation, union, xcyl, zcyl

SPOOL_X = -(dim.SPOOL_DIAMETER / 2 + dim.SPOOL_FLANGE + 12.0)  # spool axis behind the eyelet
RING = 10.0


def eyelet(z_bottom: float) -> Manifold:
    """A post from ``z_bottom`` up to a ring around the x axis at the origin."""
    post = union([box(-3, 3, -4, 4, z_bottom, 0), xcyl(RING, -3, 3)])
    return subtract(post, [xcyl(dim.EYELET_HOLE, -4, 4)])


def spool() -> Manifold:
    """The drum between two flanges, axis z, D-bore for a 5 mm shaft; prints flange-down."""
    d, w, f = dim.SPOOL_DIAMETER, dim.SPOOL_WIDTH, dim.SPOOL_FLANGE
    solid = union(
        [
            zcyl(d + 2 * f, 0, 2),
            zcyl(d, 0, w + 4),
            zcyl(d + 2 * f, w + 2, w + 4),
        ]
    )
    bore = zcyl(5.0 + 2 * dim.CLEARANCE, -1, w + 5) - box(1.5 + dim.CLEARANCE, 5, -5, 5, -2, w + 6)
    tie = xcyl(2.0, 0, d / 2 + 1, (0, w / 2 + 2))  # the cable's end is knotted through this
    return subtract(solid, [bore, tie])


def cable_part(spec: PartSpec, ctx: PartContext) -> Part:
    spool_bottom = -(dim.SPOOL_WIDTH / 2 + 2)  # centre the drum on the eyelet's height
    z_housing = spool_bottom - dim.JOINT_GAP
    bodies: list[Body] = []
    if spec.flag in ("actuated", "sensed"):
        if spec.flag == "actuated":
            housing = motor_housing(ctx.motor, z_housing)
        else:
            housing = pin_housing(z_housing, sensed=True)
        housing = housing.translate((SPOOL_X, 0, 0))
        if spec.flag == "actuated":
            size, centre = motor_box(ctx.motor, z_housing)
            bought = Bought(
                ctx.motor.name, ctx.motor.mass, size, translation(SPOOL_X, 0, 0) @ centre
            )
        z_bottom = housing.bounding_box()[2]
        anchor = union(
            [
                housing,
                eyelet(z_bottom),
                box(SPOOL_X, 0, -4, 4, z_bottom, z_bottom + dim.FLANGE_THICK),
            ]
        )
        bodies.append(Body(anchor))
        bodies.append(Body(spool(), translation(SPOOL_X, 0, spool_bottom)))
    else:
        z_bottom = -RING / 2 - 8.0
        base = box(-12, 6, -12, 12, z_bottom, z_bottom + dim.FLANGE_THICK)
        holes = screw_holes(dim.M3, [(-8, -8), (-8, 8)], z_bottom, z_bottom + dim.FLANGE_THICK)
        bodies.append(Body(subtract(union([base, eyelet(z_bottom)]), holes)))
    # The far end: an eyelet tab on the output frame.
    tab_bottom = -RING / 2 - 3.0
    tab = subtract(
        union([eyelet(tab_bottom), box(-10, 3, -8, 8, tab_bottom, tab_bottom + 3)]),
        screw_holes(dim.M3, [(-6, 0)], tab_bottom, tab_bottom + 3),
    )
    bodies.append(Body(tab, to_mm(local_out(spec), ctx.mm), "out"))

    part = Part(bodies, bought=[bought] if spec.flag == "actuated" else [])
    reach = kind_of(spec.kind).dynamics["length"]  # type: ignore[union-attr]
    _, hi = spec.bounds.get("length", (reach.lo, reach.hi))
    part.add(f"{dim.CABLE}, {round(hi * ctx.mm + 200)} mm")  # reach plus winding and knots
    part.add(f"{dim.M3.name}x12 screw + nut", 5 if spec.flag else 3)  # flange/base + tab
    if spec.flag == "sensed":
        part.add(dim.B608.name)
        part.add("M8x40 bolt + nyloc nut")
        part.add("torsion spring (keeps the line taut)")
    drive_hardware(part, ctx.motor, spec.flag)
    return part
