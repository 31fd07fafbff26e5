"""Joint axes as real robots have them: ``Revolute(axis=(ax, ay, az), angle in (lo, hi))``,
``Prismatic(axis=(...), distance in (lo, hi))`` and signed names (``-pitch``).  Forward
kinematics against Rodrigues' formula written here, the recognisers, the printed hinge about
its axis, the simulators' files, and the errors at their place."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.backends import mjcf, urdf
from mperl_compiler.diagnostics import SourceErrors, render
from mperl_compiler.frontend import load

from ..robots import import_controller

A1 = np.array([1.0, 2.0, 2.0]) / 3.0  # oblique unit axes
A2 = np.array([0.0, -0.6, 0.8])
P3 = np.array([1.0, -1.0, 1.0]) / math.sqrt(3.0)

ARM = """
R1 = Revolute(axis=(1, 2, 2), angle in (-2, 2), actuated)
B1 = Beam(length=0.4)
R2 = Revolute(-pitch in (-1.5, 1.5), actuated)
B2 = Beam(length=0.3)
R3 = Revolute(axis=(0, -0.6, 0.8), angle in (-2, 2), actuated)
P3 = Prismatic(axis=(1, -1, 1), distance in (0, 0.2), actuated)
R4 = Revolute(-x in (-2, 2), actuated)
B3 = Beam(length=0.1)
Arm = R1 -> B1 -> R2 -> B2 -> R3 -> P3 -> R4 -> B3
Anchor(R1, (0, 0, 0))
EndEffector(B3)
"""
# R4 above is no Revolute axis name: written to check the error; ARM_OK fixes it.
ARM_OK = ARM.replace("R4 = Revolute(-x in (-2, 2), actuated)", "R4 = Revolute(-roll, actuated)")


def rodrigues(axis: np.ndarray, angle: float) -> np.ndarray:
    """The 4x4 turn by ``angle`` about the unit ``axis`` (Rodrigues' formula)."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    T = np.eye(4)
    T[:3, :3] = np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k
    return T


def shift(v) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = v
    return T


def by_hand(q: dict[str, float]) -> np.ndarray:
    """The arm's tool pose written out from the source's axes."""
    return (
        rodrigues(A1, q["R1.angle"])
        @ shift((0.4, 0, 0))
        @ rodrigues(np.array([0, -1.0, 0]), q["R2.pitch"])
        @ shift((0.3, 0, 0))
        @ rodrigues(A2, q["R3.angle"])
        @ shift(q["P3.distance"] * P3)
        @ rodrigues(np.array([-1.0, 0, 0]), q["R4.roll"])
        @ shift((0.1, 0, 0))
    )


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    folder = tmp_path_factory.mktemp("axes")
    source = folder / "axes_arm.mperl"
    source.write_text(ARM_OK)
    a = pipeline.analyse(load(str(source)), {})
    return a, import_controller(a, str(folder), "axes")


def errors(source: str) -> str:
    with pytest.raises(SourceErrors) as info:
        load("robot.mperl", source)
    return "".join(render(e, source, "robot.mperl") for e in info.value.errors)


def test_axes_parse_into_one_component_each():
    program = load("robot.mperl", ARM_OK)
    r1, r2, p3 = (program.components[n] for n in ("R1", "R2", "P3"))
    assert [p.name for p in r1.params] == ["R1.angle"]
    assert r1.attrs["axis_vector"] == pytest.approx(tuple(A1))
    assert (r2.attrs["axis"], r2.attrs["axis_vector"]) == ("pitch", (0.0, -1.0, 0.0))
    (op,) = r2.ops  # a negative unit axis: one op, coefficient -1
    assert (op.kind, op.axis, op.coeff) == ("rot", 1, -1.0)
    assert p3.param("distance").unit == "m" and p3.param("distance").hi == 0.2
    # a unit axis written as a vector is that axis; its variable is the angle
    r = load("robot.mperl", "R = Revolute(axis=(0, 0, 1))\n").components["R"]
    ((op,), (p,)) = r.ops, r.params
    assert (op.axis, op.coeff, op.param) == (2, 1.0, "R.angle")
    assert (p.name, p.lo, p.hi) == ("R.angle", -math.pi, math.pi)


def test_a_negated_angle_turns_about_the_negated_axis():
    r = load("robot.mperl", "R = Revolute(axis=(0, 3, 4), -angle in (-1, 1))\n").components["R"]
    assert r.attrs["axis_vector"] == pytest.approx((0.0, -0.6, -0.8))


def test_continuous_is_a_whole_turn_and_coupling_is_refused():
    r = load("robot.mperl", "R = Revolute(-pitch, continuous, actuated)\n").components["R"]
    (p,) = r.params
    assert (p.name, p.lo, p.hi, p.role) == ("R.pitch", -math.pi, math.pi, "actuated")
    r = load("robot.mperl", "R = Revolute(axis=(1, 1, 0), continuous)\n").components["R"]
    assert r.params[0].name == "R.angle" and r.params[0].hi == math.pi
    text = errors("R = Revolute(yaw in (-1, 1), continuous)\n")
    assert "R.yaw is continuous (every angle): give it no bounds as well" in text
    text = errors("P = Prismatic(x, continuous)\n")
    assert "Prismatic takes no flag 'continuous'" in text
    text = errors("R = Revolute(yaw, actuated, mimic=2)\n")
    assert text.startswith("robot.mperl:1:29: error: Revolute: coupled (mimic) joints")
    assert "give each joint its own motor" in text and "^" in text


def test_forward_matches_rodrigues(arm):
    _, module = arm
    robot = module.Robot()
    rng = np.random.default_rng(11)
    for _ in range(40):
        q = {name: rng.uniform(*robot.limits[name]) for name in robot.actuators}
        np.testing.assert_allclose(robot.forward(q), by_hand(q), atol=1e-12)


def test_inverse_round_trips(arm):
    _, module = arm
    robot = module.Robot()
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = {name: rng.uniform(*robot.limits[name]) * 0.7 for name in robot.actuators}
        target = by_hand(q)
        found = robot.inverse(target)
        np.testing.assert_allclose(by_hand(found), target, atol=1e-6)


@pytest.mark.parametrize(
    "source, message, column",
    [
        ("R = Revolute(axis=(0, 0, 0))\n", "axis= must be a direction, not a zero vector", 14),
        ("R = Revolute(axis=(0, 1))\n", "axis= takes three numbers", 14),
        ("R = Revolute(axis=1)\n", "axis= takes three numbers", 14),
        ("R = Revolute(axis=(0, 1, 0), yaw in (-1, 1))\n", "names its variable 'angle'", 14),
        ("R = Revolute(angle in (-1, 1))\n", "R.angle turns about the axis given by axis=", 5),
        ("R = Revolute(pitch, -roll)\n", "moves along one axis; 'pitch' is already given", 21),
        ("R = Revolute(-x in (-2, 2), actuated)\n", "Revolute has no parameter 'x'", 14),
        ("P = Prismatic(axis=(1, 0, 0), distance in (0, 1e9))\n", "P.distance", 47),
        ("B = Beam(axis=(1, 0, 0))\n", "Beam has no parameter 'axis'", 10),
    ],
)
def test_bad_axes_are_errors_at_their_place(source, message, column):
    text = errors(source)
    assert text.startswith(f"robot.mperl:1:{column}: error: "), text
    assert message in text
    assert "^" in text.splitlines()[2]


def test_a_ur_arm_written_with_axes_is_still_recognised(tmp_path):
    """The UR closed form recognises a UR5 written as its URDF is (every joint about a signed
    axis of one frame orientation, no turning Links): the recogniser reads the folded
    frames, and its answers hold against the chain's FK."""
    source = """
    J1 = Revolute(yaw in (-3, 3), actuated)
    J2 = Revolute(axis=(0, -1, 0), angle in (-3, 3), actuated)
    J3 = Revolute(-pitch in (-3, 3), actuated)
    J4 = Revolute(-pitch in (-3, 3), actuated)
    J5 = Revolute(-yaw in (-3, 3), actuated)
    J6 = Revolute(axis=(0, -1, 1e-15), angle in (-3, 3), actuated)
    Arm = J1 -> Link(z=0.089159) -> J2 -> Link(x=-0.425) -> J3 -> Link(x=-0.39225) -> J4 -> Link(y=-0.10915) -> J5 -> Link(z=-0.09465) -> J6 -> Link(y=-0.0823)
    Anchor(J1, (0, 0, 0))
    EndEffector(Arm.tail)
    """
    path = tmp_path / "ur_axes.mperl"
    path.write_text("\n".join(line.strip() for line in source.splitlines()))
    a = pipeline.analyse(load(str(path)), {})
    assert a.runtime.get("ur_arm") is not None
    robot = import_controller(a, str(tmp_path), "axes").Robot()
    rng = np.random.default_rng(4)
    for _ in range(10):
        q = {n: rng.uniform(-2.5, 2.5) for n in robot.actuators}
        target = robot.forward(q)
        np.testing.assert_allclose(robot.forward(robot.inverse(target)), target, atol=1e-6)


def test_mjcf_and_urdf_hold_the_axes(arm):
    a, module = arm
    robot = module.Robot()
    ((_, text),) = urdf.emit(a, {}, {}).items()
    joints = {j.get("name"): j for j in ET.fromstring(text).iter("joint")}
    assert {"R1.angle", "R2.pitch", "R3.angle", "P3.distance", "R4.roll"} <= set(joints)
    axis = [float(v) for v in joints["R2.pitch"].find("axis").get("xyz").split()]
    assert axis == [0.0, -1.0, 0.0]
    ((_, xml),) = mjcf.emit(a, {}, {}).items()
    assert len(ET.fromstring(xml).findall(".//actuator/*")) == len(robot.actuators)


def test_the_urdf_export_has_the_same_forward_kinematics(arm, tmp_path):
    pin = pytest.importorskip("pinocchio")
    a, module = arm
    robot = module.Robot()
    ((name, text),) = urdf.emit(a, {}, {}).items()
    path = tmp_path / name
    path.write_text(text)
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    rng = np.random.default_rng(2)
    for _ in range(20):
        q = {n: rng.uniform(*robot.limits[n]) for n in robot.actuators}
        qp = pin.neutral(model)
        for n, v in q.items():
            qp[model.joints[model.getJointId(n)].idx_q] = v
        pin.framesForwardKinematics(model, data, qp)
        frame = next(f.name for f in model.frames if f.name.endswith("B3:out"))
        pose = data.oMf[model.getFrameId(frame)].homogeneous
        np.testing.assert_allclose(pose, robot.forward(q), atol=1e-9)


def test_the_printed_hinge_turns_about_its_axis():
    pytest.importorskip("manifold3d")
    from mperl_compiler.backends.parts import PartContext, PartSpec, build_part

    def spec(axis: str, vector):
        return PartSpec(
            "R", "Revolute", {}, {}, "actuated", axis, None,
            tuple(np.eye(4).ravel()), tuple(np.eye(4).ravel()), axis_vector=vector,
        )  # fmt: skip

    plain = build_part(spec("yaw", None), PartContext())
    oblique = build_part(spec("angle", tuple(A1)), PartContext())
    # the housing is the yaw hinge's, turned so that its z is the axis
    R = oblique.bodies[0].placement @ np.linalg.inv(plain.bodies[0].placement)
    np.testing.assert_allclose(R[:3, :3] @ [0, 0, 1], A1, atol=1e-12)


def test_mujoco_moves_the_arm_as_the_controller_does(tmp_path):
    """The MJCF of the arm, driven in MuJoCo to the controller's configurations, lands where
    the controller's forward says (``tests/test_mjcf.check_robot``: every body's frame at
    home, and the end effector after driving)."""
    pytest.importorskip("mujoco")
    from ..test_mjcf import check_robot

    path = tmp_path / "axes_mjcf.mperl"
    path.write_text(ARM_OK)
    check_robot(str(path))


FIVE_BAR = """
B0 = Beam(length=1)
B1 = Beam(length=1)
R0 = Revolute(yaw in (-pi/2, pi/2), actuated)
R1 = Revolute()
R2 = {shared}
Arm1 = R0 -> B0 -> R1 -> B1 -> {tilt}R2
Arm2 = Clone(Arm1, preserve=R2)
DualScara = Merge(Arm1, Arm2)
Anchor(R0, (0, 0, 0))
Anchor(Arm2.head, (2, 0, 0), rpy=(0, 0, pi))
EndEffector(R2)
Home(R2, (1, 1.5, 0))
"""


def test_a_loop_meets_at_an_oblique_hinge(tmp_path):
    """The five-bar's shared hinge written in a frame tilted by 0.3 rad about x, about the
    oblique axis that is still the world's z: the loop closes (a pose closure up to a turn
    of it), and the robot moves as the plain five-bar does."""
    plain = FIVE_BAR.format(shared="Revolute()", tilt="")
    tilted = FIVE_BAR.format(
        shared="Revolute(axis=(0, sin(0.3), cos(0.3)), angle in (-pi, pi))",
        tilt="Link(roll=0.3) -> ",
    )
    robots = []
    for name, source in (("plain", plain), ("tilted", tilted)):
        path = tmp_path / f"{name}_five_bar.mperl"
        path.write_text(source)
        a = pipeline.analyse(load(str(path)), {})
        robots.append(import_controller(a, str(tmp_path), "axes").Robot())
    a_plain, a_tilted = robots
    assert a_tilted.actuators == a_plain.actuators
    for target in [(1.0, 1.2, 0.0), (0.8, 1.5, 0.0), (1.3, 1.1, 0.0)]:
        q = a_plain.inverse(target)
        np.testing.assert_allclose(a_tilted.forward(q)[:3, 3], target, atol=1e-7)
        q_tilted = a_tilted.inverse(target)
        np.testing.assert_allclose(a_plain.forward(q_tilted)[:3, 3], target, atol=1e-7)


def test_the_header_drives_each_joint_variable(arm):
    """A node drives its joint's variable whatever the axis: a rotary stepper for the
    oblique and negated hinges, a linear one for the oblique slide, with their limits."""
    import re

    from mperl_compiler.backends import firmware_bridge

    a, _ = arm
    ((_, header),) = firmware_bridge.emit(a).items()
    for name, kind, bounds in (
        ("R1.angle", "rotary_stepper", "rad in [-2, 2]"),
        ("R2.pitch", "rotary_stepper", "rad in [-1.5, 1.5]"),
        ("P3.distance", "linear_stepper", "m in [0, 0.2]"),
    ):
        assert re.search(rf"/\* {re.escape(name)}: {kind}, {re.escape(bounds)}", header), name
