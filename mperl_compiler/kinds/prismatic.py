"""``Prismatic(AXIS in (lo, hi), FLAG)``: a slider along x, y or z."""

from .base import ComponentKind, Dynamic, trans


class Prismatic(ComponentKind):
    name = "Prismatic"
    colour = "#2e9c8f"  # its printed parts in the 3-D page
    axis_choice = {a: Dynamic(0.0, 1.0, "m") for a in ("x", "y", "z")}
    transmits = "generic"
    summary = "slider along one axis"
    order = 130
    stacking = "slide"
    part_depends_on_home = True  # the rail spans its travel and home

    def ops(self, p):
        (axis,) = [a for a in self.axis_choice if a in p]
        return [trans(axis, p[axis])]

    def part(self, spec, ctx):
        # The geometry (manifold3d) is imported only when a part is printed.
        from ..backends.parts.prismatic import prismatic_part

        return prismatic_part(spec, ctx)
