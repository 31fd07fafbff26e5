"""``Prismatic(AXIS in (lo, hi), FLAG)``: a slider along x, y or z."""

from .base import ComponentKind, Dynamic, trans


class Prismatic(ComponentKind):
    name = "Prismatic"
    axis_choice = {a: Dynamic(0.0, 1.0, "m") for a in ("x", "y", "z")}
    transmits = "generic"
    summary = "slider along one axis"

    def ops(self, p):
        (axis,) = [a for a in self.axis_choice if a in p]
        return [trans(axis, p[axis])]
