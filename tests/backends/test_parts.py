"""The printed parts as a mechanism: at home no two parts interpenetrate (every pair
intersected with manifold3d, the bodies placed exactly as the assembly STL places them),
the layers are offsets along hinge axes, and the clearance setting is the gap."""

from __future__ import annotations

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.backends.mesh_bridge import part_specs
from mperl_compiler.backends.meshes import emit_meshes, interpenetrations, triangles
from mperl_compiler.backends.parts.stack import hinge_axis
from mperl_compiler.frontend import load

from ..robots import ROOT

# Robots outside the examples: planar and spatial, serial and parallel, cables.
OWN = {
    "five_bar_long": """
        B0 = Beam(length=0.8)
        B1 = Beam(length=1.3)
        R0 = Revolute(yaw in (-pi/2, 3*pi/4), actuated)
        R1 = Revolute()
        R2 = Revolute()
        Arm1 = R0 -> B0 -> R1 -> B1 -> R2
        Arm2 = Clone(Arm1, preserve=R2)
        Bar = Merge(Arm1, Arm2)
        Anchor(R0, (0, 0, 0))
        Anchor(Arm2.head, (1.5, 0, 0), rpy=(0, 0, pi))
        EndEffector(R2)
        Home(R2, (0.75, 1.2, 0))
    """,
    "scara_slide": """
        R0 = Revolute(yaw in (-2, 2), actuated)
        B0 = Beam(length=0.9)
        R1 = Revolute(yaw in (-2.5, 2.5), actuated)
        B1 = Beam(length=0.7)
        Q = Prismatic(z in (-0.3, 0.2), actuated)
        Arm = R0 -> B0 -> R1 -> B1 -> Q
        Anchor(R0, (0, 0, 0))
        EndEffector(Q)
        Home(Q, (0.9, 0.6, -0.1))
    """,
    "cable_cam": """
        W1 = Cable(length in (0.3, 4), actuated)
        W2 = Cable(length in (0.3, 4), actuated)
        W3 = Cable(length in (0.3, 4), actuated)
        W4 = Cable(length in (0.3, 4), actuated)
        Cam = Link()
        Rig = Merge(W1 -> Cam, W2 -> Cam, W3 -> Cam, W4 -> Cam)
        Anchor(W1, (0, 0, 2))
        Anchor(W2, (2.5, 0, 2))
        Anchor(W3, (2.5, 2, 2))
        Anchor(W4, (0, 2, 2))
        EndEffector(Cam)
        Home(Cam, (1.2, 1, 0.8))
    """,
    "rpr_wide": """
        Top = Link()
        Leg1 = Revolute() -> Prismatic(x in (0.4, 2), actuated) -> Revolute() -> Link(x=-0.25) -> Top
        Leg2 = Revolute() -> Prismatic(x in (0.4, 2), actuated) -> Revolute() -> Link(x=-0.25, yaw=-2*pi/3) -> Top
        Leg3 = Revolute() -> Prismatic(x in (0.4, 2), actuated) -> Revolute() -> Link(x=-0.25, yaw=2*pi/3) -> Top
        Anchor(Leg1.head, (0, 0, 0))
        Anchor(Leg2.head, (1.8, 0, 0), rpy=(0, 0, 2*pi/3))
        Anchor(Leg3.head, (0.9, 1.5, 0), rpy=(0, 0, -2*pi/3))
        EndEffector(Top)
        Home(Top, (0.9, 0.6, 0), rpy=(0, 0, 0))
    """,
    "two_link_wall": """
        R0 = Revolute(pitch in (-pi, pi), actuated)
        B0 = Beam(length=1)
        R1 = Revolute(pitch in (-pi, pi), actuated)
        B1 = Beam(length=0.8)
        R2 = Revolute(pitch in (-pi, pi), actuated)
        B2 = Beam(length=0.5)
        Arm = R0 -> B0 -> R1 -> B1 -> R2 -> B2
        Anchor(R0, (0, 0, 0))
        EndEffector(B2)
        Home(B2, (1.2, 0, -0.9))
    """,
    "delta_wide": """
        Top = Link()
        M1 = Revolute(pitch in (-1, 1.2), actuated)
        M2 = Revolute(pitch in (-1, 1.2), actuated)
        M3 = Revolute(pitch in (-1, 1.2), actuated)
        Leg1 = M1 -> Beam(length=0.9) -> Revolute(pitch) -> Parallelogram(length=1.8) -> Link(x=-0.5, pitch=0) -> Top
        Leg2 = M2 -> Beam(length=0.9) -> Revolute(pitch) -> Parallelogram(length=1.8) -> Link(x=-0.5, yaw=-2*pi/3) -> Top
        Leg3 = M3 -> Beam(length=0.9) -> Revolute(pitch) -> Parallelogram(length=1.8) -> Link(x=-0.5, yaw=2*pi/3) -> Top
        Anchor(M1, (1.2, 0, 0))
        Anchor(M2, (1.2*cos(2*pi/3), 1.2*sin(2*pi/3), 0), rpy=(0, 0, 2*pi/3))
        Anchor(M3, (1.2*cos(4*pi/3), 1.2*sin(4*pi/3), 0), rpy=(0, 0, 4*pi/3))
        EndEffector(Top)
        Home(Top, (0, 0, -1.6))
    """,
    "stewart_wide": "\n".join(
        ["Top = Link()"]
        + [
            f"Leg{i} = Universal() -> Prismatic(x in (1.2, 2.6), actuated) -> Spherical()"
            f" -> Link(y={-0.8 * np.sin(a):.6f}, z={0.8 * np.cos(a):.6f}, pitch=pi/2) -> Top"
            for i, a in enumerate(np.radians([-20, 20, 100, 140, 220, 260]), 1)
        ]
        + [
            f"Anchor(Leg{i}.head, ({1.5 * np.cos(a):.6f}, {1.5 * np.sin(a):.6f}, 0),"
            " rpy=(0, -pi/2, 0))"
            for i, a in enumerate(np.radians([-10, 10, 110, 130, 230, 250]), 1)
        ]
        + ["EndEffector(Top)", "Home(Top, (0, 0, 1.8), rpy=(0, 0, 0))"]
    ),
    "arm6_spread": """
        J1 = Revolute(yaw in (-pi, pi), actuated)
        J2 = Revolute(yaw in (-pi, pi), actuated)
        J3 = Revolute(yaw in (-pi, pi), actuated)
        J4 = Revolute(yaw in (-pi, pi), actuated)
        J5 = Revolute(yaw in (-pi, pi), actuated)
        J6 = Revolute(yaw in (-pi, pi), actuated)
        Arm = J1 -> Link(z=0.4, roll=pi/2) -> J2 -> Link(x=-1.2) -> J3 -> Link(x=-1.0) -> J4 -> Link(z=0.4, roll=pi/2) -> J5 -> Link(z=0.4, roll=-pi/2) -> J6 -> Link(z=0.3)
        Anchor(J1, (0, 0, 0))
        EndEffector(Arm.tail)
    """,
}
EXAMPLES = [
    "dual_scara",
    "synthesis",
    "single_scara",
    "cable_robot",
    "planar_3rpr",
    "arm6",
    "delta",
]
# Still interpenetrating at home (issue 17, item 1 remains open for them): the Stewart
# platform's rails crowd each other near the platform (its legs are short for their travel).
NOT_YET = ["gough_stewart"]


def _meshes(stem: str, text: str | None = None, extra: str = ""):
    if text is None:
        text = (ROOT / "examples" / f"{stem}.mperl").read_text()
    program = load(f"{stem}.mperl", text + extra)
    options = dict(program.options)
    a = pipeline.analyse(program, options)
    parts, anchors = part_specs(a)
    return a, parts, emit_meshes(program.module, parts, anchors, options)


def _check(stem: str, text: str | None = None) -> None:
    _, _, files = _meshes(stem, text)
    assert len(files.placed) > 1
    bad = interpenetrations(files.placed, tolerance=1.0)
    assert not bad, f"{stem}: " + "; ".join(f"{a} / {b}: {v:.0f} mm³" for a, b, v in bad)


@pytest.mark.parametrize("stem", EXAMPLES)
def test_examples_assemble_at_home(stem):
    _check(stem)


@pytest.mark.parametrize("name", [n for n in OWN if n not in NOT_YET])
def test_own_robots_assemble_at_home(name):
    _check(name, OWN[name])


def test_a_plate_something_passes_through_goes_behind_the_housing():
    """The wall arm's home hangs its first beam below the shoulder: the floor plate under
    the shoulder's housing would cut through the beam, so the plate stands behind the
    housing (perpendicular to the hinge axis, world y), clear of the arm's plane."""
    _, _, files = _meshes("two_link_wall", OWN["two_link_wall"])
    (plate,) = [s for n, _, s in files.placed if n == "R0.base"]
    x0, y0, z0, x1, y1, z1 = plate.bounding_box()
    assert y1 - y0 < min(x1 - x0, z1 - z0)  # thin along the hinge axis
    beam = next(s for n, _, s in files.placed if n == "B0")
    assert y1 < beam.bounding_box()[1]


@pytest.mark.parametrize(
    "name",
    [n for n in NOT_YET if n not in OWN] + [n for n in NOT_YET if n in OWN],
)
@pytest.mark.xfail(strict=True, reason="platforms crowded at home (issue 17 item 1)")
def test_not_yet(name):
    _check(name, OWN.get(name))


def test_the_placed_bodies_are_the_assembly():
    """The test's placement is the assembly STL's: its triangle count is the bodies'."""
    import struct

    _, _, files = _meshes("dual_scara")
    data = files["dual_scara_assembly.stl"]
    (count,) = struct.unpack("<I", data[80:84])
    assert count == sum(len(triangles(s)[1]) for _, _, s in files.placed)


def test_layers_are_offsets_along_hinge_axes():
    """Every body moved by the stacking moved along the axis of a hinge of the robot (so no
    joint axis moves off its line, and the kinematic model is the same)."""
    for stem in ("dual_scara", "single_scara", "planar_3rpr", "arm6"):
        a, parts, files = _meshes(stem)
        axes = [hinge_axis(s) for s in parts if s.kind == "Revolute"]
        moved = {n: v for n, v in files.shifts.items() if np.linalg.norm(v) > 1e-9}
        assert moved, stem
        for name, v in moved.items():
            u = v / np.linalg.norm(v)
            assert max(abs(float(u @ a)) for a in axes) > 1 - 1e-9, (stem, name, v)


def test_clearance_setting_is_the_gap_between_layers():
    """The five-bar's two beams at the elbow: one beam height plus the clearance apart."""
    from mperl_compiler.backends.parts import dimensions as dim

    for clearance in (0.3, 1.0):
        _, _, files = _meshes("dual_scara", extra=f"Settings(clearance={clearance})\n")
        gap = files.shifts["B1"][2] - files.shifts["B0"][2]
        assert gap == pytest.approx(dim.BEAM_HEIGHT + clearance, abs=1e-6)


def test_bare_hinge_bolt_spans_its_stack():
    """A passive hinge between two beams is a bolt as long as their stack (plus the nut)."""
    import csv
    import io

    _, _, files = _meshes("dual_scara")
    rows = list(csv.DictReader(io.StringIO(files["bom.csv"].decode())))
    bolts = {r["item"]: r["used_by"] for r in rows if r["item"].startswith("M8x")}
    elbow = next(item for item, users in bolts.items() if "R1" in users.split())
    length = int(elbow.split("x")[1].split()[0])
    assert 20 <= length <= 40  # two 10 mm beams with a gap, and a nut


def test_the_build_warns_interpenetrating_parts():
    """Where parts still interpenetrate, the build says which (the largest by name, the
    rest counted), at the first part's component."""
    from mperl_compiler.backends.meshes import MAX_PAIRS_WARNED

    _, _, files = _meshes("gough_stewart")
    pairs = interpenetrations(files.placed)
    assert len(pairs) > MAX_PAIRS_WARNED
    said = [w for w in files.warnings if "interpenetrate at home" in w]
    assert len(said) == MAX_PAIRS_WARNED + 1
    a, b, _ = pairs[0]
    assert said[0].startswith(f"{a}: parts '{a}' and '{b}'")
    assert f"and {len(pairs) - MAX_PAIRS_WARNED} more pairs" in said[-1]


# ---- the "Done when" list, placed as a user would: "parts" of the JSON and robot.frames()
BUILT = {
    "five_bar_long": "a five-bar of other proportions",
    "delta_wide": "a delta",
    "stewart_wide": "a Stewart platform",
    "cable_cam": "a cable robot",
    "arm6_spread": "a 6R arm",
    "scara_slide": "a SCARA with a slide",
}


def _solid(tris: np.ndarray):
    """A closed STL shell (triangle soup, mm) as a manifold3d solid (shared corners merged)."""
    from manifold3d import Manifold, Mesh

    soup = tris.reshape(-1, 3).astype(np.float32)
    verts, index = np.unique(soup, axis=0, return_inverse=True)
    return Manifold(Mesh(vert_properties=verts, tri_verts=index.reshape(-1, 3).astype(np.uint32)))


def _part_of(stl: str) -> str:
    """The part an STL belongs to: ``meshes/pieces/B0.1.stl`` is a piece of ``B0``."""
    stem = stl.rsplit("/", 1)[-1][: -len(".stl")]
    return stem.rsplit(".", 1)[0] if stl.startswith("meshes/pieces/") else stem


def _placed_by_frames(name: str, tmp_path_factory) -> list[tuple[str, object]]:
    from ..builds import build, controller, report, stl_triangles

    path = tmp_path_factory.mktemp(name) / f"{name}.mperl"
    path.write_text(OWN[name])
    folder, data = build(str(path)), report(str(path))
    mm = 1000.0 * float(load(str(path)).options.get("scale") or 0.1)
    frames = controller(str(path)).Robot(collisions=False).frames()
    placed = []
    for part in data["parts"]:
        world = frames[part["frame"]] @ np.asarray(part["mesh_to_frame"])
        tris = stl_triangles(folder / part["stl"])
        placed.append((_part_of(part["stl"]), _solid((tris @ world[:3, :3].T + world[:3, 3]) * mm)))
    return placed


def _overlaps(placed) -> list[tuple[str, str, float]]:
    out = []
    for i, (a, s) in enumerate(placed):
        for b, t in placed[i + 1 :]:
            if a == b:
                continue
            lo = np.maximum(s.bounding_box()[:3], t.bounding_box()[:3])
            hi = np.minimum(s.bounding_box()[3:], t.bounding_box()[3:])
            if np.all(hi > lo) and (v := (s ^ t).volume()) >= 1.0:
                out.append((a, b, v))
    return out


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(n, marks=pytest.mark.xfail(strict=True, reason="rails crowd (issue 17)"))
        if n in NOT_YET
        else n
        for n in BUILT
    ],
)
def test_own_robots_placed_by_frames_do_not_interpenetrate(name, tmp_path_factory):
    """Each STL of the build placed by its ``"parts"`` entry and ``robot.frames()`` at home:
    no two parts share 1 mm³ or more (every pair intersected with manifold3d)."""
    placed = _placed_by_frames(name, tmp_path_factory)
    assert len({a for a, _ in placed}) > 3
    bad = _overlaps(placed)
    assert not bad, f"{BUILT[name]}: " + "; ".join(f"{a}/{b} {v:.0f} mm³" for a, b, v in bad)


def test_the_build_draws_the_assembly_with_its_layers(tmp_path):
    """``<module>_assembly.png``: a plan view along the main hinge axis and a side view in
    which that axis is vertical (the layers are bands); the five-bar's hinges are all z."""
    from PIL import Image

    from mperl_compiler.backends.assembly_picture import main_axis, view_axes
    from mperl_compiler.backends.mesh_bridge import _assembly_picture

    _, parts, files = _meshes("dual_scara")
    axes = [hinge_axis(s) for s in parts if s.kind == "Revolute"]
    assert np.allclose(np.abs(main_axis(axes)), (0, 0, 1))
    u, v = view_axes(np.array([0.0, 0.0, 1.0]), np.random.default_rng(0).normal(size=(9, 3)))
    assert abs(u @ v) < 1e-12 and abs(u[2]) < 1e-12 and abs(v[2]) < 1e-12
    png = _assembly_picture("dual_scara", parts, files)["dual_scara_assembly.png"]
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    (tmp_path / "a.png").write_bytes(png)
    image = np.asarray(Image.open(tmp_path / "a.png"))
    assert image.shape[0] > 300 and image.shape[1] > 600
    assert len(np.unique(image.reshape(-1, image.shape[2]), axis=0)) > 8  # parts in colour


def test_rod_spacing_narrows_only_where_the_platform_is_small():
    """The delta example's platform (15 mm at 1:3) leaves its cups no room at the 40 mm
    spacing: the rods close up; the wide delta keeps the full spacing."""
    from mperl_compiler.backends.parts import dimensions as dim
    from mperl_compiler.backends.parts.parallelogram import CUP, rod_spacing

    _, narrow, _ = _meshes("delta")
    _, wide, _ = _meshes("delta_wide", OWN["delta_wide"])
    spacing = rod_spacing(narrow, 300.0, 0.3)
    assert CUP + 2 * dim.WALL <= spacing < dim.PARALLEL_SPACING
    assert rod_spacing(wide, 100.0, 0.3) == dim.PARALLEL_SPACING


@pytest.mark.parametrize("name", ["delta", "stewart_wide", "gough_stewart"])
def test_a_platform_cut_back_for_its_joints_stays_one_piece(name):
    """The room kept for cups and sockets is cut from the platform only where it stays one
    printed piece, and a seated carriage ends at its socket (stewart_wide)."""
    _, parts, files = _meshes(name, OWN.get(name))
    (top,) = [s for n, _, s in files.placed if n == "Top"]
    assert len(top.decompose()) == 1
    if name == "stewart_wide":
        for leg in range(1, 7):
            rail = [s for n, _, s in files.placed if n == f"Leg{leg}.Prismatic1"]
            socket = [s for n, _, s in files.placed if n == f"Leg{leg}.Spherical1"]
            assert all((r ^ k).volume() < 1.0 for r in rail for k in socket)
