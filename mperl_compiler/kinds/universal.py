"""``Universal()``: a cardan joint, ``R_z(yaw)·R_y(pitch)``."""

from .base import PI, ComponentKind, Dynamic, rot


class Universal(ComponentKind):
    name = "Universal"
    colour = "#9c4fa8"  # its printed parts in the 3-D page
    dynamics = {a: Dynamic(-PI, PI, "rad") for a in ("yaw", "pitch")}
    transmits = "generic"
    summary = "cardan (universal) joint"
    order = 150

    def ops(self, p):
        return [rot("z", p["yaw"]), rot("y", p["pitch"])]

    def part(self, spec, ctx):
        # The geometry (manifold3d) is imported only when a part is printed.
        from ..backends.parts.universal import universal_part

        return universal_part(spec, ctx)
