"""Picture backend: ``<module>_singularities.png`` — the workspace and singularity map.

Drawn like the MPERL paper's Fig. 4: one dot per reachable map point, its area growing with
the distance to a singularity (the minimum singular value), so singular regions show as
places where the dots shrink away.  Points below the near-singular threshold are red,
unreachable points are small grey crosses, and points added by refinement have a dark edge.
Planar robots are drawn in their motion plane, spatial ones in 3D; axes in metres.

matplotlib is imported lazily (with the Agg backend, no display needed): only ``mperlc``
builds need it, never ``mperlc check`` or a generated controller.
"""

from __future__ import annotations

import io

import numpy as np

AXIS_NAMES = "xyz"
BIGGEST_DOT = 160.0  # points², for the best-conditioned point


def _plane_label(axis: np.ndarray) -> str:
    k = int(np.argmax(np.abs(axis)))
    if abs(axis[k]) > 1 - 1e-9:
        return f"{'-' if axis[k] < 0 else ''}{AXIS_NAMES[k]} (m)"
    return "(" + ", ".join(f"{v:.2f}" for v in axis) + ") (m)"


def render(smap: dict, title: str) -> bytes:
    """The map as PNG bytes."""
    # The figure and the Agg canvas directly: pyplot (its backend machinery, ~0.5 s of
    # imports) is not needed to draw one picture into bytes.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    points = np.asarray(smap["points"], dtype=float).reshape(-1, 3)
    msv = np.array([np.nan if v is None else v for v in smap["msv"]], dtype=float)
    threshold = float(smap["threshold"])
    reached = np.isfinite(msv)
    refined = np.arange(points.shape[0]) >= int(smap["cells"])
    near = reached & (msv < threshold)
    top = float(np.max(msv[reached])) if reached.any() else 1.0
    size = np.where(reached, 6.0 + BIGGEST_DOT * np.nan_to_num(msv) / (top or 1.0), 0.0)
    # A near-singular dot would be too small to see by its area alone: give it a floor.
    size = np.where(near, np.maximum(size, 18.0), size)
    planar = bool(smap.get("planar")) and len(smap.get("axes", [])) == 2

    fig = Figure(figsize=(7.5, 6.5), dpi=100)
    FigureCanvasAgg(fig)
    if planar:
        axes = np.asarray(smap["axes"], dtype=float)
        # Plane coordinates measured from the world origin along the plane's axes.
        uv = points @ axes.T
        ax = fig.add_subplot(1, 1, 1)
        coords = (uv[:, 0], uv[:, 1])
        ax.set_xlabel(_plane_label(axes[0]))
        ax.set_ylabel(_plane_label(axes[1]))
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, linewidth=0.3, alpha=0.5)
    else:
        ax = fig.add_subplot(1, 1, 1, projection="3d")
        coords = (points[:, 0], points[:, 1], points[:, 2])
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")

    def pick(mask):
        return [c[mask] for c in coords]

    outline = {"edgecolors": "black", "linewidths": 0.6}
    groups = [
        (reached & ~near & ~refined, {"c": "tab:blue", "label": "distance to singularity"}),
        (reached & ~near & refined, {"c": "tab:blue", **outline, "label": "refined"}),
        (near & ~refined, {"c": "tab:red", "label": f"near singular (msv < {threshold:.3g})"}),
        (near & refined, {"c": "tab:red", **outline, "label": "near singular, refined"}),
    ]
    for mask, style in groups:
        if mask.any():
            ax.scatter(*pick(mask), s=size[mask], alpha=0.75, **style)
    if (~reached).any():
        ax.scatter(*pick(~reached), s=10, marker="x", c="0.6", linewidths=0.7, label="unreachable")
    colliding = np.array([v is False for v in smap.get("collision_free", [])], dtype=bool)
    if colliding.any():  # analysis/collision.py: two printed parts touch there
        ax.scatter(
            *pick(colliding),
            s=size[colliding] + 40,
            marker="s",
            facecolors="none",
            edgecolors="black",
            linewidths=1.0,
            label="parts collide",
        )
    reached_count = int(reached.sum())
    ax.set_title(
        f"{title}: singularity map\n{int(smap['cells'])} cells + {int(smap['refined'])} refined,"
        f" {reached_count} reachable; dot area ∝ minimum singular value",
        fontsize=10,
    )
    ax.legend(loc="upper right", fontsize=8, markerscale=0.6, framealpha=0.8)
    buffer = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buffer, format="png")
    return buffer.getvalue()


def emit(analysis) -> dict[str, bytes]:
    """``<module>_singularities.png`` when the analysis carries a singularity map."""
    smap = analysis.singularity_map
    if smap is None:
        return {}
    module = analysis.program.module
    return {f"{module}_singularities.png": render(smap, module)}
