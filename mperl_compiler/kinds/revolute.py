"""``Revolute(AXIS in (lo, hi), FLAG)``: a hinge about z (yaw), y (pitch) or x (roll);
``Revolute(-pitch ...)`` about the negative axis, ``Revolute(axis=(ax, ay, az), angle in (lo,
hi), FLAG)`` about any direction of its input frame (an extension: docs/design/kinds.md)."""

from dataclasses import replace

from .base import ANGLE_AXIS, PI, ComponentKind, Dynamic, rot, turn_onto, turned


class Revolute(ComponentKind):
    name = "Revolute"
    colour = "#3b73c4"  # its printed parts in the 3-D page
    axis_choice = {a: Dynamic(-PI, PI, "rad") for a in ("yaw", "pitch", "roll")}
    free_axis = ("angle", Dynamic(-PI, PI, "rad"))
    motion = "rot"
    axis_index = {"yaw": 2, "pitch": 1, "roll": 0}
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

        if spec.axis_vector is None:
            return revolute_part(spec, ctx)
        # About any direction: the hinge modelled about z, then turned onto it.
        part = revolute_part(replace(spec, axis="yaw", axis_vector=None), ctx)
        return turned(part, turn_onto(2, spec.axis_vector))
