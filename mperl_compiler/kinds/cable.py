"""``Cable(length in (lo, hi), FLAG)``: a winch-driven cable, as ``S -> P(x) -> S``.

Only the length is driven; the six angles at its two ends are passive.
"""

from .base import PI, ComponentKind, Dynamic, rot, trans

_ANGLES = ("yaw", "pitch", "roll")


class Cable(ComponentKind):
    name = "Cable"
    colour = "#b03a3a"  # its printed parts in the 3-D page
    dynamics = {
        "length": Dynamic(0.0, 1.0, "m"),
        **{f"{a}{end}": Dynamic(-PI, PI, "rad") for end in (0, 1) for a in _ANGLES},
    }
    flag_targets = ("length",)
    transmits = "generic"
    balls = tuple(tuple(f"{a}{end}" for a in _ANGLES) for end in (0, 1))
    summary = "cable wound on a motorised spool"
    order = 170
    actuator = "spool"  # a stepper winds it on a drum
    pulls_only = True
    printed_span = False  # a bought line joins its two ends

    def ops(self, p):
        def sphere(end: int):
            return [rot("z", p[f"yaw{end}"]), rot("y", p[f"pitch{end}"]), rot("x", p[f"roll{end}"])]

        return [*sphere(0), trans("x", p["length"]), *sphere(1)]

    def part(self, spec, ctx):
        # The geometry (manifold3d) is imported only when a part is printed.
        from ..backends.parts.cable import cable_part

        return cable_part(spec, ctx)
