"""``<module>_assembly.png``: the printed parts at home, seen along the robot's main hinge
axis and from the side, so the layers the stacking gives each link show as bands.

Each body is drawn as the outline (2D convex hull) of its vertices in the view, far bodies
first, one colour per part: cheap next to drawing every triangle. Drawn with Pillow, as the
map picture is (no plotting library to import for two views of polygons).
"""

from __future__ import annotations

import io

import numpy as np

# matplotlib's "tab20" colours, one per part (cycled past twenty)
_PALETTE = (
    (31, 119, 180), (174, 199, 232), (255, 127, 14), (255, 187, 120), (44, 160, 44),
    (152, 223, 138), (214, 39, 40), (255, 152, 150), (148, 103, 189), (197, 176, 213),
    (140, 86, 75), (196, 156, 148), (227, 119, 194), (247, 182, 210), (127, 127, 127),
    (199, 199, 199), (188, 189, 34), (219, 219, 141), (23, 190, 207), (158, 218, 229),
)  # fmt: skip
_COLOURS = len(_PALETTE)
WIDTH, HEIGHT = 990, 495
_PANELS = ((60, 60, 480, 470), (555, 60, 975, 470))  # left, top, right, bottom (pixels)
_OPACITY = 153  # 0.6 of 255: parts behind show through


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


def _outlines(bodies, across: np.ndarray, down: np.ndarray, depth: np.ndarray, names):
    """(outline in view mm, colour) of every body, far ones first."""
    order = sorted(range(len(bodies)), key=lambda i: float(bodies[i][1] @ depth))
    drawn = []
    for i in order:
        name, verts = bodies[i][0], bodies[i][2]
        outline = _hull(np.stack([verts @ across, verts @ down], axis=1))
        if len(outline) >= 3:
            drawn.append((outline, _PALETTE[names.index(name) % _COLOURS]))
    return drawn


def _draw_view(image, panel, drawn, caption: str, font) -> None:
    """One view in ``panel``: equal scale on both axes, up is up, a frame and its caption."""
    from PIL import Image, ImageDraw

    left, top, right, bottom = panel
    points = np.concatenate([o for o, _ in drawn]) if drawn else np.zeros((1, 2))
    lo, hi = points.min(axis=0), points.max(axis=0)
    scale = 0.92 * min(
        (right - left) / max(hi[0] - lo[0], 1e-9), (bottom - top) / max(hi[1] - lo[1], 1e-9)
    )
    centre = (lo + hi) / 2
    middle = np.array([(left + right) / 2, (top + bottom) / 2])
    for outline, colour in drawn:
        xy = (outline - centre) * scale * np.array([1.0, -1.0]) + middle
        layer = Image.new("RGBA", image.size, (0, 0, 0, 0))
        ImageDraw.Draw(layer).polygon(
            [tuple(p) for p in xy], fill=(*colour, _OPACITY), outline=(0, 0, 0, 255)
        )
        image.alpha_composite(layer)
    draw = ImageDraw.Draw(image)
    draw.rectangle(panel, outline=(0, 0, 0, 255))
    span = (right - left) / scale
    draw.text(
        ((left + right) / 2, top - 8),
        f"{caption} ({span:.0f} mm across)",
        fill="black",
        font=font,
        anchor="ms",
    )


def _legend(image, names: list[str], font) -> None:
    from PIL import ImageDraw

    draw = ImageDraw.Draw(image)
    for k, name in enumerate(names[: 2 * _COLOURS]):
        x, y = 562 + 140 * (k // 20), 66 + 13 * (k % 20)
        draw.rectangle((x, y, x + 9, y + 9), fill=(*_PALETTE[k % _COLOURS], 255))
        draw.text((x + 13, y - 1), name, fill="black", font=font)


def render(placed, up: np.ndarray, title: str) -> bytes:
    """PNG bytes of ``placed`` ((part, index, manifold in world mm) as the mesh backend
    places them): a plan view along ``up`` and a side view across it."""
    from PIL import Image, ImageDraw, ImageFont

    bodies = []
    for name, _, solid in placed:
        verts = np.asarray(solid.to_mesh().vert_properties, dtype=float)[:, :3]
        if len(verts):
            bodies.append((name, verts.mean(axis=0), verts))
    names = list(dict.fromkeys(b[0] for b in bodies))
    up = np.asarray(up, dtype=float)
    sample = [b[2][:: max(1, len(b[2]) // 50)] for b in bodies]
    u, v = view_axes(up, np.concatenate(sample) if sample else np.zeros((1, 3)))
    image = Image.new("RGBA", (WIDTH, HEIGHT), (255, 255, 255, 255))
    small, large = ImageFont.load_default(11), ImageFont.load_default(14)
    _draw_view(
        image, _PANELS[0], _outlines(bodies, u, v, up, names), "along the main hinge axis", small
    )
    side = "from the side: the layers along that axis"
    _draw_view(image, _PANELS[1], _outlines(bodies, u, up, -v, names), side, small)
    _legend(image, names, ImageFont.load_default(9))
    title_text = f"{title}: printed parts at home ({len(names)} parts)"
    ImageDraw.Draw(image).text((WIDTH / 2, 24), title_text, fill="black", font=large, anchor="mm")
    buffer = io.BytesIO()
    image.convert("RGB").save(buffer, format="PNG")
    return buffer.getvalue()


def main_axis(axes: list[np.ndarray]) -> np.ndarray:
    """The hinge axis most hinges share (up to sign), else world z."""
    if not axes:
        return np.array([0.0, 0.0, 1.0])
    counts = [sum(abs(float(a @ b)) > 1 - 1e-6 for b in axes) for a in axes]
    best = axes[int(np.argmax(counts))]
    return best if best @ np.ones(3) >= 0 else -best
