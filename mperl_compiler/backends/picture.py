"""Picture backend: ``<module>_singularities.png`` — the workspace and singularity map.

Drawn like the MPERL paper's Fig. 4: one dot per reachable map point, its area growing with
the distance to a singularity (the minimum singular value), so singular regions show as
places where the dots shrink away.  Points below the near-singular threshold are red,
unreachable points are small grey crosses, points added by refinement have a dark edge and
points where printed parts collide a black square.  Planar robots are drawn in their motion
plane, spatial ones in an oblique 3D view (matplotlib's default: elevation 30°, azimuth
-60°, a box of aspect 4:4:3); axes in metres.

Drawn with Pillow (a FreeType font, lines) and numpy (the dots, blended with coverage
antialiasing), not matplotlib: its imports and its artist machinery cost more than a second
of every build for one picture.
"""

from __future__ import annotations

import io
import math

import numpy as np

AXIS_NAMES = "xyz"
BIGGEST_DOT = 160.0  # points², for the best-conditioned point
WIDTH, HEIGHT, DPI = 750, 650, 100
ALPHA = 0.75
BLUE, RED, GREY, BLACK = (31, 119, 180), (214, 39, 40), (153, 153, 153), (0, 0, 0)
ELEVATION, AZIMUTH = math.radians(30.0), math.radians(-60.0)
BOX = np.array([1.0, 1.0, 0.75])  # half-extents of the 3D box (matplotlib's 4:4:3)


def _px(points: float) -> float:
    """Typographic points to pixels."""
    return points * DPI / 72.0


def _plane_label(axis: np.ndarray) -> str:
    k = int(np.argmax(np.abs(axis)))
    if abs(axis[k]) > 1 - 1e-9:
        return f"{'-' if axis[k] < 0 else ''}{AXIS_NAMES[k]} (m)"
    return "(" + ", ".join(f"{v:.2f}" for v in axis) + ") (m)"


def nice_ticks(lo: float, hi: float, most: int = 8) -> list[float]:
    """Round tick values inside ``[lo, hi]``: a step of 1, 2, 2.5 or 5 times a power of ten,
    the smallest that gives at most ``most`` ticks."""
    span = hi - lo
    if not math.isfinite(span) or span <= 0:
        return [lo]
    base = 10.0 ** math.floor(math.log10(span / most))
    step = next(m * base for m in (1, 2, 2.5, 5, 10, 20) if span / (m * base) <= most)
    first = math.ceil(lo / step - 1e-9)
    count = int(math.floor(hi / step + 1e-9)) - first + 1
    return [round((first + i) * step, 12) + 0.0 for i in range(max(count, 1))]


def _tick_text(values: list[float]) -> list[str]:
    """Labels with as many decimals as the step needs (``0.00, 0.25, 0.50``)."""
    if len(values) < 2:
        return [f"{v:g}" for v in values]
    step = abs(values[1] - values[0])
    decimals = max(0, min(6, -math.floor(math.log10(step) + 1e-9)))
    if round(step * 10**decimals, 6) % 1:
        decimals += 1
    return [f"{v:.{decimals}f}" for v in values]


class _Canvas:
    """An RGB image: numpy for blended dots, Pillow for lines and text."""

    def __init__(self):
        from PIL import Image, ImageDraw, ImageFont

        self._image_module = Image
        self.pixels = np.full((HEIGHT, WIDTH, 3), 255.0)
        self.image = Image.new("RGB", (WIDTH, HEIGHT), "white")
        self.draw = ImageDraw.Draw(self.image)
        self.fonts = {size: ImageFont.load_default(_px(size)) for size in (8, 10)}

    def to_pixels(self) -> None:
        self.pixels = np.asarray(self.image, dtype=float).copy()

    def to_image(self) -> None:
        data = np.clip(np.rint(self.pixels), 0, 255).astype(np.uint8)
        self.image = self._image_module.fromarray(data, "RGB")
        from PIL import ImageDraw

        self.draw = ImageDraw.Draw(self.image)

    def text(self, xy, text: str, size: int = 10, anchor: str = "mm", color=BLACK) -> None:
        self.draw.text(xy, text, fill=color, font=self.fonts[size], anchor=anchor)

    def blend(self, cx: float, cy: float, coverage_of, color, alpha: float) -> None:
        """Blend ``color`` where ``coverage_of(dx, dy)`` (0..1, a window of 2*reach pixels
        around the centre) says, at opacity ``alpha``."""
        reach = coverage_of.reach
        x0, x1 = max(int(cx - reach), 0), min(int(cx + reach) + 2, WIDTH)
        y0, y1 = max(int(cy - reach), 0), min(int(cy + reach) + 2, HEIGHT)
        if x0 >= x1 or y0 >= y1:
            return
        dx = np.arange(x0, x1) + 0.5 - cx
        dy = np.arange(y0, y1)[:, None] + 0.5 - cy
        weight = (alpha * coverage_of(dx, dy))[..., None]
        window = self.pixels[y0:y1, x0:x1]
        window *= 1.0 - weight
        window += weight * np.asarray(color, dtype=float)

    def png(self) -> bytes:
        buffer = io.BytesIO()
        self.image.save(buffer, format="PNG")
        return buffer.getvalue()


class _Disc:
    """Coverage of a filled disc of radius ``r`` pixels (antialiased edge)."""

    def __init__(self, r: float):
        self.r, self.reach = r, r + 1.5

    def __call__(self, dx, dy):
        return np.clip(self.r + 0.5 - np.hypot(dx, dy), 0.0, 1.0)


class _Ring:
    """Coverage of a circle's outline of width ``w`` at radius ``r``."""

    def __init__(self, r: float, w: float):
        self.r, self.w, self.reach = r, w, r + w + 1.5

    def __call__(self, dx, dy):
        return np.clip(self.w / 2 + 0.5 - np.abs(np.hypot(dx, dy) - self.r), 0.0, 1.0)


class _Cross:
    """Coverage of an ``x`` marker of half-size ``h`` and line width ``w``."""

    def __init__(self, h: float, w: float):
        self.h, self.w, self.reach = h, w, h + w + 1.5

    def __call__(self, dx, dy):
        inside = np.maximum(np.abs(dx), np.abs(dy)) <= self.h + 0.5
        diagonal = np.minimum(np.abs(dx - dy), np.abs(dx + dy)) / math.sqrt(2.0)
        return np.where(inside, np.clip(self.w / 2 + 0.5 - diagonal, 0.0, 1.0), 0.0)


class _Square:
    """Coverage of a square outline of half-size ``h`` and line width ``w``."""

    def __init__(self, h: float, w: float):
        self.h, self.w, self.reach = h, w, h + w + 1.5

    def __call__(self, dx, dy):
        edge = np.abs(np.maximum(np.abs(dx), np.abs(dy)) - self.h)
        return np.clip(self.w / 2 + 0.5 - edge, 0.0, 1.0)


def _marker(kind: str, area: float, width: float):
    """The coverage of a marker of ``area`` points² (matplotlib's ``s``)."""
    if kind == "o":
        return _Disc(_px(math.sqrt(area / math.pi)))
    half = _px(math.sqrt(area)) / 2
    return _Cross(half, _px(width)) if kind == "x" else _Square(half, _px(width))


class _Frame:
    """Data to pixels: the plot's frame (planar axes or the 3D box) and its decorations."""

    left, top, right, bottom = 80.0, 60.0, 700.0, 590.0

    def __init__(self, coords: np.ndarray, planar: bool):
        self.planar = planar
        lo, hi = coords.min(axis=0), coords.max(axis=0)
        pad = np.maximum((hi - lo) * 0.05, 1e-3)
        self.lo, self.hi = lo - pad, hi + pad
        if planar:
            self._equal_aspect()
        self.view = _view_axes()

    def _equal_aspect(self) -> None:
        """Widen one range so a metre is as long across as up (``adjustable='datalim'``)."""
        width, height = self.right - self.left, self.bottom - self.top
        span = self.hi - self.lo
        scale = max(span[0] / width, span[1] / height)
        middle = (self.hi + self.lo) / 2
        half = np.array([width, height]) * scale / 2
        self.lo, self.hi = middle - half, middle + half

    def project(self, coords: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pixel x, y and depth (larger is nearer the viewer) of every point."""
        unit = (coords - self.lo) / (self.hi - self.lo) * 2 - 1
        if self.planar:
            width, height = self.right - self.left, self.bottom - self.top
            x = self.left + (unit[:, 0] + 1) / 2 * width
            y = self.bottom - (unit[:, 1] + 1) / 2 * height
            return x, y, np.zeros(len(coords))
        box = unit * BOX
        right, up, eye = self.view
        scale = (self.bottom - self.top) / 2 / 1.45
        centre = ((self.left + self.right) / 2, (self.top + self.bottom) / 2 + 10)
        return centre[0] + box @ right * scale, centre[1] - box @ up * scale, box @ eye

    def to_box(self, unit: np.ndarray) -> np.ndarray:
        """Data coordinates of points given in the box's ``[-1, 1]`` coordinates."""
        return self.lo + (np.asarray(unit, dtype=float) + 1) / 2 * (self.hi - self.lo)


def _view_axes() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Screen right, screen up and the direction to the eye, in box coordinates."""
    ce, se = math.cos(ELEVATION), math.sin(ELEVATION)
    ca, sa = math.cos(AZIMUTH), math.sin(AZIMUTH)
    eye = np.array([ce * ca, ce * sa, se])
    right = np.array([-sa, ca, 0.0])
    return right, np.cross(eye, right), eye


def _line(canvas: _Canvas, frame: _Frame, a, b, color, width: int = 1) -> None:
    x, y, _ = frame.project(frame.to_box(np.array([a, b])))
    canvas.draw.line([(x[0], y[0]), (x[1], y[1])], fill=color, width=width)


def _planar_frame(canvas: _Canvas, frame: _Frame, labels: list[str]) -> None:
    """Grid, ticks and labels of the planar plot."""
    for k in range(2):
        values = nice_ticks(frame.lo[k], frame.hi[k])
        for value, text in zip(values, _tick_text(values)):
            unit = (value - frame.lo[k]) / (frame.hi[k] - frame.lo[k]) * 2 - 1
            a, b = [unit, -1.0], [unit, 1.0]
            if k == 1:
                a, b = [-1.0, unit], [1.0, unit]
            _line(canvas, frame, a, b, (222, 222, 222))
            x, y, _ = frame.project(frame.to_box(np.array([a])))
            if k == 0:
                canvas.text((x[0], y[0] + 12), text)
            else:
                canvas.text((x[0] - 6, y[0]), text, anchor="rm")
    canvas.draw.rectangle([frame.left, frame.top, frame.right, frame.bottom], outline=BLACK)
    canvas.text(((frame.left + frame.right) / 2, frame.bottom + 34), labels[0])
    y_label = _rotated_label(canvas, labels[1])
    canvas.image.paste(y_label, (8, int((frame.top + frame.bottom - y_label.height) / 2)))


def _rotated_label(canvas: _Canvas, text: str):
    """A text image turned a quarter (the planar plot's vertical axis label)."""
    from PIL import Image, ImageDraw

    font = canvas.fonts[10]
    left, top, right, bottom = font.getbbox(text)
    tile = Image.new("RGB", (right - left + 4, bottom - top + 4), "white")
    ImageDraw.Draw(tile).text((2 - left, 2 - top), text, fill=BLACK, font=font)
    return tile.rotate(90, expand=True)


def _back_panes(frame: _Frame) -> list[tuple[int, float]]:
    """(axis, side) of the three panes behind the data (their normal points away)."""
    eye = frame.view[2]
    return [(k, -1.0 if eye[k] > 0 else 1.0) for k in range(3)]


def _box_frame(canvas: _Canvas, frame: _Frame, labels: list[str]) -> None:
    """Panes, grid lines, ticks and labels of the 3D box."""
    panes = _back_panes(frame)
    for k, side in panes:
        corners = []
        a, b = [i for i in range(3) if i != k]
        for u, v in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            point = [0.0, 0.0, 0.0]
            point[k], point[a], point[b] = side, u, v
            corners.append(point)
        x, y, _ = frame.project(frame.to_box(np.array(corners)))
        canvas.draw.polygon(list(zip(x, y)), fill=(242, 242, 242), outline=(200, 200, 200))
    for k in range(3):
        _box_axis(canvas, frame, k, panes, labels[k])


def _box_axis(canvas: _Canvas, frame: _Frame, k: int, panes, label: str) -> None:
    """One axis of the 3D box: grid lines on the panes it crosses, ticks on a front edge."""
    sides = dict(panes)
    others = [i for i in range(3) if i != k]
    edge = _tick_edge(sides, k)
    values = nice_ticks(frame.lo[k], frame.hi[k], 7)
    for value, text in zip(values, _tick_text(values)):
        unit = (value - frame.lo[k]) / (frame.hi[k] - frame.lo[k]) * 2 - 1
        for i in others:  # the grid line across each pane this axis lies in
            j = next(m for m in others if m != i)
            a, b = [0.0] * 3, [0.0] * 3
            a[k] = b[k] = unit
            a[i] = b[i] = sides[i]
            a[j], b[j] = -1.0, 1.0
            _line(canvas, frame, a, b, (210, 210, 210))
        _outward_text(canvas, frame, edge, k, unit, text, 22.0)
    _outward_text(canvas, frame, edge, k, 0.0, label, 68.0 if k == 2 else 50.0)


def _tick_edge(sides: dict[int, float], k: int) -> list[float]:
    """The box edge axis ``k``'s ticks sit on: on the floor (for z, a vertical edge), on
    the side facing the eye."""
    edge = [0.0, 0.0, 0.0]
    for i in range(3):
        if i != k:
            edge[i] = -sides[i] if i != 2 else sides[2]
    if k == 2:
        edge[0], edge[1] = -sides[0], sides[1]
    return edge


def _outward_text(canvas: _Canvas, frame: _Frame, edge, k: int, unit, text, gap) -> None:
    """``text`` ``gap`` pixels outside the box from the edge point at ``unit`` along ``k``."""
    point = list(edge)
    point[k] = unit
    x, y, _ = frame.project(frame.to_box(np.array([point, [0.0, 0.0, 0.0]])))
    out = np.array([x[0] - x[1], y[0] - y[1]])
    out = out / (np.linalg.norm(out) or 1.0)
    canvas.text((x[0] + gap * out[0], y[0] + gap * out[1]), text)


def _groups(smap: dict) -> tuple[np.ndarray, list]:
    """The points and the marker groups to draw: ``(mask, kind, sizes, fill, edge)``."""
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
    colliding = np.array([v is False for v in smap.get("collision_free", [])], dtype=bool)
    if colliding.shape[0] != points.shape[0]:
        colliding = np.zeros(points.shape[0], dtype=bool)
    groups = [
        (reached & ~near & ~refined, "o", size, BLUE, None, "distance to singularity"),
        (reached & ~near & refined, "o", size, BLUE, BLACK, "refined"),
        (near & ~refined, "o", size, RED, None, f"near singular (msv < {threshold:.3g})"),
        (near & refined, "o", size, RED, BLACK, "near singular, refined"),
        (~reached, "x", np.full(len(size), 10.0), GREY, None, "unreachable"),
        (colliding, "s", size + 40, None, BLACK, "parts collide"),
    ]
    return points, [g for g in groups if g[0].any()]


def _draw_markers(canvas: _Canvas, frame: _Frame, coords: np.ndarray, groups: list) -> None:
    """Every marker, far ones first (so near dots cover them, as in a 3D scatter)."""
    x, y, depth = frame.project(coords)
    items = [(depth[i], g, i) for g, group in enumerate(groups) for i in np.flatnonzero(group[0])]
    items.sort(key=lambda item: (item[0], item[1]))
    for _, g, i in items:
        _, kind, sizes, fill, edge, _ = groups[g]
        _stamp(canvas, x[i], y[i], kind, float(sizes[i]), fill, edge)


def _stamp(canvas: _Canvas, x: float, y: float, kind: str, area: float, fill, edge) -> None:
    """One marker at pixel ``(x, y)``."""
    if kind == "o":
        disc = _marker("o", area, 0.0)
        canvas.blend(x, y, disc, fill, ALPHA)
        if edge is not None:
            canvas.blend(x, y, _Ring(disc.r, _px(0.6)), edge, ALPHA)
    elif kind == "x":
        canvas.blend(x, y, _marker("x", area, 0.7), fill, ALPHA)
    else:
        canvas.blend(x, y, _marker("s", area, 1.0), edge, ALPHA)


def _legend(canvas: _Canvas, frame: _Frame, groups: list) -> None:
    """The legend box, upper right: a small marker and the label of every group."""
    font = canvas.fonts[8]
    width = max(font.getbbox(g[5])[2] for g in groups) + 36
    row = 15
    x1, y0 = frame.right - 4, frame.top + 4
    x0, y1 = x1 - width, y0 + row * len(groups) + 8
    canvas.draw.rectangle([x0, y0, x1, y1], fill=(255, 255, 255), outline=(204, 204, 204))
    canvas.to_pixels()
    for n, (_, kind, _, fill, edge, _) in enumerate(groups):
        area = {"o": 36.0, "x": 10.0, "s": 30.0}[kind]
        _stamp(canvas, x0 + 14, y0 + 11 + n * row, kind, area, fill, edge)
    canvas.to_image()
    for n, group in enumerate(groups):
        canvas.text((x0 + 28, y0 + 11 + n * row), group[5], size=8, anchor="lm")


def render(smap: dict, title: str) -> bytes:
    """The map as PNG bytes."""
    points, groups = _groups(smap)
    planar = bool(smap.get("planar")) and len(smap.get("axes", [])) == 2
    if planar:
        axes = np.asarray(smap["axes"], dtype=float)
        coords = points @ axes.T  # plane coordinates from the world origin along its axes
        labels = [_plane_label(axes[0]), _plane_label(axes[1])]
    else:
        coords, labels = points, ["x (m)", "y (m)", "z (m)"]
    canvas = _Canvas()
    frame = _Frame(coords if len(coords) else np.zeros((1, coords.shape[1])), planar)
    (_planar_frame if planar else _box_frame)(canvas, frame, labels)
    canvas.to_pixels()
    _draw_markers(canvas, frame, coords, groups)
    canvas.to_image()
    reached = int(np.isfinite([np.nan if v is None else v for v in smap["msv"]]).sum())
    canvas.text((WIDTH / 2, 18), f"{title}: singularity map")
    canvas.text(
        (WIDTH / 2, 36),
        f"{int(smap['cells'])} cells + {int(smap['refined'])} refined, {reached} reachable;"
        " dot area grows with the minimum singular value",
    )
    if groups:
        _legend(canvas, frame, groups)
    return canvas.png()


def emit(analysis) -> dict[str, bytes]:
    """``<module>_singularities.png`` when the analysis carries a singularity map."""
    smap = analysis.singularity_map
    if smap is None:
        return {}
    module = analysis.program.module
    return {f"{module}_singularities.png": render(smap, module)}
