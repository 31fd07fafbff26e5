"""``Prismatic(AXIS in (lo, hi), FLAG)``: a slider along x, y or z; ``Prismatic(-x ...)``
along the negative axis, ``Prismatic(axis=(ax, ay, az), distance in (lo, hi), FLAG)`` along
any direction of its input frame (an extension: docs/design/kinds.md)."""

from dataclasses import replace

from .base import ComponentKind, Dynamic, trans, turn_onto, turned


class Prismatic(ComponentKind):
    name = "Prismatic"
    colour = "#2e9c8f"  # its printed parts in the 3-D page
    axis_choice = {a: Dynamic(0.0, 1.0, "m") for a in ("x", "y", "z")}
    free_axis = ("distance", Dynamic(0.0, 1.0, "m"))
    motion = "trans"
    axis_index = {"x": 0, "y": 1, "z": 2}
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

        if spec.axis_vector is None:
            return prismatic_part(spec, ctx)
        # Along any direction: the rail modelled along x (its travel and home as x's), then
        # turned onto it.
        local = spec.axis if spec.axis is not None else "x"
        along_x = replace(
            spec,
            axis="x",
            axis_vector=None,
            dynamics={"x": spec.dynamics[local]} if local in spec.dynamics else {},
            bounds={"x": spec.bounds[local]} if local in spec.bounds else {},
        )
        return turned(prismatic_part(along_x, ctx), turn_onto(0, spec.axis_vector))
