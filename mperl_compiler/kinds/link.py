"""``Link(x=, y=, z=, roll=, pitch=, yaw=)``: a fixed offset, ``T(x,y,z)·R_z·R_y·R_x``."""

from .base import ComponentKind, Static, rot, trans


class Link(ComponentKind):
    name = "Link"
    colour = "#e0a339"  # its printed parts in the 3-D page
    statics = {
        "x": Static(0.0, "m"),
        "y": Static(0.0, "m"),
        "z": Static(0.0, "m"),
        "roll": Static(0.0, "rad"),
        "pitch": Static(0.0, "rad"),
        "yaw": Static(0.0, "rad"),
    }
    flaggable = False
    transmits = "pose"
    summary = "fixed offset and rotation (a rigid bracket)"
    order = 110
    stacking = "rigid"
    reshapes_ends = True

    def ops(self, p):
        return [
            trans("x", p["x"]),
            trans("y", p["y"]),
            trans("z", p["z"]),
            rot("z", p["yaw"]),
            rot("y", p["pitch"]),
            rot("x", p["roll"]),
        ]

    def part(self, spec, ctx):
        # The geometry (manifold3d) is imported only when a part is printed.
        from ..backends.parts.link import link_part

        return link_part(spec, ctx)
