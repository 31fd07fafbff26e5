"""Link: a bracket, the hull of a mounting block on the input frame and one on the output.

A Link with no offset and no rotation is only a name for a frame: it has no part.  A
rotation alone still needs an adapter, and gets one (the two blocks' hull).
"""

from __future__ import annotations

import numpy as np
from manifold3d import Manifold

from . import dimensions as dim
from .base import Body, Part, PartContext, PartSpec, to_mm
from .shapes import cbox, rotation, screw_holes, subtract, translation

BLOCK = 20.0  # side of each mounting block; as thick as a beam


def link_pose(statics: dict[str, float]) -> np.ndarray:
    """``T(x,y,z)·R_z(yaw)·R_y(pitch)·R_x(roll)`` in metres."""
    g = statics.get
    return (
        translation(g("x", 0.0), g("y", 0.0), g("z", 0.0))
        @ rotation("z", g("yaw", 0.0))
        @ rotation("y", g("pitch", 0.0))
        @ rotation("x", g("roll", 0.0))
    )


def _block() -> tuple[Manifold, list[Manifold]]:
    h = dim.BEAM_HEIGHT
    holes = screw_holes(
        dim.M3, [(sx * 6, sy * 6) for sx in (-1, 1) for sy in (-1, 1)], -h / 2, h / 2
    )
    return cbox((BLOCK, BLOCK, h)), holes


def _transform(solid: Manifold, pose: np.ndarray) -> Manifold:
    return solid.transform(pose[:3, :])


def _end_poses(spec: PartSpec, mm: float) -> tuple[np.ndarray, np.ndarray]:
    """The two blocks' poses in the input frame (mm), each end moved by ``spec.ends``."""
    poses = [np.eye(4), to_mm(link_pose(spec.statics), mm)]
    for pose, offset in zip(poses, spec.ends):
        pose[:3, 3] += offset
    return poses[0], poses[1]


def end_block(spec: PartSpec, mm: float, which: int, offset) -> Manifold:
    """The block at the input (0) or output (1) end, moved by ``offset`` (mm, input frame),
    in the input frame: what the stacking lifts clear of a hinge's other links."""
    pose = [np.eye(4), to_mm(link_pose(spec.statics), mm)][which]
    pose[:3, 3] += offset
    return _transform(_block()[0], pose)


def link_part(spec: PartSpec, ctx: PartContext) -> Part | None:
    if all(abs(spec.statics.get(k, 0.0)) < 1e-12 for k in ("x", "y", "z", "roll", "pitch", "yaw")):
        return None
    start, out = _end_poses(spec, ctx.mm)
    block, holes = _block()
    hull = Manifold.batch_hull([_transform(block, start), _transform(block, out)])
    solid = subtract(
        hull, [*[_transform(c, start) for c in holes], *[_transform(c, out) for c in holes]]
    )
    # Print on whichever block's bottom face gives the larger footprint on the bed.
    if _footprint(solid) >= _footprint(_transform(solid, np.linalg.inv(out))):
        part = Part([Body(solid)])
    else:
        inv = np.linalg.inv(out)
        part = Part([Body(_transform(solid, inv), out)])
    part.add(f"{dim.M3.name}x16 screw + nut", 8)
    return part


def _footprint(solid: Manifold) -> float:
    """Area of the solid's triangles lying on its lowest plane (what touches the bed)."""
    mesh = solid.to_mesh()
    v = np.asarray(mesh.vert_properties)[:, :3]
    t = np.asarray(mesh.tri_verts)
    z = v[t][:, :, 2]
    low = np.all(np.abs(z - v[:, 2].min()) < 1e-3, axis=1)
    a = v[t[low]]
    return float(0.5 * np.linalg.norm(np.cross(a[:, 1] - a[:, 0], a[:, 2] - a[:, 0]), axis=1).sum())
