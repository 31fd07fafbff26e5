"""Render an assembly STL to a PNG (matplotlib, no display needed).

    python docs/render_assembly.py build/dual_scara_assembly.stl docs/dual_scara.png

Reads the binary STL with numpy (the format ``backends/meshes.py`` writes), shades each
triangle by its normal against a fixed light, and draws them with ``Poly3DCollection``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def read_stl(path: Path) -> np.ndarray:
    """The triangles of a binary STL as an (m, 3, 3) array (mm)."""
    data = path.read_bytes()
    count = int(np.frombuffer(data, dtype="<u4", count=1, offset=80)[0])
    record = np.dtype([("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attr", "<u2")])
    if len(data) != 84 + count * record.itemsize:
        raise ValueError(f"{path}: not a binary STL (size does not match {count} triangles)")
    return np.frombuffer(data, dtype=record, count=count, offset=84)["vertices"].astype(float)


def subdivide(tris: np.ndarray, max_triangles: int, rounds: int = 4) -> np.ndarray:
    """Split long triangles in four until no edge is longer than a 40th of the scene.

    matplotlib paints polygons back to front by their mean depth, so one long sliver across
    a plate gets drawn over the parts standing on it; short triangles sort correctly.
    """
    pts = tris.reshape(-1, 3)
    longest = np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)) / 40 or 1.0
    for _ in range(rounds):
        edges = np.linalg.norm(tris - np.roll(tris, 1, axis=1), axis=2).max(axis=1)
        long = edges > longest
        if not long.any() or len(tris) + 3 * long.sum() > max_triangles:
            break
        a, b, c = (tris[long, i] for i in range(3))
        ab, bc, ca = (a + b) / 2, (b + c) / 2, (c + a) / 2
        tris = np.concatenate([tris[~long], np.stack([a, ab, ca], 1), np.stack([ab, b, bc], 1),
                               np.stack([ca, bc, c], 1), np.stack([ab, bc, ca], 1)])
    if len(tris) > max_triangles:  # keep big assemblies quick to draw
        tris = tris[np.linspace(0, len(tris) - 1, max_triangles).astype(int)]
    return tris


def render(tris: np.ndarray, out: Path, elev: float = 28.0, azim: float = -60.0,
           size: tuple[float, float] = (8.0, 6.0), dpi: int = 150,
           max_triangles: int = 120_000) -> None:
    """Draw ``tris`` shaded in a 3-D axes and save it to ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    tris = subdivide(tris, max_triangles)
    normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    lengths = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.divide(normals, lengths, out=np.zeros_like(normals), where=lengths > 0)
    light = np.array([0.3, -0.6, 0.75])
    lambert = normals @ (light / np.linalg.norm(light))
    shade = 0.25 + 0.6 * np.clip(lambert, 0.0, 1.0) + 0.15 * np.clip(-lambert, 0.0, 1.0)
    base = np.array([0.95, 0.62, 0.25])  # PLA orange
    colours = np.clip(shade[:, None] * base, 0, 1)

    fig = plt.figure(figsize=size)
    ax = fig.add_subplot(projection="3d")
    # Edges in the face colour close the hairline gaps between neighbouring triangles.
    ax.add_collection3d(Poly3DCollection(tris, facecolors=colours, edgecolors=colours,
                                         linewidths=0.2))
    lo, hi = tris.reshape(-1, 3).min(axis=0), tris.reshape(-1, 3).max(axis=0)
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2 or 1.0
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
        setter(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=elev, azim=azim)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    fig.tight_layout()
    fig.savefig(out, dpi=dpi)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("stl", type=Path, help="an assembly STL written by mperlc")
    parser.add_argument("png", type=Path, help="the picture to write")
    parser.add_argument("--elev", type=float, default=28.0, help="view elevation (degrees)")
    parser.add_argument("--azim", type=float, default=-60.0, help="view azimuth (degrees)")
    args = parser.parse_args(argv)
    try:
        tris = read_stl(args.stl)
    except (OSError, ValueError) as exc:
        print(f"render_assembly: {exc}", file=sys.stderr)
        return 1
    render(tris, args.png, args.elev, args.azim)
    return 0


if __name__ == "__main__":
    sys.exit(main())
