"""``FlexBeam(length=L)``: a beam with an embedded load cell that reads its deflection.

State ``T(L,0,0)·D`` with ``D = R_z(bend_yaw)·R_y(bend_pitch)``: the tip turns by the sensed
bend angles (identity when unloaded).  The bend is set by the load, never by the solver.
"""

from .base import ComponentKind, Dynamic, Static, rot, trans


class FlexBeam(ComponentKind):
    name = "FlexBeam"
    colour = "#4f9c4a"  # its printed parts in the 3-D page
    statics = {"length": Static(1.0, "m", positive=True)}
    dynamics = {
        "bend_pitch": Dynamic(-0.5, 0.5, "rad", measured=True),
        "bend_yaw": Dynamic(-0.5, 0.5, "rad", measured=True),
    }
    flaggable = False
    transmits = "pose"
    summary = "beam with a deflection sensor (load cell)"
    order = 180

    def ops(self, p):
        return [trans("x", p["length"]), rot("z", p["bend_yaw"]), rot("y", p["bend_pitch"])]

    def part(self, spec, ctx):
        # The geometry (manifold3d) is imported only when a part is printed.
        from ..backends.parts.flexbeam import flexbeam_part

        return flexbeam_part(spec, ctx)
