"""``<module>_assembly.png``: the printed parts at home, seen along the robot's main hinge
axis and from the side, so the layers the stacking gives each link show as bands.

Each body is drawn as the outline (2D convex hull) of its vertices in the view, far bodies
first, one colour per part: cheap next to drawing every triangle. matplotlib is imported
only here, with the Agg canvas and no pyplot.
"""

from __future__ import annotations

import io

import numpy as np

_COLOURS = 20  # matplotlib's tab20


def _hull(points: np.ndarray) -> np.ndarray:
    """The 2D convex hull of ``points`` (manifold3d's, in C++), as one outline."""
    from manifold3d import CrossSection

    polygons = CrossSection.hull_points(np.asarray(points, dtype=float)).to_polygons()
    return np.asarray(polygons[0], dtype=float) if polygons else np.zeros((0, 2))


def view_axes(up: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors across ``up`` (the plan view's axes): the first along the robot's
    longest spread across ``up`` (the side view's horizontal, ``up`` its vertical)."""
    up = up / np.linalg.norm(up)
    seed = np.eye(3)[int(np.argmin(np.abs(up)))]
    u = np.cross(up, seed)
    u /= np.linalg.norm(u)
    v = np.cross(up, u)
    flat = np.stack([points @ u, points @ v], axis=1)
    flat -= flat.mean(axis=0)
    if len(flat) > 1:
        main = np.linalg.svd(flat, full_matrices=False)[2][0]
        u, v = main[0] * u + main[1] * v, -main[1] * u + main[0] * v
    return u, v


def _draw(ax, bodies, across: np.ndarray, down: np.ndarray, depth: np.ndarray, names) -> None:
    """One view: ``across``/``down`` the picture's axes, ``depth`` towards the viewer."""
    from matplotlib.collections import PolyCollection

    order = sorted(range(len(bodies)), key=lambda i: float(bodies[i][1] @ depth))
    outlines, colours = [], []
    for i in order:
        name, verts = bodies[i][0], bodies[i][2]
        outline = _hull(np.stack([verts @ across, verts @ down], axis=1))
        if len(outline) >= 3:
            outlines.append(outline)
            colours.append(ax.figure.colours(names.index(name) % _COLOURS))
    ax.add_collection(
        PolyCollection(outlines, facecolors=colours, edgecolors="black", linewidths=0.3, alpha=0.6)
    )
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, linewidth=0.3, alpha=0.4)


def render(placed, up: np.ndarray, title: str) -> bytes:
    """PNG bytes of ``placed`` ((part, index, manifold in world mm) as the mesh backend
    places them): a plan view along ``up`` and a side view across it."""
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    bodies = []
    for name, _, solid in placed:
        verts = np.asarray(solid.to_mesh().vert_properties, dtype=float)[:, :3]
        if len(verts):
            bodies.append((name, verts.mean(axis=0), verts))
    names = list(dict.fromkeys(b[0] for b in bodies))
    fig = Figure(figsize=(11, 5.5), dpi=90)
    FigureCanvasAgg(fig)
    fig.colours = colormaps["tab20"]
    up = np.asarray(up, dtype=float)
    u, v = view_axes(up, np.concatenate([b[2][:: max(1, len(b[2]) // 50)] for b in bodies]))
    plan, side = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    _draw(plan, bodies, u, v, up, names)
    _draw(side, bodies, u, up, -v, names)
    if len(names) <= 2 * _COLOURS:
        from matplotlib.patches import Patch

        handles = [Patch(color=fig.colours(k % _COLOURS), label=n) for k, n in enumerate(names)]
        side.legend(handles=handles, fontsize=6, loc="upper left", ncol=2, framealpha=0.7)
    plan.set_title("along the main hinge axis (mm)", fontsize=9)
    side.set_title("from the side: the layers along that axis (mm)", fontsize=9)
    fig.suptitle(f"{title}: printed parts at home ({len(names)} parts)", fontsize=10)
    buffer = io.BytesIO()
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.07, top=0.88, wspace=0.15)
    fig.savefig(buffer, format="png")
    return buffer.getvalue()


def main_axis(axes: list[np.ndarray]) -> np.ndarray:
    """The hinge axis most hinges share (up to sign), else world z."""
    if not axes:
        return np.array([0.0, 0.0, 1.0])
    counts = [sum(abs(float(a @ b)) > 1 - 1e-6 for b in axes) for a in axes]
    best = axes[int(np.argmax(counts))]
    return best if best @ np.ones(3) >= 0 else -best
