"""Robots from outside the examples, written as users write them (issue 14, item 5).

* A planar cable robot on a table (a passive x-y-turn leg carries the platform, four cables
  pull it): forward, inverse and moves against the cable lengths worked out by hand, and its
  distance to a singularity against the least-squares velocity map of those lengths.
* A five-joint arm asked for full poses: refused with the reason, reachable ones still
  reached.
* URDF habits: the messages' suggestions compile to the joint the URDF meant.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.diagnostics import SourceError, SourceErrors
from mperl_compiler.frontend import load

from ..robots import import_controller


def controller_from_source(name: str, text: str, folder):
    """Analyse ``text`` as ``<name>.mperl`` and import its generated controller."""
    return import_controller(
        pipeline.analyse(load(f"{name}.mperl", text), {}), str(folder), "hostile"
    )


TABLE = """\
Px = Prismatic(x in (-1, 1))
Py = Prismatic(y in (-1, 1))
Turn = Revolute(yaw in (-pi, pi))
Top = Link()
Table = Px -> Py -> Turn -> Top
C1 = Cable(length in (0.1, 3), actuated)
C2 = Cable(length in (0.1, 3), actuated)
C3 = Cable(length in (0.1, 3), actuated)
C4 = Cable(length in (0.1, 3), actuated)
Leg1 = C1 -> Link(x=-0.1) -> Top
Leg2 = C2 -> Link(y=-0.1) -> Top
Leg3 = C3 -> Link(x=0.1) -> Top
Leg4 = C4 -> Link(y=0.1) -> Top
Anchor(Px, (0, 0, 0))
Anchor(C1, (1, 1, 0))
Anchor(C2, (-1, 1, 0))
Anchor(C3, (-1, -1, 0))
Anchor(C4, (1, -1, 0))
EndEffector(Top)
Home(Top, (0, 0, 0), rpy=(0, 0, 0))
"""
ANCHORS = np.array([[1, 1, 0], [-1, 1, 0], [-1, -1, 0], [1, -1, 0]], float)
# Leg k ends where its Link -> Top starts: at minus the Link's offset in the platform's frame
# (edge midpoints, turned 45 degrees from the corners: no mirror assembly, no free spin).
ATTACH = np.array([[0.1, 0, 0], [0, 0.1, 0], [-0.1, 0, 0], [0, -0.1, 0]], float)


def planar_pose(x: float, y: float, turn: float) -> np.ndarray:
    T = np.eye(4)
    c, s = math.cos(turn), math.sin(turn)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:2, 3] = (x, y)
    return T


def cable_lengths(x: float, y: float, turn: float) -> np.ndarray:
    T = planar_pose(x, y, turn)
    ends = ATTACH @ T[:3, :3].T + T[:3, 3]
    return np.linalg.norm(ends - ANCHORS, axis=1)


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    return controller_from_source("table_robot", TABLE, tmp_path_factory.mktemp("table"))


def test_the_table_robot_follows_its_cable_lengths(table):
    rng = np.random.default_rng(3)
    for _ in range(8):
        robot = table.Robot()
        pose = rng.uniform([-0.3, -0.3, -0.5], [0.3, 0.3, 0.5])
        lengths = cable_lengths(*pose)
        names = [f"C{k}.length" for k in range(1, 5)]
        assert list(robot.actuators) == names
        # forward of a real pose's lengths: that pose
        reached = robot.forward(dict(zip(names, lengths)))
        assert np.allclose(reached, planar_pose(*pose), atol=1e-7)
        # inverse of the pose: its lengths
        q = robot.inverse(planar_pose(*pose))
        assert np.allclose([q[n] for n in names], lengths, atol=1e-7)
        # ten small moves there
        for k in range(1, 11):
            robot.move(planar_pose(*(pose * k / 10)))
        assert np.allclose(robot.pose, planar_pose(*pose), atol=1e-7)


def test_the_table_robots_distance_to_a_singularity_is_its_velocity_maps(table):
    """The platform moves in x, y and its turn; the four cables' length rates are
    ``A (x', y', turn')``; the velocity map is the least-squares inverse ``A⁺``, whose least of
    three singular values is 1/σ_max(A) -- not 0 (the rows out of the plane, the fourth
    cable)."""
    rng = np.random.default_rng(4)
    robot = table.Robot()
    names = [f"C{k}.length" for k in range(1, 5)]
    for _ in range(5):
        pose = rng.uniform([-0.3, -0.3, -0.5], [0.3, 0.3, 0.5])
        h = 1e-6
        A = np.column_stack(
            [
                (cable_lengths(*(pose + e)) - cable_lengths(*(pose - e))) / (2 * h)
                for e in np.eye(3) * h
            ]
        )
        values = dict(zip(names, cable_lengths(*pose)))
        J = robot.jacobian(values)
        assert np.allclose(J[[0, 1, 5]], np.linalg.pinv(A), atol=1e-5)
        assert np.allclose(J[[2, 3, 4]], 0.0, atol=1e-9)
        msv = robot.min_singular_value(values)
        assert msv > 0.01
        assert msv <= 1.0 / np.linalg.svd(A, compute_uv=False)[0] + 1e-6


ARM5 = """\
J1 = Revolute(yaw in (-pi, pi), actuated)
J2 = Revolute(yaw in (-pi, pi), actuated)
J3 = Revolute(yaw in (-pi, pi), actuated)
J4 = Revolute(yaw in (-pi, pi), actuated)
J5 = Revolute(yaw in (-pi, pi), actuated)
Arm = J1 -> Link(z=0.089159, roll=pi/2) -> J2 -> Link(x=-0.425) -> J3 -> Link(x=-0.39225) -> J4 -> Link(z=0.10915, roll=pi/2) -> J5 -> Link(z=0.09465)
Anchor(J1, (0, 0, 0))
EndEffector(Arm.tail)
"""


def test_a_five_joint_arm_refuses_a_full_pose_it_cannot_take_and_says_why(monkeypatch, tmp_path):
    arm = controller_from_source("arm5", ARM5, tmp_path)
    robot = arm.Robot()
    rng = np.random.default_rng(5)
    calls = []
    solve = robot.kinematics.solve_planned
    monkeypatch.setattr(robot.kinematics, "solve_planned", lambda *a: calls.append(1) or solve(*a))
    for _ in range(3):
        T = np.eye(4)
        T[:3, 3] = rng.uniform(-0.4, 0.4, 3)
        T[:3, :3] = np.linalg.qr(rng.normal(size=(3, 3)))[0] * [1, 1, 1]
        if np.linalg.det(T[:3, :3]) < 0:
            T[:3, 0] *= -1
        calls.clear()
        with pytest.raises(
            arm.Unreachable, match="5 degrees of freedom and a full pose asks for 6"
        ):
            robot.inverse(T)
        assert len(calls) <= 1 + arm.DEFICIENT_RESTARTS  # not 31 starts
    # Poses it can take are still found.
    reached = 0
    for _ in range(20):
        q = dict(zip(robot.actuators, rng.uniform(-2.5, 2.5, 5)))
        try:
            found = robot.inverse(robot.forward(q))
        except arm.Unreachable:
            continue
        assert np.allclose(robot.forward(found), robot.forward(q), atol=1e-6)
        reached += 1
    assert reached >= 19


def _message(text: str) -> str:
    with pytest.raises((SourceError, SourceErrors)) as info:
        load("urdf.mperl", text)
    error = info.value.errors[0] if isinstance(info.value, SourceErrors) else info.value
    return error.message


def _rotation(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


@pytest.mark.parametrize(
    "axis",
    [
        (0, 0, 1),
        (0, 1, 0),
        (1, 0, 0),
        (0, 0, -1),
        (0, -1, 0),
        (-1, 0, 0),
        (1, 1, 0),
        (0.3, -0.2, 0.9),
    ],
)
def test_revolute_axis_turns_about_it(axis):
    """``axis=`` is MPERL now (issue 21): the joint turns about that direction."""
    source = (
        f"R = Revolute(axis=({', '.join(map(str, axis))}), actuated)\n"
        "A = R -> Beam(length=0.2)\nAnchor(R, (0, 0, 0))\nEndEffector(A.tail)\n"
    )
    analysis = pipeline.analyse(load("axis.mperl", source), {"allow_underactuated": True})
    kin = analysis.kinematics()
    (joint,) = [i for i, p in enumerate(analysis.model.variables) if p.role == "actuated"]
    for angle in (0.3, -1.1, 2.0):
        x = analysis.home.copy()
        x[joint] = angle
        assert np.allclose(kin.pose(x)[:3, :3], _rotation(axis, angle), atol=1e-9), axis


def test_urdf_offsets_limits_and_negated_axes_say_what_to_write():
    message = _message("L = Link(xyz=(0.1, 0, 0.2), rpy=(0, 0, 1.57))\n")
    assert message.endswith("write Link(x=0.1, z=0.2, yaw=1.57)")
    message = _message("R = Revolute(actuated, limit=(-1, 2))\n")
    assert "Revolute(yaw in (-1, 2), actuated)" in message
    message = _message("R = Revolute(yaw in (-1, 1), origin=(1, 2, 3))\n")
    assert "Link(x=1, y=2, z=3) -> Revolute(...)" in message
    # a negated axis is MPERL now (issue 21): it turns about -y
    for text in ("R = Revolute(-pitch in (-1, 2), actuated)", "R = Revolute(-pitch, actuated)"):
        source = f"{text}\nA = R -> Beam(length=0.2)\nAnchor(R, (0, 0, 0))\nEndEffector(A.tail)\n"
        analysis = pipeline.analyse(load("negated.mperl", source), {"allow_underactuated": True})
        x = analysis.home.copy()
        (joint,) = [i for i, p in enumerate(analysis.model.variables) if p.role == "actuated"]
        x[joint] = 0.7
        pose = analysis.kinematics().pose(x)[:3, :3]
        assert np.allclose(pose, _rotation((0, -1, 0), 0.7), atol=1e-9)
