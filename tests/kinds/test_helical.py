"""``Helical(lead=...)``, the kind added as one file (``kinds/helical.py``): it parses and
checks, its kinematics match the closed form ``R_z(θ)·T(0, 0, lead·θ/2π)``, a robot with a
helical joint round-trips through IK, and it prints, drives and simulates."""

from __future__ import annotations

import io
import math
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import trimesh

import mperl_compiler
from mperl_compiler import pipeline
from mperl_compiler.backends import firmware_bridge
from mperl_compiler.backends.meshes import emit_meshes, triangles
from mperl_compiler.backends.parts import PartContext, PartSpec, build_part
from mperl_compiler.diagnostics import SourceErrors, render
from mperl_compiler.frontend import load
from mperl_compiler.kinds import KINDS
from mperl_compiler.runtime import hardware

from ..robots import import_controller

LEAD = 0.05  # m per turn
L0, L1, L2 = 1.0, 0.6, 0.4

# A screw lifts and turns the arm, then a planar two-link arm: three motors, a 3-D point.
SCREW_ARM = f"""
H = Helical(lead={LEAD}, yaw in (-6, 6), actuated)
B0 = Beam(length={L0})
R1 = Revolute(yaw in (-2.5, 2.5), actuated)
B1 = Beam(length={L1})
R2 = Revolute(yaw in (0.2, 2.8), actuated)
B2 = Beam(length={L2})
Arm = H -> B0 -> R1 -> B1 -> R2 -> B2
Anchor(H, (0, 0, 0))
EndEffector(B2)
Home(B2, (1.2, 0.5, 0.0))
"""


def _rz(a: float) -> np.ndarray:
    m = np.eye(4)
    m[:2, :2] = [[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]
    return m


def _t(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def closed_form(theta: float, phi1: float, phi2: float) -> np.ndarray:
    """The arm's tool pose written out by hand: the screw's turn and rise, then the links."""
    screw = _rz(theta) @ _t(z=LEAD * theta / (2 * math.pi))
    return screw @ _t(L0) @ _rz(phi1) @ _t(L1) @ _rz(phi2) @ _t(L2)


@pytest.fixture(scope="module")
def screw_arm(tmp_path_factory):
    folder = tmp_path_factory.mktemp("screw_arm")
    source = folder / "screw_arm.mperl"
    source.write_text(SCREW_ARM)
    a = pipeline.analyse(load(str(source)), {})
    return a, import_controller(a, str(folder), "helical"), folder


def errors(source: str) -> str:
    with pytest.raises(SourceErrors) as info:
        load("robot.mperl", source)
    return "".join(render(e, source, "robot.mperl") for e in info.value.errors)


# ----------------------------------------------------------------------------- front end
def test_it_is_registered_by_its_file_alone():
    assert "Helical" in KINDS and KINDS["Helical"].summary


def test_it_parses_into_a_turn_and_a_rise_scaled_by_the_lead():
    program = load("robot.mperl", "H = Helical(lead=0.008, yaw in (-10, 10), sensed)\n")
    h = program.components["H"]
    assert h.kind == "Helical"
    lead, yaw = h.param("lead"), h.param("yaw")
    assert (lead.role, lead.value, lead.unit) == ("static", 0.008, "m")
    assert (yaw.role, yaw.lo, yaw.hi, yaw.unit) == ("sensed", -10.0, 10.0, "rad")
    assert not yaw.periodic  # a turn more is a lead further: the angle never wraps
    turn, rise = h.ops
    assert (turn.kind, turn.axis, turn.param, turn.coefficient({})) == ("rot", 2, "H.yaw", 1.0)
    assert (rise.kind, rise.axis, rise.param, rise.scale) == ("trans", 2, "H.yaw", "H.lead")
    assert rise.coefficient({"H.lead": 0.008}) == pytest.approx(0.008 / (2 * math.pi))


@pytest.mark.parametrize(
    "source, message",
    [
        ("H = Helical(yaw in (-1, 1))\n", "Helical H needs its lead (metres it advances per turn)"),
        ("H = Helical(lead=0)\n", "H.lead must not be zero (a screw of lead 0 is a Revolute)"),
        ("H = Helical(lead=?)\n", "H.lead must be a number (a lead cannot be synthesised)"),
        ("H = Helical(lead in (0.01, 0.02))\n", "H.lead must be a number"),
        ("H = Helical(lead=0.01, yaw in (2, 1))\n", "the lower bound of yaw (2) must be below"),
        ("H = Helical(lead=0.01, pitch in (0, 1))\n", "Helical has no parameter 'pitch'"),
        ("H = Helical(lead=0.01, yaw=1)\n", "Helical.yaw is a joint variable"),
        ("H = Helical(lead=0.01, yaw in (-1e9, 1))\n", "H.yaw"),
    ],
)
def test_bad_arguments_are_clear_errors_at_their_place(source, message):
    text = errors(source)
    assert text.startswith("robot.mperl:1:") and ": error: " in text
    assert message in text
    assert "^" in text  # the caret under the argument or call


def test_a_negative_lead_is_a_left_handed_thread():
    program = load("robot.mperl", "H = Helical(lead=-0.01)\n")
    assert program.components["H"].param("lead").value == -0.01


# ----------------------------------------------------------------------------- kinematics
def test_the_runtime_frame_data_carries_the_lead_in_the_coefficient(screw_arm):
    a, _, _ = screw_arm
    names = [v["name"] for v in a.runtime["variables"]]
    h = names.index("H.yaw")
    ops = [op for frame in a.runtime["frames"] for op in frame["ops"] if op[2] == h]
    assert [0, 2, h, 1.0, 0.0] in ops
    assert [1, 2, h, pytest.approx(LEAD / (2 * math.pi)), 0.0] in ops
    (variable,) = [v for v in a.runtime["variables"] if v["name"] == "H.yaw"]
    assert variable["periodic"] is False
    assert all("periodic" not in v for v in a.runtime["variables"] if v["name"] != "H.yaw")


def test_forward_matches_the_closed_form(screw_arm):
    _, module, _ = screw_arm
    robot = module.Robot()
    rng = np.random.default_rng(7)
    for _ in range(25):
        theta, phi1, phi2 = rng.uniform(-6, 6), rng.uniform(-2.5, 2.5), rng.uniform(0.2, 2.8)
        pose = robot.forward({"H.yaw": theta, "R1.yaw": phi1, "R2.yaw": phi2})
        np.testing.assert_allclose(pose, closed_form(theta, phi1, phi2), atol=1e-12)


def test_inverse_round_trips_beyond_one_turn(screw_arm):
    _, module, _ = screw_arm
    robot = module.Robot()
    rng = np.random.default_rng(3)
    for theta in (-5.5, -2.0, 0.4, 3.5, 5.8):  # beyond ±π: the rise tells the turns apart
        phi1, phi2 = rng.uniform(-2.0, 2.0), rng.uniform(0.5, 2.5)
        target = closed_form(theta, phi1, phi2)[:3, 3]
        values = robot.inverse(target)
        assert values["H.yaw"] == pytest.approx(theta, abs=1e-6)
        reached = closed_form(values["H.yaw"], values["R1.yaw"], values["R2.yaw"])[:3, 3]
        np.testing.assert_allclose(reached, target, atol=1e-6)
        for name, value in values.items():
            lo, hi = robot.limits[name]
            assert lo - 1e-9 <= value <= hi + 1e-9


def test_a_point_off_the_screws_reach_is_unreachable(screw_arm):
    _, module, _ = screw_arm
    robot = module.Robot()
    too_high = LEAD * 6.5 / (2 * math.pi)  # the screw's travel ends at 6 rad
    with pytest.raises(module.Unreachable):
        robot.inverse((1.2, 0.5, too_high))


# ----------------------------------------------------------------------------- drive train
def test_its_node_is_a_rotary_stepper_or_encoder_in_the_header(screw_arm, tmp_path):
    a, _, _ = screw_arm
    ((_, header),) = firmware_bridge.emit(a).items()
    block = re.search(r"/\* H\.yaw: (\w+), rad in \[-6, 6\]", header)
    assert block and block.group(1) == "rotary_stepper"
    (node,) = [n for n in a.nodes if n.name == "H.yaw"]
    assert node.steps_per_unit == pytest.approx(hardware.BYJ48.steps_per_rev / (2 * math.pi))
    source = tmp_path / "sensed.mperl"
    source.write_text(SCREW_ARM.replace("yaw in (-6, 6), actuated", "yaw in (-6, 6), sensed"))
    sensed = pipeline.analyse(load(str(source)), {"allow_underactuated": True})
    ((_, header),) = firmware_bridge.emit(sensed).items()
    assert re.search(r"/\* H\.yaw: rotary_encoder, rad", header)
    assert KINDS["Helical"].default_motor == "28byj48"


# ----------------------------------------------------------------------------- printed part
def _spec(
    theta: float, flag: str | None = "actuated", lead: float = LEAD, bounds=(-6.0, 6.0)
) -> PartSpec:
    out = _rz(theta) @ _t(z=lead * theta / (2 * math.pi))
    return PartSpec(
        "H", "Helical", {"lead": lead}, {"yaw": theta}, flag, None, None,
        tuple(np.eye(4).ravel()), tuple(out.ravel()), {"yaw": bounds},
    )  # fmt: skip


def _watertight(solid) -> trimesh.Trimesh:
    v, t = triangles(solid)
    mesh = trimesh.Trimesh(v, t, process=True)
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    return mesh


@pytest.mark.parametrize(
    "flag, lead, bounds",
    [
        (None, LEAD, (-6.0, 6.0)),
        ("actuated", 0.03, (-1.0, 4.0)),
        ("sensed", -0.04, (-3.0, 2.0)),
    ],
)
def test_the_nut_and_screw_are_watertight_and_mesh_at_every_angle(flag, lead, bounds):
    ctx = PartContext()
    for theta in np.linspace(*bounds, 5):
        part = build_part(_spec(theta, flag, lead, bounds), ctx)
        nut, screw = part.bodies
        assert (nut.moves_with, screw.moves_with) == ("", "out")
        _watertight(nut.solid), _watertight(screw.solid)
        placed = [b.solid.transform(b.placement[:3, :]) for b in (nut, screw)]
        # The screw turned and risen with its frame runs in the nut's thread, never into it:
        # only if the thread's pitch is the lead and its phase follows the turn.
        assert (placed[0] ^ placed[1]).volume() < 1.0
        # ... and it is in the nut: the thread's crest reaches into the bore's groove.
        nut_box, screw_box = placed[0].bounding_box(), placed[1].bounding_box()
        assert screw_box[2] < nut_box[5] and screw_box[5] > nut_box[2]


def _slice_angle(solid, z: float) -> float:
    """The direction of the thread's offset at height ``z``: a slice's area centroid."""
    polygons = solid.slice(z).to_polygons()
    outer = max(polygons, key=lambda p: abs(_area(p)))
    x, y = outer[:, 0], outer[:, 1]
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y
    a = cross.sum() / 2
    cx = ((x + np.roll(x, -1)) * cross).sum() / (6 * a)
    cy = ((y + np.roll(y, -1)) * cross).sum() / (6 * a)
    return math.atan2(cy, cx)


def _area(p: np.ndarray) -> float:
    return 0.5 * float((p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]).sum())


@pytest.mark.parametrize("lead", [LEAD, -LEAD])
def test_the_thread_turns_once_per_lead_by_the_right_hand_rule(lead):
    ctx = PartContext()
    screw = build_part(_spec(0.0, None, lead), ctx).bodies[1].solid
    pitch = abs(lead) * ctx.mm  # mm of print per turn
    z = screw.bounding_box()[2] + 3.0  # in the thread, below the collar
    a0 = _slice_angle(screw, z)
    quarter = _slice_angle(screw, z + pitch / 4)
    turn = _slice_angle(screw, z + pitch)
    ahead = math.remainder(quarter - a0, 2 * math.pi)
    assert ahead == pytest.approx(math.copysign(math.pi / 2, lead), abs=0.05)
    assert math.remainder(turn - a0, 2 * math.pi) == pytest.approx(0.0, abs=0.05)


def test_the_printed_files_are_watertight():
    spec = _spec(0.7)
    files = emit_meshes("h", [spec], [], {})
    for path in ("meshes/pieces/H.0.stl", "meshes/pieces/H.1.stl", "meshes/H.stl"):
        mesh = trimesh.load(io.BytesIO(files[path]), file_type="stl")
        assert mesh.is_watertight and mesh.volume > 0, path
    assert not [w for w in files.warnings if "interpenetrate" in w]


def test_a_thread_too_fine_to_print_is_noted():
    part = build_part(_spec(0.0, None, 0.005), PartContext())  # 0.5 mm at scale 0.1
    assert any("finer than 1 mm" in note for note in part.notes)


# ----------------------------------------------------------------------------- simulators
def test_mjcf_and_urdf_couple_the_slide_to_the_turn_by_the_lead(screw_arm):
    _, _, folder = screw_arm
    out = folder / "build"
    result = mperl_compiler.compile(folder / "screw_arm.mperl", out)
    # its printed parts go together at home (the nut's stand clears the next link)
    assert not [w for w in result.warnings if "interpenetrate" in w], result.warnings
    ratio = LEAD / (2 * math.pi)
    xml = ET.parse(out / "screw_arm.xml").getroot()
    hinge = xml.find(".//joint[@name='H.yaw']")
    slide = xml.find(".//joint[@name='H.yaw~2']")
    assert hinge.get("type") == "hinge" and slide.get("type") == "slide"
    assert [float(v) for v in slide.get("axis").split()] == [0.0, 0.0, 1.0]
    (coupling,) = xml.findall(".//equality/joint")
    assert (coupling.get("joint1"), coupling.get("joint2")) == ("H.yaw~2", "H.yaw")
    assert [float(v) for v in coupling.get("polycoef").split()] == pytest.approx(
        [0, ratio, 0, 0, 0]
    )
    lo, hi = (float(v) for v in slide.get("range").split())
    assert (lo, hi) == pytest.approx((-6 * ratio, 6 * ratio))
    urdf = ET.parse(out / "screw_arm.urdf").getroot()
    mimic = urdf.find(".//joint[@name='H.yaw~2']/mimic")
    assert mimic.get("joint") == "H.yaw"
    assert float(mimic.get("multiplier")) == pytest.approx(ratio)
