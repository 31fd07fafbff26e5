"""``Beam(length=L)``: a rigid bar, state ``T(L,0,0)``."""

from .base import ComponentKind, Static, trans


class Beam(ComponentKind):
    name = "Beam"
    colour = "#e07b39"  # its printed parts in the 3-D page
    statics = {"length": Static(1.0, "m", positive=True)}
    flaggable = False
    transmits = "pose"
    summary = "rigid bar along its x axis"
    order = 100
    stacking = "rigid"

    def ops(self, p):
        return [trans("x", p["length"])]

    def part(self, spec, ctx):
        # The geometry (manifold3d) is imported only when a part is printed.
        from ..backends.parts.beam import beam_part

        return beam_part(spec, ctx)
