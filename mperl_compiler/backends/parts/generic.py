"""The fallback for a kind with no part of its own: a strut from input to output frame,
so a new component kind never breaks the build."""

from __future__ import annotations

from manifold3d import Manifold

from . import dimensions as dim
from .base import Body, Part, PartContext, PartSpec, local_out, to_mm
from .shapes import cbox


def generic_part(spec: PartSpec, ctx: PartContext) -> Part:
    out = to_mm(local_out(spec), ctx.mm)
    block = cbox((dim.BEAM_WIDTH,) * 2 + (dim.BEAM_HEIGHT,))
    far = block.translate(tuple(out[:3, 3]))
    return Part([Body(Manifold.batch_hull([block, far]))])
