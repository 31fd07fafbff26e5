"""The mesh backend: every default part is a closed printable solid, STL round-trips, the
assembly puts each part on its kinematic frame, custom geometry and the bed check work."""

from __future__ import annotations

import csv
import importlib.util
import io
import itertools
import math
from pathlib import Path

import numpy as np
import pytest
import trimesh

from mperl_compiler.backends.meshes import (
    AnchorSpec,
    PartSpec,
    emit_meshes,
    safe_name,
    stl_bytes,
    triangles,
)
from mperl_compiler.backends.parts import PartContext, build_part
from mperl_compiler.backends.parts import dimensions as dim
from mperl_compiler.diagnostics import SourceError
from mperl_compiler.kinds import KINDS

IDENTITY = np.eye(4)


def _rot(axis: int, angle: float) -> np.ndarray:
    m = np.eye(4)
    c, s = math.cos(angle), math.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m


def state(kind: str, statics: dict, dynamics: dict, axis: str | None) -> np.ndarray:
    """The component's S(P) from the kind's own ops (the kinematic model's truth)."""
    k = KINDS[kind]
    names = set(k.statics) | set(k.dynamics) | ({axis} if axis else set())
    values = {**{n: d.default for n, d in k.statics.items()}, **statics, **dynamics}
    m = np.eye(4)
    for op in k.ops({n: n for n in names}):
        v = op.value(values.get(op.param, 0.0), values) if op.param else op.const
        if op.kind == "rot":
            m = m @ _rot(op.axis, v)
        else:
            t = np.eye(4)
            t[op.axis, 3] = v
            m = m @ t
    return m


def spec(
    name: str,
    kind: str,
    statics=None,
    dynamics=None,
    flag=None,
    axis=None,
    world_in=IDENTITY,
    geometry=None,
    bounds=None,
) -> PartSpec:
    statics, dynamics = statics or {}, dynamics or {}
    s = state(kind, statics, dynamics, axis) if kind in KINDS else _translate(0.3, 0, 0)
    return PartSpec(
        name,
        kind,
        statics,
        dynamics,
        flag,
        axis,
        geometry,
        tuple(world_in.ravel()),
        tuple((world_in @ s).ravel()),
        bounds or {},
    )


def _translate(x: float, y: float, z: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


FLAGS = (None, "actuated", "sensed")
VARIANTS: list[tuple[PartSpec, str]] = [
    *[(spec("B", "Beam", {"length": L}), "28byj48") for L in (0.05, 0.3, 1.0, 1.8)],
    *[
        (spec("L", "Link", s), "28byj48")
        for s in (
            {"x": 0.1},
            {"z": 0.2, "pitch": 0.5},
            {"yaw": 1.0},
            {"x": 0.1, "y": 0.2, "z": 0.3, "roll": 0.1, "pitch": 0.2, "yaw": 0.3},
        )
    ],
    *[
        (spec("R", "Revolute", {}, {a: 0.4}, f, a), m)
        for a, f, m in itertools.product(("yaw", "pitch", "roll"), FLAGS, ("28byj48", "nema17"))
    ],
    *[
        (spec("P", "Prismatic", {}, {a: h}, f, a, bounds=b), m)
        for a, f, m, (h, b) in itertools.product(
            ("x", "y", "z"), FLAGS, ("28byj48", "nema17"), ((0.5, None), (0.1, {"x": (0, 0.3)}))
        )
    ],
    *[
        (spec("S", "Spherical", {}, d, f), "28byj48")
        for d, f in (({}, None), ({"yaw": 0.3, "pitch": -0.2, "roll": 0.1}, "actuated"))
    ],
    *[(spec("U", "Universal", {}, d), "28byj48") for d in ({}, {"yaw": 0.5, "pitch": 0.3})],
    *[
        (spec("G", "Parallelogram", {"length": L}, d), "28byj48")
        for L, d in ((0.5, {}), (1.0, {"yaw": 0.4, "pitch": -0.6}))
    ],
    *[
        (spec("C", "Cable", {}, {"length": L}, f), m)
        for L, f, m in itertools.product((0.2, 0.9), FLAGS, ("28byj48", "nema17"))
    ],
    *[(spec("F", "FlexBeam", {"length": L}), "28byj48") for L in (0.3, 1.0, 1.5)],
    (spec("X", "Gripper"), "28byj48"),
]


def _trimesh(solid) -> trimesh.Trimesh:
    v, t = triangles(solid)
    return trimesh.Trimesh(v, t, process=True)


def _assert_solid(mesh: trimesh.Trimesh, what: str) -> None:
    assert mesh.is_watertight, f"{what} is not watertight"
    assert mesh.is_winding_consistent, f"{what} has inconsistent winding"
    assert mesh.is_volume, f"{what} is not a volume"
    assert mesh.volume > 0, f"{what} has no volume"


@pytest.mark.parametrize(
    ("part_spec", "motor"),
    VARIANTS,
    ids=[f"{s.kind}-{s.flag}-{s.axis}-{m}-{i}" for i, (s, m) in enumerate(VARIANTS)],
)
def test_every_default_part_is_a_closed_solid(part_spec: PartSpec, motor: str) -> None:
    part = build_part(part_spec, PartContext(motor=dim.motor_named(motor)))
    assert part is not None and part.bodies
    for i, body in enumerate(part.bodies):
        assert body.solid.status().name == "NoError" and not body.solid.is_empty()
        _assert_solid(_trimesh(body.solid), f"{part_spec.kind} body {i}")
    files = emit_meshes("m", [part_spec], [], {"motor": motor})
    printed = trimesh.load(io.BytesIO(files[f"meshes/{part_spec.name}.stl"]), file_type="stl")
    _assert_solid(printed, f"{part_spec.kind} printable file")
    assert printed.bounds[0][2] == pytest.approx(0.0, abs=1e-4)  # it sits on the bed


def _default_specs() -> list[PartSpec]:
    """Every registered kind at its defaults (dynamics at 0 or their lower bound), once per
    flag it takes: found from the registry, so a new kind is covered without a line here."""
    out = []
    for name, kind in KINDS.items():
        axis = next(iter(kind.axis_choice), None)
        decls = {**kind.dynamics, **({axis: kind.axis_choice[axis]} if axis else {})}
        home = {n: min(max(0.0, d.lo), d.hi) for n, d in decls.items()}
        statics = {n: d.default for n, d in kind.statics.items()}
        for flag in FLAGS if kind.flaggable else (None,):
            out.append(spec(name[:1], name, statics, home, flag, axis))
    return out


@pytest.mark.parametrize("part_spec", _default_specs(), ids=lambda s: f"{s.kind}-{s.flag}")
def test_every_kind_prints_a_closed_solid_at_its_defaults(part_spec: PartSpec) -> None:
    part = build_part(part_spec, PartContext())
    if part is None:  # nothing to print (an all-zero Link)
        assert part_spec.kind == "Link"
        return
    for i, body in enumerate(part.bodies):
        _assert_solid(_trimesh(body.solid), f"{part_spec.kind} body {i}")


def test_wall_and_clearance_constants_are_sane() -> None:
    assert dim.WALL >= 1.2 and dim.CLEARANCE > 0 and dim.DEFAULT_SCALE == 0.1


def test_stl_writer_round_trips_through_trimesh() -> None:
    part = build_part(spec("B", "Beam", {"length": 0.5}), PartContext())
    solid = part.bodies[0].solid
    v, t = triangles(solid)
    data = stl_bytes(v, t, "beam")
    assert len(data) == 84 + 50 * len(t) and not data.startswith(b"solid")
    mesh = trimesh.load(io.BytesIO(data), file_type="stl")
    assert len(mesh.faces) == len(t)
    assert mesh.volume == pytest.approx(solid.volume(), rel=1e-5)
    assert np.allclose(
        mesh.bounds.ravel(), np.array(solid.bounding_box()).reshape(2, 3).ravel(), atol=1e-4
    )
    # The stored normals are unit vectors along each triangle's (outward) winding normal.
    normals = np.frombuffer(data[84:], dtype=[("n", "<f4", 3), ("v", "<f4", 9), ("a", "<u2")])["n"]
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-4)
    assert np.all(np.einsum("ij,ij->i", normals, mesh.face_normals) > 0.99)


def _assembly(files, module: str = "m") -> trimesh.Trimesh:
    return trimesh.load(io.BytesIO(files[f"{module}_assembly.stl"]), file_type="stl")


def test_assembly_places_the_input_frame_at_the_world_pose() -> None:
    # Turned 90 degrees about z and moved to (1, 2, 3) m: the beam runs along world +y.
    pose = _translate(1.0, 2.0, 3.0) @ _rot(2, math.pi / 2)
    files = emit_meshes(
        "m", [spec("B", "Beam", {"length": 1.0}, world_in=pose)], [], {"scale": 0.1}
    )
    from mperl_compiler.backends.parts.beam import BOSS

    r = BOSS / 2
    lo, hi = _assembly(files).bounds
    assert np.allclose(lo, (100 - r, 200 - r, 300 - dim.BEAM_HEIGHT / 2), atol=0.05)
    assert np.allclose(hi, (100 + r, 300 + r, 300 + dim.BEAM_HEIGHT / 2), atol=0.05)


def test_joint_frames_coincide_along_a_chain() -> None:
    """A passive yaw pin sits on the beam's output end: its axis is the beam's end point."""
    scale = 0.2
    a = 0.7
    base = _rot(2, a)
    beam = spec("B0", "Beam", {"length": 0.5}, world_in=base)
    tip = np.asarray(beam.world_out).reshape(4, 4)
    joint = spec("R1", "Revolute", {}, {"yaw": 0.0}, None, "yaw", world_in=tip)
    files = emit_meshes("m", [joint], [], {"scale": scale})
    lo, hi = _assembly(files).bounds
    centre = (lo + hi) / 2
    assert np.allclose(centre[:2], tip[:2, 3] * scale * 1000, atol=0.2)
    assert hi[2] == pytest.approx(-(dim.BEAM_HEIGHT / 2 + dim.JOINT_GAP), abs=1e-3)


def test_moving_pieces_follow_the_home_pose() -> None:
    """A prismatic carriage sits at its home travel; a ball at the joint centre."""
    home = 0.4
    files = emit_meshes(
        "m", [spec("P", "Prismatic", {}, {"z": home}, None, "z")], [], {"scale": 0.1}
    )
    carriage = min(_assembly(files).split(only_watertight=False), key=lambda m: m.volume)
    assert carriage.bounds.mean(axis=0)[2] == pytest.approx(home * 100, abs=0.5)


def test_anchor_base_plate_sits_under_the_anchored_part() -> None:
    pose = _translate(0.5, -0.5, 0.2)
    joint = spec("R0", "Revolute", {}, {"yaw": 0.0}, "actuated", "yaw", world_in=pose)
    files = emit_meshes("m", [joint], [AnchorSpec("R0", tuple(pose.ravel()))], {})
    plate = trimesh.load(io.BytesIO(files["meshes/R0.base.stl"]), file_type="stl")
    _assert_solid(plate, "base plate")
    part = trimesh.load(io.BytesIO(files["meshes/R0.stl"]), file_type="stl")
    assembly = _assembly(files)
    # Plate top at the housing's bottom; the whole assembly is housing height + plate deep.
    assert assembly.bounds[1][2] - assembly.bounds[0][2] == pytest.approx(
        part.extents[2] + plate.extents[2], abs=1e-3
    )


def test_custom_geometry_replaces_the_default_part(tmp_path: Path) -> None:
    trimesh.creation.box((10.0, 20.0, 30.0)).export(tmp_path / "cube.stl")
    custom = spec("B", "Beam", {"length": 1.0}, geometry="cube.stl")
    files = emit_meshes("m", [custom], [], {"source_dir": str(tmp_path)})
    mesh = trimesh.load(io.BytesIO(files["meshes/B.stl"]), file_type="stl")
    assert mesh.volume == pytest.approx(6000.0)
    assert np.allclose(mesh.extents, (10, 20, 30))
    assert "608 bearing" in files["bom.csv"].decode()  # the hardware is still listed
    # Absolute paths work too, and the assembly uses the custom part.
    absolute = spec("B", "Beam", {"length": 1.0}, geometry=str(tmp_path / "cube.stl"))
    assert _assembly(emit_meshes("m", [absolute], [], {})).volume == pytest.approx(6000.0)


def test_bad_custom_geometry_is_a_source_error(tmp_path: Path) -> None:
    box = trimesh.creation.box((10.0, 10.0, 10.0))
    open_box = trimesh.Trimesh(box.vertices, box.faces[:-2])
    open_box.export(tmp_path / "open.stl")
    trimesh.creation.box((0.05, 0.02, 0.01)).export(tmp_path / "metres.stl")  # a 50 mm part in m
    for name, message in (
        ("open.stl", "not a closed solid"),
        ("missing.stl", "not found"),
        ("metres.stl", r"only 0\.05 mm across; parts are read in millimetres"),
    ):
        with pytest.raises(SourceError, match=message) as error:
            emit_meshes(
                "m",
                [spec("Arm2.B0", "Beam", geometry=name)],
                [],
                {"source": str(tmp_path / "robot.mperl")},
            )
        assert error.value.span is None and error.value.message.startswith("Arm2.B0: ")


def test_bad_options_are_reported() -> None:
    beam = [spec("B", "Beam")]
    assert emit_meshes("m", beam, [], {"scale": None, "bed": None, "motor": None})
    for options in ({"scale": 0}, {"scale": -1.0}, {"bed": (220, 220)}, {"motor": "servo"}):
        with pytest.raises(SourceError):
            emit_meshes("m", beam, [], options)


def test_oversize_part_is_reported() -> None:
    long_beam = spec("Arm2.B0", "Beam", {"length": 3.0})
    sink: list[str] = []
    files = emit_meshes("m", [long_beam], [], {"warnings": sink})
    assert "meshes/Arm2.B0.stl" in files  # written, and reported
    assert len(files.warnings) == 1 and sink == files.warnings
    assert "Arm2.B0" in sink[0] and "336 x 36 x 10 mm" in sink[0] and "220 x 220 x 250" in sink[0]
    assert not emit_meshes("m", [long_beam], [], {"bed": (400, 400, 400)}).warnings
    assert not emit_meshes("m", [long_beam], [], {"scale": 0.05}).warnings
    with pytest.raises(SourceError, match="Arm2.B0"):
        emit_meshes("m", [long_beam], [], {"oversize": "error"})


def test_links_unknown_kinds_and_file_names() -> None:
    parts = [
        spec("L0", "Link"),
        spec("Arm2.L1", "Link", {"yaw": 0.5}),
        spec("Weird kind/1", "Gripper"),
    ]
    files = emit_meshes("m", parts, [], {})
    assert "meshes/L0.stl" not in files  # an all-zero link is only a frame name
    assert "meshes/Arm2.L1.stl" in files  # a pure rotation is an adapter
    assert "meshes/Weird_kind_1.stl" in files  # an unknown kind gets a generic strut
    assert safe_name("Arm2.B0") == "Arm2.B0" and safe_name("../x") == "_x"


def _bom(files) -> dict[str, int]:
    rows = csv.DictReader(io.StringIO(files["bom.csv"].decode()))
    return {row["item"]: int(row["quantity"]) for row in rows}


def test_bill_of_materials() -> None:
    parts = [
        spec("R0", "Revolute", {}, {"yaw": 0.0}, "actuated", "yaw"),
        spec("R1", "Revolute", {}, {"yaw": 0.0}, "sensed", "yaw"),
        spec("B0", "Beam"),
        spec("P0", "Prismatic", {}, {"x": 0.5}, "actuated", "x"),
        spec("F0", "FlexBeam"),
        spec("C0", "Cable", {}, {"length": 0.5}, "actuated"),
    ]
    bom = _bom(emit_meshes("m", parts, [], {"motors": {"R0": "NEMA 17"}}))
    # The hardware table's drives: a NEMA 17 on the slide's screw and on the cable's spool;
    # R0's 28BYJ-48 replaced by a NEMA 17 too.
    assert dim.BYJ48.name not in bom and bom[dim.NEMA17.name] == 3
    bom = _bom(emit_meshes("m", parts, [], {"motor": "28byj48"}))  # one motor for all
    assert bom[dim.BYJ48.name] == 3 and dim.NEMA17.name not in bom
    assert bom[dim.MICROCONTROLLER] == 1 + 1 + 1 + 2 + 1  # FlexBeam: two bends read
    assert bom[dim.LOAD_CELL_NAME] == 2 and bom[dim.ENCODER] == 1
    assert bom[dim.B608.name] == 2 + 1 + 1  # beam ends, sensed pin, lead screw end
    assert bom[dim.LM8UU.name] == 2
    assert any(item.startswith("T8 lead screw") for item in bom)


def test_forty_components_build() -> None:
    """A 40-component chain builds its 41 meshes (its time is in benchmarks/bench_compile.py)."""
    kinds = [
        ("Revolute", {}, {"yaw": 0.1}, "actuated", "yaw"),
        ("Beam", {"length": 0.8}, {}, None, None),
        ("Revolute", {}, {"pitch": 0.1}, None, "pitch"),
        ("Beam", {"length": 0.5}, {}, None, None),
    ]
    parts, pose = [], np.eye(4)
    for i in range(40):
        kind, statics, dynamics, flag, axis = kinds[i % 4]
        s = spec(f"C{i}", kind, statics, dynamics, flag, axis, world_in=pose)
        parts.append(s)
        pose = np.asarray(s.world_out).reshape(4, 4)
    options = {"interference": False}  # the pairwise check is the build's
    files = emit_meshes("m", parts, [AnchorSpec("C0", tuple(np.eye(4).ravel()))], options)
    assert len([f for f in files if f.startswith("meshes/")]) == 41


def test_render_script_writes_a_png(tmp_path: Path) -> None:
    path = Path(__file__).resolve().parents[2] / "docs" / "render_assembly.py"
    loader = importlib.util.spec_from_file_location("render_assembly", path)
    render = importlib.util.module_from_spec(loader)
    loader.loader.exec_module(render)
    files = emit_meshes("m", [spec("B", "Beam", {"length": 0.5})], [], {})
    (tmp_path / "a.stl").write_bytes(files["m_assembly.stl"])
    assert render.main([str(tmp_path / "a.stl"), str(tmp_path / "a.png")]) == 0
    assert (tmp_path / "a.png").read_bytes().startswith(b"\x89PNG")


def test_a_part_many_beds_long_is_a_source_error(tmp_path):
    """Metres typed as millimetres: a clear error at the component, not minutes of booleans."""
    import time

    from mperl_compiler import pipeline
    from mperl_compiler.diagnostics import SourceError
    from mperl_compiler.frontend import load

    text = "R0 = Revolute(actuated)\nA = R0 -> Beam(length=500)\nAnchor(R0, (0, 0, 0))\nEndEffector(A.tail)\n"
    t0 = time.perf_counter()
    with pytest.raises(SourceError) as info:
        pipeline.build(load("mm.mperl", text), {}, tmp_path / "out")
    assert time.perf_counter() - t0 < 30
    assert "A.Beam1 would print" in info.value.message and info.value.span.line == 2


def test_a_long_cable_is_not_taken_for_a_long_part(tmp_path):
    """A stadium cable cam: 25 m of line is bought, not printed; its winch prints at its own
    size (while a beam of that length is still refused, as above)."""
    from mperl_compiler import pipeline
    from mperl_compiler.frontend import load

    winches = [(0, 0, 8), (20, 0, 8), (20, 10, 8), (0, 10, 8)]
    lines = [f"W{i} = Cable(length in (1, 25), actuated)" for i in range(1, 5)]
    lines += ["Cam = Link()", "Rig = Merge(W1 -> Cam, W2 -> Cam, W3 -> Cam, W4 -> Cam)"]
    lines += [f"Anchor(W{i}, {a})" for i, a in enumerate(winches, 1)]
    lines += ["EndEffector(Cam)", "Home(Cam, (10, 5, 3))"]
    out = tmp_path / "out"
    pipeline.build(load("cam.mperl", "\n".join(lines) + "\n"), {}, out)
    winch = trimesh.load(out / "meshes" / "W1.stl")
    assert winch.is_watertight and max(winch.extents) < 250
    bom = (out / "bom.csv").read_text()
    assert "braided line" in bom


def test_units_set_the_numbers_in_the_stl_files():
    """``Settings(units=...)``: the same print, its STL numbers in mm (the default), cm or
    m; the assembly too."""
    parts = [spec("B", "Beam", {"length": 0.5})]
    sizes = {}
    for units in ("mm", "cm", "m"):
        files = emit_meshes("m", parts, [], {"units": units})
        part = trimesh.load(io.BytesIO(files["meshes/B.stl"]), file_type="stl")
        whole = trimesh.load(io.BytesIO(files["m_assembly.stl"]), file_type="stl")
        sizes[units] = (max(part.extents), max(whole.extents))
    for units, per_mm in (("cm", 0.1), ("m", 0.001)):
        assert np.allclose(sizes[units], np.array(sizes["mm"]) * per_mm, rtol=1e-6)
    assert 50.0 <= sizes["mm"][0] < 120.0  # 0.5 m at scale 0.1 (50 mm), with its ends
    with pytest.raises(SourceError, match="units is one of mm, cm, m"):
        emit_meshes("m", parts, [], {"units": "inch"})


def test_names_apart_only_in_case_get_files_apart():
    """``j1`` and ``J1`` would be one file on a case-insensitive file system (macOS,
    Windows): the second gets ``_2``."""
    parts = [spec("j1", "Beam", {"length": 0.2}), spec("J1", "Beam", {"length": 0.3})]
    files = emit_meshes("m", parts, [], {})
    stls = sorted(p for p in files if p.startswith("meshes/"))
    assert stls == ["meshes/J1_2.stl", "meshes/j1.stl"]
    assert len({p.casefold() for p in files}) == len(files)
