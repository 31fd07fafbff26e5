"""The mesh backend: printable STL parts, the home-pose assembly and a bill of materials.

``emit_meshes(module, parts, anchors, options)`` returns a :class:`MeshFiles` — a
``{path: bytes}`` dict of

- ``meshes/<component>.stl``: one printable part per physical component, its bodies laid
  out flat on the bed (a component with nothing to print, e.g. an all-zero ``Link``, has
  no file); ``meshes/<component>.base.stl``: the base plate of each anchor;
- ``<module>_assembly.stl``: every body at its home world pose, in mm (the kinematic frames
  times ``scale`` × 1000), for viewing: the parts are separate closed shells, not unioned;
- ``bom.csv``: category, item, quantity and the components that use it.

Options (all optional):

``scale``       kinematic metres -> scale × 1000 mm of print; default 0.1 (1 m prints 100 mm)
``units``       the unit of the numbers in the STL files (which carry none): ``"mm"`` (the
                default, what slicers assume), ``"cm"`` or ``"m"``; the print is the same size
``motor``       stepper of every actuated joint, ``"28byj48"`` or ``"nema17"``; default: the
                hardware table's per kind (NEMA 17 on slides and cables, 28BYJ-48 on joints)
``motors``      per-component override, ``{"R0": "nema17"}``
``bed``         printer bed x, y, z in mm; default 220 × 220 × 250
``oversize``    ``"warn"`` (default): report a part that does not fit the bed and still write
                it; ``"error"``: raise :class:`~..diagnostics.SourceError` instead
``source_dir``  (or ``source``, the source file's path) resolves relative ``geometry=`` paths
``warnings``    a list; every warning is appended to it as a string
``clearance``   mm between parts that move against each other; default 0.3
``interference`` check every pair of parts at home and warn where two interpenetrate
                (default True)

Warnings (a part bigger than the bed, a load cell that does not fit) are also on the result's
``.warnings``; they name the component and its size, so the command line can print them.
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
import struct
from dataclasses import dataclass

import numpy as np
from manifold3d import Manifold, OpType

from ..diagnostics import SourceError
from ..kinds import kind_of
from .parts import (
    AnchorSpec,
    Body,
    Part,
    PartContext,
    PartSpec,
    as_matrix,
    base_plate,
    build_part,
    footprint_of,
    load_geometry,
    to_mm,
)
from .parts import dimensions as dim
from .parts.parallelogram import rod_spacing
from .parts.spherical import seats
from .parts.stack import PIN_BOLT, fuse_platforms, pin_lengths, shifted, stack

DEFAULT_CLEARANCE = 0.3  # mm between parts that move against each other (Settings)
MAX_PAIRS_WARNED = 5  # interpenetrating pairs warned one by one; the rest in one line

# The STL files' unit: how many of it a millimetre is.
STL_UNITS = {"mm": 1.0, "cm": 0.1, "m": 0.001}

__all__ = ["AnchorSpec", "MeshFiles", "PartSpec", "emit_meshes", "stl_bytes", "triangles"]


class MeshFiles(dict):
    """The files ``emit_meshes`` writes (path -> bytes), with its ``warnings``."""

    def __init__(self) -> None:
        super().__init__()
        self.warnings: list[str] = []
        self.oversize: list[str] = []  # the warnings about parts bigger than the bed
        # (part name, body index, the body placed at home in mm): what the assembly holds.
        self.placed: list[tuple[str, int, Manifold]] = []
        # (component, moves_with) of each placed body: the frame it moves with.
        self.placed_frames: list[tuple[str, str]] = []
        # Each component's layer: how far (mm, world, at home) the stacking moved its bodies.
        self.shifts: dict[str, np.ndarray] = {}
        self._folded: set[str] = set()  # the part paths written, case-folded
        # Where each STL goes (see ``Placement``): one per single-body part, one per piece of
        # a part of several pieces (``meshes/pieces/``), one per base plate.
        self.placements: list[Placement] = []
        # Bought parts (motors) and their world poses at home (mm): (Bought, component, 4x4).
        self.bought: list[tuple] = []

    def part_path(self, name: str) -> str:
        """``meshes/<name>.stl``, made unique where only letter case tells it from one
        already written (``j1`` and ``J1``: one file on macOS and Windows): ``J1_2.stl``."""
        stem, n = safe_name(name), 1
        path = f"meshes/{stem}.stl"
        while path.casefold() in self._folded:
            n += 1
            path = f"meshes/{stem}_{n}.stl"
        self._folded.add(path.casefold())
        return path


@dataclass(frozen=True)
class Placement:
    """An STL file written and where it goes: ``stl_to_world`` maps its coordinates (STL
    units) to world millimetres at home; the piece moves with ``component``'s frame
    ``moves_with`` (see :class:`~.parts.Body`)."""

    stl: str
    component: str
    moves_with: str
    stl_to_world: np.ndarray


@dataclass(frozen=True)
class _Options:
    """``emit_meshes``' options, read and checked once."""

    scale: float
    bed: tuple[float, ...]
    units: str
    base_dir: str | None
    given_motor: str | None
    default_motor: dim.Motor
    per_component: dict
    clearance: float

    @property
    def per_mm(self) -> float:
        return STL_UNITS[self.units]

    @property
    def mm(self) -> float:
        return self.scale * 1000.0


def _read_options(options: dict) -> _Options:
    # A key present with None (an unset command-line option) means the default too.
    scale = float(_given(options, "scale", dim.DEFAULT_SCALE))
    if not (math.isfinite(scale) and scale > 0):
        raise SourceError(f"scale must be a positive number (got {scale:g})")
    bed = tuple(float(b) for b in _given(options, "bed", dim.DEFAULT_BED))
    if len(bed) != 3 or min(bed) <= 0:
        raise SourceError(f"bed takes three positive sizes in mm, x y z (got {bed})")
    units = str(_given(options, "units", "mm"))
    if units not in STL_UNITS:
        raise SourceError(f"units is one of {', '.join(STL_UNITS)} (got {units!r})")
    base_dir = options.get("source_dir")
    if base_dir is None and options.get("source"):
        base_dir = os.path.dirname(os.path.abspath(str(options["source"])))
    # One motor for every joint where ``motor`` is given, else the hardware table's per kind.
    given_motor = options.get("motor")
    return _Options(
        scale=scale,
        bed=bed,
        units=units,
        base_dir=base_dir,
        given_motor=given_motor,
        default_motor=_motor(str(given_motor or dim.DEFAULT_MOTOR)),
        per_component=dict(options.get("motors") or {}),
        clearance=float(_given(options, "clearance", DEFAULT_CLEARANCE)),
    )


def _build_parts(parts: list[PartSpec], opt: _Options):
    """Every component's part as its kind (or its ``geometry=`` file) makes it, and the
    context it was built in."""
    built: dict[str, Part | None] = {}
    contexts: dict[str, PartContext] = {}
    spacing = rod_spacing(parts, opt.mm, opt.clearance)
    seated = seats(parts)
    for spec in parts:
        motor = None
        if spec.name in opt.per_component:
            motor = _motor(str(opt.per_component[spec.name]))
        elif opt.given_motor is None:
            motor = _motor(kind_motor(spec.kind))
        ctx = contexts[spec.name] = PartContext(
            scale=opt.scale,
            motor=motor or opt.default_motor,
            rod_spacing=spacing,
            clearance=opt.clearance,
            seat=seated.get(spec.name, (0.0, 0.0))[0],
            roll=seated.get(spec.name, (0.0, 0.0))[1],
        )
        part = build_part(spec, ctx)
        if spec.geometry:  # the user's part replaces the printed bodies, not the hardware
            body = load_geometry(spec.geometry, opt.base_dir, spec.name)
            part = Part(
                [body], dict(part.hardware) if part else {}, [], list(part.bought) if part else []
            )
        built[spec.name] = part
    return built, contexts


def emit_meshes(
    module: str, parts: list[PartSpec], anchors: list[AnchorSpec], options: dict
) -> MeshFiles:
    """{"meshes/<component>.stl": binary STL, "<module>_assembly.stl": ..., "bom.csv": ...}"""
    opt = _read_options(options)
    out = MeshFiles()
    assembly: list[tuple[np.ndarray, np.ndarray]] = []
    bom: dict[str, tuple[int, list[str]]] = {}
    built, contexts = _build_parts(parts, opt)
    # Links meeting at a hinge in layers along its axis, a printing clearance apart.
    fuse_platforms(parts, built, opt.mm)
    shifts = stack(parts, built, opt.mm, opt.clearance, contexts.get)
    pins = pin_lengths(parts, built, shifts, opt.mm)
    out.shifts = shifts
    for spec in parts:
        _emit_component(out, spec, built, shifts, pins, contexts[spec.name], opt, assembly, bom)
    ctx = PartContext(scale=opt.scale, motor=opt.default_motor)
    plates = [(a, _plate(a, built.get(a.component), out.placed, ctx.mm)) for a in anchors]
    for anchor, plate, name in _merge_plates(plates, ctx.mm):
        world = as_matrix(anchor.world)
        _emit_part(out, name, plate, world, ctx, opt.bed, assembly, opt.per_mm, anchor.component)
        for item, n in plate.hardware.items():
            _count(bom, item, n, name)
    if options.get("interference", True):
        _warn_interpenetrations(out)
    v, t = _concatenate(assembly)
    out[f"{module}_assembly.stl"] = stl_bytes(v * opt.per_mm, t, f"{module} assembly ({opt.units})")
    out["bom.csv"] = _bom_csv(bom).encode()

    if out.oversize and options.get("oversize", "warn") == "error":
        raise SourceError(out.oversize[0], None, tuple(out.oversize[1:]))
    sink = options.get("warnings")
    if isinstance(sink, list):
        sink.extend(out.warnings)
    return out


def _emit_component(out, spec, built, shifts, pins, ctx, opt: _Options, assembly, bom) -> None:
    """One component: its part moved to its layer, written, and its hardware counted."""
    world = as_matrix(spec.world_in)
    part = built[spec.name]
    nodes = node_count(spec)
    if nodes:
        _count(bom, dim.MICROCONTROLLER, nodes, spec.name)
    if part is None:
        return
    part = built[spec.name] = shifted(part, world, shifts[spec.name])
    if part.bodies:
        _emit_part(out, spec.name, part, world, ctx, opt.bed, assembly, opt.per_mm)
    world_mm = to_mm(world, ctx.mm)
    out.bought += [(b, spec.name, world_mm @ b.placement) for b in part.bought]
    for item, n in part.hardware.items():
        if item == PIN_BOLT and spec.name in pins:
            item = f"M8x{pins[spec.name]} bolt + nyloc nut"
        _count(bom, item, n, spec.name)
    out.warnings.extend(part.notes)


def _plate(anchor: AnchorSpec, anchored: Part | None, placed, mm: float) -> Part:
    """The base plate under the anchored part, in the anchor frame's floor; where another
    part passes through that floor at home (an arm hanging below its shoulder), against
    the back of the first body instead (a wall plate behind a hinge's housing)."""
    if not anchored or not anchored.bodies:
        return base_plate(None)
    # Only the first body is fixed to the input frame (a cable's far eyelet, a rail's
    # carriage move away from it), so only it stands on the plate.
    first = anchored.bodies[0]
    floor = base_plate(footprint_of([(first.solid, first.placement)]))
    world = to_mm(as_matrix(anchor.world), mm)
    turn = first.placement.copy()
    turn[:3, 3] = 0.0
    if not np.any(turn[:3, :3] - np.eye(3)) or not _crosses(floor, world, placed, anchor):
        return floor
    wall = base_plate(footprint_of([(first.solid, turn.T @ first.placement)]))
    body = wall.bodies[0]
    wall = Part([Body(body.solid, turn @ body.placement)], dict(wall.hardware))
    return floor if _crosses(wall, world, placed, anchor) else wall


def _crosses(plate: Part, world: np.ndarray, placed, anchor: AnchorSpec) -> bool:
    """Whether ``plate`` (in the anchor frame ``world``, mm) cuts into a placed body."""
    body = plate.bodies[0]
    solid = body.solid.transform((world @ body.placement)[:3, :])
    mine = [(f"{anchor.component}.base", 0, solid)]
    return bool(interpenetrations(mine + list(placed), only=mine[0][0]))


def _warn_interpenetrations(out: MeshFiles) -> None:
    """Parts that would not go together: one warning per pair, at the first's component."""
    pairs = interpenetrations(out.placed)
    for a, b, volume in pairs[:MAX_PAIRS_WARNED]:  # the largest; the rest counted
        who = a[: -len(".base")] if a.endswith(".base") else a
        out.warnings.append(
            f"{who}: parts '{a}' and '{b}' interpenetrate at home ({volume:.0f} mm³ in"
            " common): the printed robot would not go together; raise the scale"
            " (Settings(scale=...)) or move the anchors apart (docs/hardware.md)"
        )
    if len(pairs) > MAX_PAIRS_WARNED:
        out.warnings.append(
            f"{pairs[MAX_PAIRS_WARNED][0]}: and {len(pairs) - MAX_PAIRS_WARNED} more pairs"
            f" of parts interpenetrate at home ({len(pairs)} in all)"
        )


# ------------------------------------------------------------------ one part
def _emit_part(
    out: MeshFiles,
    name: str,
    part: Part,
    world: np.ndarray,
    ctx: PartContext,
    bed: tuple[float, ...],
    assembly: list,
    per_mm: float,
    component: str | None = None,
) -> None:
    """Write ``part``'s printable STL (in the STL unit of ``per_mm`` per mm) and add its
    bodies, placed (in mm), to the assembly; ``component``: whose part it is (``name``)."""
    component = component or name
    laid = layout([b.solid for b in part.bodies], bed[0])
    v, t = _concatenate([triangles(s) for s in laid])
    size = v.max(axis=0) - v.min(axis=0)
    if not fits(size, bed):
        message = (
            f"{component}: part '{name}' is {size[0]:.0f} x {size[1]:.0f} x {size[2]:.0f} mm,"
            f" larger than the {bed[0]:g} x {bed[1]:g} x {bed[2]:g} mm print bed"
            f" (scale {ctx.scale:g}); lower the scale or split the part"
        )
        out.warnings.append(message)
        out.oversize.append(message)
    path = out.part_path(name)
    out[path] = stl_bytes(v * per_mm, t, name)
    world_mm = to_mm(world, ctx.mm)
    unit = np.diag([1 / per_mm, 1 / per_mm, 1 / per_mm, 1.0])  # STL units -> mm
    for k, (body, shown) in enumerate(zip(part.bodies, laid)):
        pv, pt = triangles(body.solid)
        pose = world_mm @ body.placement
        assembly.append((pv @ pose[:3, :3].T + pose[:3, 3], pt))
        out.placed.append((name, k, body.solid.transform(pose[:3, :])))
        out.placed_frames.append((component, body.moves_with))
        if len(part.bodies) == 1:  # the printable file itself, laid out on the bed
            shift = np.eye(4)
            shift[:3, 3] = np.subtract(body.solid.bounding_box()[:3], shown.bounding_box()[:3])
            out.placements.append(Placement(path, component, body.moves_with, pose @ shift @ unit))
        else:  # pieces that move apart: each its own file, as it prints
            piece = f"meshes/pieces/{path[len('meshes/') : -len('.stl')]}.{k}.stl"
            out[piece] = stl_bytes(pv * per_mm, pt, f"{name} piece {k}")
            out.placements.append(Placement(piece, component, body.moves_with, pose @ unit))


def _merge_plates(plates: list, mm: float) -> list:
    """Base plates that would overlap where they lie: each later one cut back where an
    earlier one already is (both stay on the ground, each still fits the bed); returns
    (anchor, plate, name)."""
    out = []
    placed: list[Manifold] = []
    for anchor, plate in plates:
        world = to_mm(as_matrix(anchor.world), mm)
        body = plate.bodies[0]
        solid = body.solid.transform((world @ body.placement)[:3, :])
        overlapping = [p for p in placed if (solid ^ p).volume() > 0.0]
        if overlapping:
            inv = np.linalg.inv(world @ body.placement)
            cut = Manifold.batch_boolean(
                [body.solid, *(p.transform(inv[:3, :]) for p in overlapping)], OpType.Subtract
            )
            bodies = [Body(cut, body.placement), *plate.bodies[1:]]
            plate = Part(bodies, dict(plate.hardware), list(plate.notes), list(plate.bought))
            solid = cut.transform((world @ body.placement)[:3, :])
        placed.append(solid)
        out.append((anchor, plate, f"{anchor.component}.base"))
    return out


def interpenetrations(
    placed: list[tuple[str, int, Manifold]], tolerance: float = 1.0, only: str | None = None
) -> list[tuple[str, str, float]]:
    """Pairs of placed bodies of different parts whose intersection is more than
    ``tolerance`` mm³: (part, part, volume), largest first.  Bodies of one part are one
    piece or a pair made to touch (a rail and its carriage ride on bought rods).
    ``only``: just the pairs with that part."""
    boxes = np.array([s.bounding_box() for _, _, s in placed]).reshape(-1, 6)
    found: dict[tuple[str, str], float] = {}
    for i in range(len(placed)):
        for j in range(i + 1, len(placed)):
            a, b = placed[i], placed[j]
            if a[0] == b[0] or (only is not None and only not in (a[0], b[0])):
                continue
            lo = np.maximum(boxes[i, :3], boxes[j, :3])
            hi = np.minimum(boxes[i, 3:], boxes[j, 3:])
            if np.any(hi - lo <= 0) or np.prod(hi - lo) <= tolerance:
                continue  # boxes apart (or sharing too little to matter): no boolean
            volume = (a[2] ^ b[2]).volume()
            key = (a[0], b[0])
            if volume > tolerance and volume > found.get(key, 0.0):
                found[key] = volume
    return sorted(((a, b, v) for (a, b), v in found.items()), key=lambda t: -t[2])


def layout(solids: list[Manifold], bed_x: float) -> list[Manifold]:
    """The bodies side by side on the bed, on z = 0, in rows no wider than ``bed_x`` (a row
    holds at least one body), the whole centred on x = y = 0."""
    order = sorted(range(len(solids)), key=lambda i: -_extent(solids[i])[1])
    placed: list[Manifold] = [Manifold()] * len(solids)
    x = y = row = 0.0
    for i in order:
        x0, y0, z0, x1, y1, _ = solids[i].bounding_box()
        if x > 0 and x + (x1 - x0) > bed_x:
            x, y, row = 0.0, y + row + dim.LAYOUT_GAP, 0.0
        placed[i] = solids[i].translate((x - x0, y - y0, -z0))
        x += x1 - x0 + dim.LAYOUT_GAP
        row = max(row, y1 - y0)
    boxes = np.array([s.bounding_box() for s in placed])
    cx = (boxes[:, 0].min() + boxes[:, 3].max()) / 2
    cy = (boxes[:, 1].min() + boxes[:, 4].max()) / 2
    return [s.translate((-cx, -cy, 0)) for s in placed]


def _extent(solid: Manifold) -> tuple[float, float, float]:
    x0, y0, z0, x1, y1, z1 = solid.bounding_box()
    return x1 - x0, y1 - y0, z1 - z0


def fits(size, bed: tuple[float, ...]) -> bool:
    """Whether a layout of ``size`` (x, y, z mm) fits the bed, turned 90° about z if need be
    (diagonal placements are not tried: the check errs on the safe side)."""
    sx, sy, sz = (float(s) for s in size)
    bx, by, bz = bed[:3]
    return sz <= bz and ((sx <= bx and sy <= by) or (sy <= bx and sx <= by))


# ------------------------------------------------------------------ STL
def triangles(solid: Manifold) -> tuple[np.ndarray, np.ndarray]:
    """A manifold's vertices (n x 3, float64) and triangles (m x 3 indices)."""
    mesh = solid.to_mesh()
    return (
        np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3],
        np.asarray(mesh.tri_verts, dtype=np.int64).reshape(-1, 3),
    )


def _concatenate(meshes: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    if not meshes:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    offsets = np.cumsum([0] + [len(v) for v, _ in meshes[:-1]])
    return (
        np.vstack([v for v, _ in meshes]),
        np.vstack([t + o for (_, t), o in zip(meshes, offsets)]),
    )


_STL_RECORD = np.dtype([("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attr", "<u2")])


def stl_bytes(vertices: np.ndarray, tris: np.ndarray, name: str = "") -> bytes:
    """Binary STL: an 80-byte header (never starting with ``solid``, which readers take for
    ASCII), the triangle count, then a normal, three vertices and a zero word per triangle."""
    corners = np.asarray(vertices, dtype=np.float64)[np.asarray(tris, dtype=np.int64)]
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    lengths = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.divide(normals, lengths, out=np.zeros_like(normals), where=lengths > 0)
    records = np.zeros(len(corners), dtype=_STL_RECORD)
    records["normal"] = normals
    records["vertices"] = corners
    header = f"mperl binary STL: {name}".encode("ascii", "replace")[:80].ljust(80, b" ")
    return header + struct.pack("<I", len(records)) + records.tobytes()


def safe_name(name: str) -> str:
    """A component name as a file name: letters, digits, ``_ . -`` kept, others ``_``."""
    return re.sub(r"[^A-Za-z0-9_.\-]", "_", name).lstrip(".") or "_"


# ------------------------------------------------------------------ bill of materials
def node_count(spec: PartSpec) -> int:
    """Bus nodes a component needs: one per actuated, sensed or measured parameter."""
    kind = kind_of(spec.kind)
    if kind is None:
        return 1 if spec.flag else 0
    dynamics = dict(kind.dynamics)
    if kind.axis_choice:
        axis = spec.axis if spec.axis in kind.axis_choice else next(iter(kind.axis_choice))
        dynamics[axis] = kind.axis_choice[axis]
    measured = sum(1 for d in dynamics.values() if d.measured)
    if not spec.flag:
        return measured
    targets = (
        kind.flag_targets
        if kind.flag_targets is not None
        else [name for name, d in dynamics.items() if not d.measured]
    )
    return measured + len(targets)


def kind_motor(kind_name: str) -> str:
    """The motor a component of kind ``kind_name`` is built around by default: its drive
    train's (``ComponentKind.default_motor``), the stock rotary one for an unknown kind."""
    kind = kind_of(kind_name)
    return dim.DEFAULT_MOTOR if kind is None else kind.default_motor


def _count(bom: dict[str, tuple[int, list[str]]], item: str, n: int, component: str) -> None:
    total, users = bom.get(item, (0, []))
    if component not in users:
        users.append(component)
    bom[item] = (total + n, users)


# First keyword found in an item names its category (order matters: "lead screw" is a rod).
_CATEGORIES = (
    ("stepper", "motor"),
    ("driver", "electronics"),
    ("microcontroller", "electronics"),
    ("potentiometer", "sensor"),
    ("load cell", "sensor"),
    ("bearing", "bearing"),
    ("lead screw", "rod"),
    ("smooth rod", "rod"),
    ("lead nut", "drive"),
    ("coupler", "drive"),
    ("line", "cable"),
    ("spring", "spring"),
    ("screw", "fastener"),
    ("bolt", "fastener"),
    ("stud", "fastener"),
)
_ORDER = [
    "motor",
    "electronics",
    "sensor",
    "bearing",
    "rod",
    "drive",
    "cable",
    "spring",
    "fastener",
    "other",
]


def category(item: str) -> str:
    low = item.lower()
    return next((c for key, c in _CATEGORIES if key in low), "other")


def _bom_csv(bom: dict[str, tuple[int, list[str]]]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["category", "item", "quantity", "used_by"])
    rows = sorted(bom.items(), key=lambda kv: (_ORDER.index(category(kv[0])), kv[0]))
    for item, (n, users) in rows:
        if n > 0:
            writer.writerow([category(item), item, n, " ".join(users)])
    return buf.getvalue()


def _given(options: dict, key: str, default: object) -> object:
    value = options.get(key)
    return default if value is None else value


def _motor(name: str) -> dim.Motor:
    motor = dim.motor_named(name)
    if motor is None:
        raise SourceError(f"unknown motor '{name}' (motors: {', '.join(dim.MOTORS)})")
    return motor
