"""FlexBeam: a square bar with two bar-load-cell pockets at right angles (one reads the
pitch bend, one the yaw bend) and a wire channel from each pocket to the input end."""

from __future__ import annotations

import numpy as np

from . import dimensions as dim
from .base import Body, Part, PartContext, PartSpec, local_out
from .shapes import box, screw_holes, subtract, xcyl, ycyl

END = 8.0  # solid material beyond each end of a pocket


def flexbeam_part(spec: PartSpec, ctx: PartContext) -> Part:
    length = spec.statics.get("length")
    if length is None:
        length = float(np.linalg.norm(local_out(spec)[:3, 3]))
    L = length * ctx.mm
    h = dim.FLEX_SECTION / 2
    cl, cw, ch = dim.LOAD_CELL
    c = dim.CLEARANCE
    pocket = min(cl + 2 * c, max(L - 2 * END, 1.0))
    x0 = (L - pocket) / 2
    off = -h / 2 + 1.0  # each pocket's centre line, away from the other pocket
    depth = ch + 2 * c
    cutters = [
        # Top pocket (pitch): opens on +z, centred at y = off.
        box(x0, x0 + pocket, off - cw / 2 - c, off + cw / 2 + c, h - depth, h + 1),
        # Side pocket (yaw): opens on +y, centred at z = off.
        box(x0, x0 + pocket, h - depth, h + 1, off - cw / 2 - c, off + cw / 2 + c),
        # Wire channels from each pocket's floor out through the input end face.
        xcyl(dim.WIRE_CHANNEL, -1, x0 + 5, (off, h - depth / 2)),
        xcyl(dim.WIRE_CHANNEL, -1, x0 + 5, (h - depth / 2, off)),
    ]
    # A TAL220 has two holes at each end, 5 and 15 mm in: the top cell uses the outer ones
    # and the side cell the inner ones, so the screws of the two cells never cross.
    for x in (x0 + 5, x0 + pocket - 5):
        cutters += screw_holes(dim.M4, [(x, off)], -h, h)
    for x in (x0 + 15, x0 + pocket - 15):
        cutters.append(ycyl(dim.M4.hole, -h - 1, h + 1, (x, off)))
    # M3 holes at both ends to bolt on whatever comes before and after.
    ends = [(x, sy * (h - 6)) for x in (5.0, L - 5.0) for sy in (-1, 1)]
    cutters += screw_holes(dim.M3, ends, -h, h)
    part = Part([Body(subtract(box(0, L, -h, h, -h, h), cutters))])
    part.add(dim.LOAD_CELL_NAME, 2)
    part.add(f"{dim.M4.name}x20 screw", 8)
    part.add(f"{dim.M3.name}x45 screw + nut", 4)
    if pocket < cl:
        part.notes.append(
            f"{spec.name}: {L:.0f} mm long at scale {ctx.scale:g}, too short for the"
            f" {cl:.0f} mm load cell; raise the scale or use a shorter cell"
        )
    return part
