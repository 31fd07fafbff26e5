"""Crank legs (a motor turning a crank that carries a fixed-length rod to the platform) on
robots that are not examples: they are recognised from the frames, solved in closed form,
checked against independent geometry, and left to the numeric solver where the platform
turns (their forward kinematics assumes it does not)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.frontend import load
from mperl_compiler.model.closed_form import crank_legs
from mperl_compiler.runtime.kinematics import Kinematics
from tests.robots import import_controller

DELTA = """
Top = Link()
M1 = Revolute(pitch in (-0.8, 1.5), actuated)
M2 = Revolute(pitch in (-0.8, 1.5), actuated)
M3 = Revolute(pitch in (-0.8, 1.5), actuated)
Leg1 = M1 -> Beam(length=0.25) -> Revolute(pitch) -> Parallelogram(length=0.5) -> Link(x=-0.04) -> Top
Leg2 = M2 -> Beam(length=0.25) -> Revolute(pitch) -> Parallelogram(length=0.5) -> Link(x=-0.04, yaw=-2*pi/3) -> Top
Leg3 = M3 -> Beam(length=0.25) -> Revolute(pitch) -> Parallelogram(length=0.5) -> Link(x=-0.04, yaw=2*pi/3) -> Top
Anchor(M1, (0.15, 0, 0.1))
Anchor(M2, (0.15*cos(2*pi/3), 0.15*sin(2*pi/3), 0.1), rpy=(0, 0, 2*pi/3))
Anchor(M3, (0.15*cos(2*pi/3), -0.15*sin(2*pi/3), 0.1), rpy=(0, 0, -2*pi/3))
EndEffector(Top)
Home(Top, (0, 0, -0.35))
"""

FIVE_BAR = """
B0 = Beam(length=0.8)
B1 = Beam(length=1.1)
C0 = Beam(length=0.9)
C1 = Beam(length=1.0)
R0 = Revolute(yaw in (-pi, pi), actuated)
S0 = Revolute(yaw in (-pi, pi), actuated)
Tip = Revolute()
Arm1 = R0 -> B0 -> Revolute() -> B1 -> Tip
Arm2 = S0 -> C0 -> Revolute() -> C1 -> Tip
Anchor(R0, (0, 0, 0))
Anchor(S0, (1.5, 0, 0), rpy=(0, 0, pi))
EndEffector(Tip)
Home(Tip, (0.7, 1.2, 0))
"""

# Three cranks with hinged rods to a triangular platform that turns as it moves (3-RRR).
PLANAR_3RRR = """
Top = Link()
Leg1 = Revolute(yaw in (-pi, pi), actuated) -> Beam(length=0.5) -> Revolute() -> Beam(length=0.5) -> Revolute() -> Link(x=-0.15) -> Top
Leg2 = Revolute(yaw in (-pi, pi), actuated) -> Beam(length=0.5) -> Revolute() -> Beam(length=0.5) -> Revolute() -> Link(x=-0.15, yaw=2*pi/3) -> Top
Leg3 = Revolute(yaw in (-pi, pi), actuated) -> Beam(length=0.5) -> Revolute() -> Beam(length=0.5) -> Revolute() -> Link(x=-0.15, yaw=-2*pi/3) -> Top
Anchor(Leg1.head, (0, 0, 0))
Anchor(Leg2.head, (1.2, 0, 0), rpy=(0, 0, 2*pi/3))
Anchor(Leg3.head, (0.6, 1.0, 0), rpy=(0, 0, -2*pi/3))
EndEffector(Top)
Home(Top, (0.6, 0.35, 0), rpy=(0, 0, 0))
"""


def _compile(tmp_path, name: str, text: str):
    a = pipeline.analyse(load(f"{name}.mperl", text), {})
    return a, import_controller(a, str(tmp_path), name)


def _targets(a, count: int, seed: int, spread: float):
    """Reachable targets drawn with the numeric closure solver alone (no crank code): the
    home configuration perturbed and projected back onto the closures, in home's mode."""
    runtime = {k: v for k, v in a.runtime.items() if k != "cranks"}
    kin = Kinematics(runtime)
    rng = np.random.default_rng(seed)
    span = np.where(np.isfinite(kin.hi - kin.lo), kin.hi - kin.lo, 2.0)
    out = []
    while len(out) < count:
        x = a.home.copy()
        x[kin.solvable] += rng.uniform(-0.5, 0.5, kin.solvable.size) * spread * span[kin.solvable]
        x, ok = kin.project(np.clip(x, kin.lo, kin.hi))
        if not ok or kin.min_singular_value(x) < 1e-2:
            continue
        start = a.home.copy()
        start[kin.actuated] = x[kin.actuated]
        y, _, ok = kin.follow(a.home, start, rng)
        if ok and kin.same_task_pose(kin.pose(y), kin.pose(x)):
            out.append(x)
    return kin, out


def _delta_closed_form(p, phi, R=0.15, r=0.04, upper=0.25, fore=0.5, z0=0.1):
    """Textbook delta IK for one arm (arm plane at angle ``phi``): the elbow circle about the
    motor axis meets the sphere of radius ``fore`` about the wrist point."""
    c, s = math.cos(phi), math.sin(phi)
    x = c * p[0] + s * p[1] + r - R  # wrist relative to the motor, in the arm's plane frame
    y = -s * p[0] + c * p[1]
    z = p[2] - z0
    # elbow = (upper·cos θ, 0, -upper·sin θ) for pitch θ (rotation about y turns x down)
    k = (x * x + y * y + z * z + upper * upper - fore * fore) / (2 * upper)
    rho = math.hypot(x, z)
    base = math.atan2(-z, x)
    half = math.acos(k / rho)
    return base + half, base - half


def test_a_delta_of_other_dimensions_is_solved_by_its_cranks(tmp_path):
    a, mod = _compile(tmp_path, "delta2", DELTA)
    assert "cranks" in a.runtime
    assert [leg["shape"]["kind"] for leg in a.runtime["cranks"]["legs"]] == ["parallelogram"] * 3
    kin, configs = _targets(a, 40, seed=3, spread=0.4)
    phis = [0.0, 2 * math.pi / 3, -2 * math.pi / 3]
    for x in configs:
        robot = mod.Robot()
        p = kin.pose(x)[:3, 3]
        q = robot.inverse(p)
        assert np.linalg.norm(robot.forward(q)[:3, 3] - p) < 1e-8
        for i, phi in enumerate(phis):
            got = q[f"M{i + 1}.pitch"]
            sols = _delta_closed_form(p, phi)
            assert min(abs(math.remainder(got - s, 2 * math.pi)) for s in sols) < 1e-7


def test_an_unequal_five_bar_against_circle_intersections(tmp_path):
    a, mod = _compile(tmp_path, "fivebar2", FIVE_BAR)
    assert "cranks" in a.runtime
    kin, configs = _targets(a, 40, seed=4, spread=0.3)
    for x in configs:
        robot = mod.Robot()
        p = kin.pose(x)[:3, 3]
        q = robot.inverse(p)
        assert np.linalg.norm(robot.forward(q)[:3, 3] - p) < 1e-8
        for name, base, yaw, l0, l1 in (
            ("R0.yaw", (0, 0), 0.0, 0.8, 1.1),
            ("S0.yaw", (1.5, 0), math.pi, 0.9, 1.0),
        ):
            dx, dy = p[0] - base[0], p[1] - base[1]
            d = math.hypot(dx, dy)
            heading = math.atan2(dy, dx) - yaw
            # law of cosines: the shoulder angle between the tip direction and the upper arm
            inner = math.acos((l0 * l0 + d * d - l1 * l1) / (2 * l0 * d))
            sols = [heading + inner, heading - inner]
            assert min(abs(math.remainder(q[name] - s, 2 * math.pi)) for s in sols) < 1e-7


def test_a_pose_target_fixes_the_orientation_too(tmp_path):
    """A 4x4 target fixes both (CONTRACT §4): on a five-bar, whose pen turns with the arms,
    the pose the pen has at a point is reached, a turned or tilted one is ``Unreachable``
    (the crank legs solve the position; the orientation must not be dropped), one by one and
    in ``inverse_many``."""
    a, mod = _compile(tmp_path, "fivebar2", FIVE_BAR)
    kin, configs = _targets(a, 3, seed=6, spread=0.3)
    robot = mod.Robot()
    for x in configs:
        T = robot.forward(robot.inverse(kin.pose(x)[:3, 3]))  # (the tip's idle turn: home's)
        q = robot.inverse(T)
        assert np.max(np.abs(robot.forward(q) - T)) < 1e-8
        for turn in ((0.0, 0.0, 0.3), (0.4, 0.0, 0.0)):
            wrong = T.copy()
            wrong[:3, :3] = mod.axis_angle_matrix(np.array(turn)) @ T[:3, :3]
            with pytest.raises(mod.Unreachable):
                robot.inverse(wrong)
            _, reached = robot.inverse_many([wrong, T])
            assert reached.tolist() == [False, True]


def test_a_turning_platform_is_left_to_the_numeric_solver(tmp_path):
    """A 3-RRR's platform turns as it translates: Newton on its position alone would be
    wrong, so the compiler does not use crank legs there, and IK still round-trips."""
    a, mod = _compile(tmp_path, "rrr3", PLANAR_3RRR)
    assert crank_legs(a.controller.core) is not None  # the legs have the shape ...
    assert "cranks" not in a.runtime  # ... but the platform turns
    kin, configs = _targets(a, 10, seed=5, spread=0.2)
    for x in configs:
        robot = mod.Robot()
        T = kin.pose(x)
        target = T[:3, 3].copy() if len(a.runtime["task_rows"]) == 3 else T
        q = robot.inverse(target)
        pose = robot.forward(q)
        assert np.max(np.abs((pose[:3, 3] - T[:3, 3]))) < 1e-7


@pytest.mark.parametrize("text", [DELTA, FIVE_BAR])
def test_crank_and_numeric_forward_kinematics_agree(tmp_path, text):
    """forward() through the cranks against the generic closure solver from the same state."""
    a, mod = _compile(tmp_path, "agree", text)
    kin, configs = _targets(a, 15, seed=6, spread=0.3)
    for x in configs:
        robot = mod.Robot()
        pose = robot.forward({n: x[kin.index[n]] for n in robot.actuators})
        assert np.max(np.abs(pose[:3, 3] - kin.pose(x)[:3, 3])) < 1e-8


@pytest.mark.parametrize("name,text", [("delta_v", DELTA), ("fivebar_v", FIVE_BAR)])
def test_crank_angles_alone_agree_with_the_full_solve(tmp_path, name, text):
    """Where every leg joint turns freely and each elbow hinge is parallel to its crank,
    ``inverse`` of a point computes the crank angles and checks what the joints need without
    solving them (``actuator_values``): on 1500 random points (and, for the delta, platforms
    tilted by 1e-6 or 0.1 rad; for the five-bar, points off its plane) it refuses exactly
    where the full closed-form solve does, and otherwise gives its angles."""
    a, mod = _compile(tmp_path, name, text)
    legs = mod.Robot().kinematics.legs
    assert legs.values_suffice
    x0 = a.home
    home = mod.Robot().pose
    rng = np.random.default_rng(5)
    answered = 0
    for k in range(1500):
        T = home.copy()
        T[:3, 3] += rng.normal(size=3) * 0.12
        if name == "fivebar_v" and k % 3:
            T[2, 3] = 0.0 if k % 3 == 1 else 1e-6
        if name == "delta_v" and k % 3 == 0:
            tilt = rng.normal(size=3) * (1e-6 if k % 2 else 0.1)
            T[:3, :3] = mod.axis_angle_matrix(tilt) @ home[:3, :3]
        full = legs.solve(T, x0)
        alone, _ = legs.actuator_values(T, x0)
        assert (full is None) == (alone is None)
        if full is not None:
            answered += 1
            assert np.max(np.abs(full[legs.actuators] - alone)) < 1e-12
    assert answered > 300


def _finite_difference_sign(f, n: int, h: float = 1e-6) -> float:
    """The sign of det of f's Jacobian (n x n) by central differences."""
    J = np.array([(f(h * e) - f(-h * e)) / (2 * h) for e in np.eye(n)]).T
    return float(np.sign(np.linalg.det(J)))


def test_sides_are_the_sign_of_the_rods_jacobian(tmp_path):
    """``sides`` (which side of the legs' singularities a configuration is on) against the
    determinant of the rod lengths' derivative by the platform position, by finite
    differences of |p + R·g − elbow| (the elbows from the crank geometry written here)."""
    a, mod = _compile(tmp_path, "delta_s", DELTA)
    robot = mod.Robot()
    legs, kin = robot.kinematics.legs, robot.kinematics
    home = robot.pose
    phis = [0.0, 2 * math.pi / 3, -2 * math.pi / 3]
    rng = np.random.default_rng(2)
    seen = set()
    for _ in range(60):
        p = home[:3, 3] + rng.normal(size=3) * 0.15
        theta = rng.uniform(-0.8, 1.5, 3)
        elbows = []
        for phi, t in zip(phis, theta):  # motor at 0.15 m, arm 0.25 m pitched by t
            c, s = math.cos(phi), math.sin(phi)
            reach = 0.15 + 0.25 * math.cos(t)
            elbows.append((c * reach, s * reach, 0.1 - 0.25 * math.sin(t)))
        grip = [(0.04 * math.cos(phi), 0.04 * math.sin(phi), 0.0) for phi in phis]  # rod ends
        elbows, grip = np.array(elbows), np.array(grip)

        def lengths(dp, p=p, elbows=elbows, grip=grip):
            return np.linalg.norm(p + dp + grip - elbows, axis=1)

        T = home.copy()
        T[:3, 3] = p
        side = legs.sides(T[None], theta[None])[0]
        expected = _finite_difference_sign(lengths, 3)
        assert side == expected
        assert legs.side(T, theta) == side  # one configuration, plain floats
        seen.add(side)
    assert seen == {-1.0, 1.0}
    assert kin.legs.sides(home[None], a.home[None, legs.actuators])[0] != 0.0


def test_a_point_across_the_deltas_singularity_is_refused(tmp_path):
    """The platform point mirrored through the plane of its rods' sphere centres has the
    same crank angles as home (the same three distances), but the motors cannot move the
    platform there: ``forward`` of those angles gives home back, so ``inverse`` refuses the
    mirrored point rather than answer with them."""
    a, mod = _compile(tmp_path, "delta_m", DELTA)
    robot = mod.Robot()
    legs = robot.kinematics.legs
    home = robot.pose
    theta = a.home[legs.actuators]
    centres = legs.elbows(theta[None])[0] - legs.g @ home[:3, :3].T
    normal = np.cross(centres[1] - centres[0], centres[2] - centres[0])
    normal /= np.linalg.norm(normal)
    p = home[:3, 3]
    mirrored = p - 2 * np.dot(p - centres[0], normal) * normal
    rods = np.linalg.norm(mirrored + legs.g @ home[:3, :3].T - legs.elbows(theta[None])[0], axis=1)
    np.testing.assert_allclose(rods, legs.rod, atol=1e-9)  # the premise: the same angles fit
    np.testing.assert_allclose(robot.forward(dict(zip(robot.actuators, theta))), home, atol=1e-9)
    with pytest.raises(mod.Unreachable):
        robot.inverse(mirrored)


def test_a_five_bars_sides_are_the_sign_of_its_rods_jacobian(tmp_path):
    """The five-bar's two rods meet in the pen point, in the plane square to the cranks:
    ``sides`` against the determinant of the rod lengths' derivative along that plane's
    two directions (``side_basis``), by finite differences of |p − elbow| with the elbows
    worked out here from the source's numbers."""
    a, mod = _compile(tmp_path, "fivebar_s", FIVE_BAR)
    robot = mod.Robot()
    legs = robot.kinematics.legs
    e1, e2 = legs.side_basis.T
    rng = np.random.default_rng(6)
    seen = set()
    for _ in range(60):
        p = np.array([rng.uniform(0.0, 1.5), rng.uniform(-1.0, 1.5), 0.0])
        theta = rng.uniform(-math.pi, math.pi, 2)
        elbows = np.array(
            [
                (0.8 * math.cos(theta[0]), 0.8 * math.sin(theta[0]), 0.0),
                (1.5 - 0.9 * math.cos(theta[1]), -0.9 * math.sin(theta[1]), 0.0),
            ]
        )

        def lengths(d, p=p, elbows=elbows):
            return np.linalg.norm(p + d[0] * e1 + d[1] * e2 - elbows, axis=1)

        T = robot.pose.copy()
        T[:3, 3] = p
        side = legs.sides(T[None], theta[None])[0]
        assert side == _finite_difference_sign(lengths, 2)
        assert legs.side(T, theta) == side
        seen.add(side)
    assert seen == {-1.0, 1.0}
