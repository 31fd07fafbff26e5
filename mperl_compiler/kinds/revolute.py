"""``Revolute(AXIS in (lo, hi), FLAG)``: a hinge about z (yaw), y (pitch) or x (roll)."""

from .base import ANGLE_AXIS, PI, ComponentKind, Dynamic, rot


class Revolute(ComponentKind):
    name = "Revolute"
    colour = "#3b73c4"  # its printed parts in the 3-D page
    axis_choice = {a: Dynamic(-PI, PI, "rad") for a in ("yaw", "pitch", "roll")}
    transmits = "position+axis"
    summary = "hinge about one axis"
    order = 120
    stacking = "hinge"

    def ops(self, p):
        (angle,) = [a for a in self.axis_choice if a in p]
        return [rot(ANGLE_AXIS[angle], p[angle])]

    def part(self, spec, ctx):
        # The geometry (manifold3d) is imported only when a part is printed.
        from ..backends.parts.revolute import revolute_part

        return revolute_part(spec, ctx)
