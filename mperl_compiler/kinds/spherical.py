"""``Spherical()``: a ball joint, ``R_z(yaw)·R_y(pitch)·R_x(roll)``."""

from .base import PI, ComponentKind, Dynamic, rot


class Spherical(ComponentKind):
    name = "Spherical"
    colour = "#7b4fb5"  # its printed parts in the 3-D page
    dynamics = {a: Dynamic(-PI, PI, "rad") for a in ("yaw", "pitch", "roll")}
    transmits = "position"
    balls = (("yaw", "pitch", "roll"),)
    ball_socket = True
    summary = "ball joint"
    order = 140

    def ops(self, p):
        return [rot("z", p["yaw"]), rot("y", p["pitch"]), rot("x", p["roll"])]

    def part(self, spec, ctx):
        # The geometry (manifold3d) is imported only when a part is printed.
        from ..backends.parts.spherical import spherical_part

        return spherical_part(spec, ctx)
