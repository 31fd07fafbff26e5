"""``geometry="part.stl"``: a user's own part, checked and used in place of the default.

The file is read in millimetres, in the component's input frame, at print size (it is not
scaled).  trimesh is imported only here, only when a custom part is used.
"""

from __future__ import annotations

import os

import numpy as np
from manifold3d import Manifold, Mesh

from ...diagnostics import SourceError
from .base import Body


def load_geometry(path: str, base_dir: str | None, component: str = "") -> Body:
    """Load ``path`` (relative to ``base_dir``) as a watertight solid; SourceError if not.
    Messages name ``component`` so the caller can attach its source position."""
    import trimesh

    who = f"{component}: " if component else ""
    full = path if os.path.isabs(path) or base_dir is None else os.path.join(base_dir, path)
    if not os.path.isfile(full):
        raise SourceError(f"{who}geometry file '{path}' not found (looked for {full})")
    try:
        mesh = trimesh.load(full, force="mesh")
    except Exception as exc:  # noqa: BLE001 -- trimesh raises many kinds on a bad file
        raise SourceError(f"{who}cannot read geometry file '{path}': {exc}") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise SourceError(f"{who}geometry file '{path}' holds no triangles")
    if not (mesh.is_watertight and mesh.is_volume and mesh.volume > 0):
        raise SourceError(
            f"{who}geometry file '{path}' is not a closed solid (watertight: {mesh.is_watertight},"
            f" volume: {mesh.volume:.3g} mm^3); a printable part must be one"
        )
    extent = float(np.max(mesh.extents))
    if extent < 1.0:  # nothing a printer can make: most likely a file drawn in metres
        raise SourceError(
            f"{who}geometry file '{path}' is only {extent:.3g} mm across; parts are read in"
            f" millimetres (a file drawn in metres is 1000 times too small)"
        )
    solid = Manifold(
        Mesh(
            vert_properties=np.asarray(mesh.vertices, dtype=np.float32),
            tri_verts=np.asarray(mesh.faces, dtype=np.uint32),
        )
    )
    if solid.is_empty():
        raise SourceError(f"{who}geometry file '{path}' is not a manifold ({solid.status()})")
    return Body(solid)
