"""``Parallelogram(length=L)``: twin rods that translate without turning (a delta's forearm).

State ``R_z(yaw)·R_y(pitch)·T(L,0,0)·R_y(-pitch)·R_z(-yaw)``.
"""

from .base import PI, ComponentKind, Dynamic, Static, rot, trans


class Parallelogram(ComponentKind):
    name = "Parallelogram"
    colour = "#d9b526"  # its printed parts in the 3-D page
    statics = {"length": Static(1.0, "m", positive=True)}
    dynamics = {a: Dynamic(-PI, PI, "rad") for a in ("yaw", "pitch")}
    transmits = "generic"
    summary = "twin-rod forearm that keeps orientation"
    twin_rods = True
    order = 160

    def ops(self, p):
        return [
            rot("z", p["yaw"]),
            rot("y", p["pitch"]),
            trans("x", p["length"]),
            rot("y", p["pitch"], coeff=-1.0),
            rot("z", p["yaw"], coeff=-1.0),
        ]

    def part(self, spec, ctx):
        # The geometry (manifold3d) is imported only when a part is printed.
        from ..backends.parts.parallelogram import parallelogram_part

        return parallelogram_part(spec, ctx)
