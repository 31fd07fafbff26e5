"""Kinematics of every example, checked against independent math.

FK∘IK round trips on random reachable targets (drawn without the IK under test), the
Jacobian against finite differences, and closed forms: the delta's published inverse
kinematics, Stewart and cable legs as |p + R·b_i - a_i|, the five-bar as a circle
intersection, the UR5 against its Denavit–Hartenberg product.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.robots import ROBOTS, analysis, controller_module, random_configurations

ROUND_TRIP = ROBOTS
TARGETS = 200

# The cable robot's winches (examples/cable_robot.mperl).
CABLE_CORNERS = [(1, 1, 2), (-1, 1, 2), (-1, -1, 2), (1, -1, 2), (1, 1, 0), (-1, 1, 0)]
CABLE_CORNERS += [(-1, -1, 0), (1, -1, 0)]


def cable_end(corner) -> np.ndarray:
    """Where the cable from the winch at ``corner`` meets the 0.2 m platform, in platform
    coordinates: an upper cable on the bottom face's corner beneath it, a lower one on the
    top face's corner across in x."""
    sx, sy, sz = np.sign(np.array(corner, dtype=float) - np.array([0, 0, 1.0]))
    return 0.1 * (np.array([sx, sy, -sz]) if sz > 0 else np.array([-sx, sy, -sz]))


def _target(robot_module, kin, x, task):
    T = kin.pose(x)
    return T[:3, 3].copy() if task == "position" else T


@pytest.mark.parametrize("stem", ROUND_TRIP)
def test_round_trip(stem):
    """inverse() of a reachable target, then forward(): back on the target, within limits."""
    a = analysis(stem)
    mod = controller_module(stem)
    kin, configs = random_configurations(stem, TARGETS, seed=1)
    assert len(configs) == TARGETS
    failures = []
    for x in configs:
        robot = mod.Robot()
        target = _target(mod, kin, x, a.mobility.task)
        try:
            q = robot.inverse(target)
        except mod.Unreachable as e:
            failures.append(f"unreachable {e}")
            continue
        for name, value in q.items():
            lo, hi = robot.limits[name]
            assert lo - 1e-12 <= value <= hi + 1e-12, (name, value)
        pose = robot.forward(q)
        if target.shape == (3,):
            err = np.linalg.norm(pose[:3, 3] - target)
        else:
            cos = np.clip((np.trace(pose[:3, :3].T @ target[:3, :3]) - 1) / 2, -1, 1)
            err = max(np.linalg.norm(pose[:3, 3] - target[:3, 3]), math.acos(cos))
        if err > 1e-6:
            failures.append(f"error {err:.3g}")
    assert not failures, f"{len(failures)}/{TARGETS}: {failures[:5]}"


@pytest.mark.parametrize("stem", ROUND_TRIP)
def test_jacobian_matches_finite_differences(stem):
    """Central differences of forward(); only the task rows where the orientation is free
    (a passive tip joint's angle is not set by the actuators)."""
    mod = controller_module(stem)
    task = analysis(stem).mobility.task
    robot = mod.Robot()
    q0 = robot.configuration
    J = robot.jacobian(q0)
    h = 1e-5
    checked = 0
    for k, name in enumerate(robot.actuators):
        lo, hi = robot.limits[name]
        plus, minus = dict(q0), dict(q0)
        plus[name] = min(q0[name] + h, hi)
        minus[name] = max(q0[name] - h, lo)
        try:
            Tp, Tm = robot.forward(plus), robot.forward(minus)
        except mod.AssemblyError:
            continue  # redundantly actuated: one cable cannot change length alone
        d = plus[name] - minus[name]
        dp = (Tp[:3, 3] - Tm[:3, 3]) / d
        dR = (Tp[:3, :3] - Tm[:3, :3]) / d @ robot.pose[:3, :3].T
        w = np.array([dR[2, 1], dR[0, 2], dR[1, 0]])
        np.testing.assert_allclose(J[:3, k], dp, rtol=1e-5, atol=2e-5)
        if task == "pose":
            np.testing.assert_allclose(J[3:, k], w, rtol=1e-5, atol=2e-5)
        checked += 1
    assert checked == len(robot.actuators) or stem == "cable_robot"


def test_cable_jacobian_is_the_least_squares_velocity_map():
    """Redundant actuation (8 cables, 6 freedoms): ``jacobian`` is the least-squares map
    from cable rates to the platform twist, ``pinv(A)``, where ``A``'s rows are the cable
    directions ``u_i`` and moments ``(R·b_i) × u_i`` from the geometry written here; so the
    rates of any twist map back to it, and rates that fit no motion to the best fit."""
    mod = controller_module("cable_robot")
    robot = mod.Robot()
    rng = np.random.default_rng(8)
    for _ in range(3):
        p = np.array([0, 0, 1.0]) + rng.uniform(-0.3, 0.3, 3)
        T = mod.pose_matrix(p, rng.uniform(-0.2, 0.2, 3))
        q = robot.inverse(T)
        A = []
        for c in CABLE_CORNERS:
            arm = T[:3, :3] @ cable_end(c)
            u = p + arm - np.array(c)
            u /= np.linalg.norm(u)
            A.append(np.concatenate([u, np.cross(arm, u)]))
        A = np.array(A)
        J = robot.jacobian(q)
        assert J.shape == (6, 8)
        np.testing.assert_allclose(J, np.linalg.pinv(A), atol=1e-8)
        twist = rng.normal(size=6)
        np.testing.assert_allclose(J @ (A @ twist), twist, atol=1e-8)


# --------------------------------------------------------------------------- closed forms
def test_gough_stewart_leg_lengths():
    mod = controller_module("gough_stewart")
    robot = mod.Robot()
    base = [-15, 15, 105, 135, 225, 255]
    plat = [-45, 45, 75, 165, 195, 285]
    a = [
        np.array([0.5 * math.cos(math.radians(t)), 0.5 * math.sin(math.radians(t)), 0])
        for t in base
    ]
    b = [
        np.array([0.3 * math.cos(math.radians(t)), 0.3 * math.sin(math.radians(t)), 0])
        for t in plat
    ]
    rng = np.random.default_rng(3)
    for _ in range(20):
        p = np.array([0, 0, 0.8]) + rng.uniform(-0.1, 0.1, 3)
        rpy = rng.uniform(-0.15, 0.15, 3)
        T = mod.pose_matrix(p, rpy)
        q = robot.inverse(T)
        for i in range(6):
            expected = np.linalg.norm(p + T[:3, :3] @ b[i] - a[i])
            assert q[f"Leg{i + 1}.Prismatic1.x"] == pytest.approx(expected, abs=1e-8)


def test_cable_lengths():
    mod = controller_module("cable_robot")
    robot = mod.Robot()
    rng = np.random.default_rng(4)
    for _ in range(20):
        p = np.array([0, 0, 1.0]) + rng.uniform(-0.4, 0.4, 3)
        T = mod.pose_matrix(p, rng.uniform(-0.2, 0.2, 3))
        q = robot.inverse(T)
        for i, c in enumerate(CABLE_CORNERS):
            b = cable_end(c)
            expected = np.linalg.norm(p + T[:3, :3] @ b - np.array(c))
            assert q[f"C{i + 1}.length"] == pytest.approx(expected, abs=1e-8)


def delta_closed_form(p, phi, r_base=0.2, r_plat=0.05, upper=0.3, fore=0.6):
    """The classic delta inverse kinematics: each arm's angle from a circle–sphere
    intersection in the arm's vertical plane (both solutions)."""
    c, s = math.cos(phi), math.sin(phi)
    x = c * p[0] + s * p[1] - (r_base - r_plat)
    y = -s * p[0] + c * p[1]
    z = p[2]
    # (x - U cos t)^2 + y^2 + (z + U sin t)^2 = F^2
    A, B = -2 * x * upper, 2 * z * upper
    C = fore**2 - x * x - y * y - z * z - upper**2
    r = math.hypot(A, B)
    base = math.atan2(B, A)
    d = math.acos(max(-1.0, min(1.0, C / r)))
    return base + d, base - d


def test_delta_against_closed_form():
    mod = controller_module("delta")
    robot = mod.Robot()
    rng = np.random.default_rng(5)
    phis = [0, 2 * math.pi / 3, -2 * math.pi / 3]
    for _ in range(30):
        p = np.array([0, 0, -0.55]) + rng.uniform(-0.12, 0.12, 3)
        q = robot.inverse(p)
        for i, phi in enumerate(phis):
            sols = delta_closed_form(p, phi)
            got = q[f"M{i + 1}.pitch"]
            assert min(abs(math.remainder(got - s, 2 * math.pi)) for s in sols) < 1e-7


def test_five_bar_against_circle_intersection():
    mod = controller_module("dual_scara")
    robot = mod.Robot()
    rng = np.random.default_rng(6)
    for _ in range(30):
        p = np.array([1.0, 1.2, 0.0]) + np.append(rng.uniform(-0.3, 0.3, 2), 0)
        q = robot.inverse(p)
        for name, base, yaw in (("R0.yaw", (0, 0), 0.0), ("Arm2.R0.yaw", (2, 0), math.pi)):
            dx, dy = p[0] - base[0], p[1] - base[1]
            d = math.hypot(dx, dy)
            heading = math.atan2(dy, dx) - yaw
            sols = [heading + math.acos(d / 2), heading - math.acos(d / 2)]
            assert min(abs(math.remainder(q[name] - s, 2 * math.pi)) for s in sols) < 1e-7


def ur5_dh(q):
    d = [0.089159, 0, 0, 0.10915, 0.09465, 0.0823]
    a = [0, -0.425, -0.39225, 0, 0, 0]
    alpha = [math.pi / 2, 0, 0, math.pi / 2, -math.pi / 2, 0]
    T = np.eye(4)
    for i in range(6):
        ct, st = math.cos(q[i]), math.sin(q[i])
        ca, sa = math.cos(alpha[i]), math.sin(alpha[i])
        T = T @ np.array(
            [
                [ct, -st * ca, st * sa, a[i] * ct],
                [st, ct * ca, -ct * sa, a[i] * st],
                [0, sa, ca, d[i]],
                [0, 0, 0, 1],
            ]
        )
    return T


def test_arm6_forward_is_the_dh_product():
    mod = controller_module("arm6")
    robot = mod.Robot()
    rng = np.random.default_rng(7)
    for _ in range(50):
        q = rng.uniform(-math.pi, math.pi, 6)
        T = robot.forward({f"J{i + 1}.yaw": q[i] for i in range(6)})
        np.testing.assert_allclose(T, ur5_dh(q), atol=1e-12)


def test_unreachable_is_reported_not_approximated():
    mod = controller_module("dual_scara")
    robot = mod.Robot()
    with pytest.raises(mod.Unreachable) as info:
        robot.inverse((5.0, 5.0, 0.0))
    assert info.value.residual > 1


def test_stewart_mirror_pose_is_another_assembly_mode():
    """The home pose mirrored through the base plane has the same six leg lengths (the base
    and platform points lie in their planes), so the motors cannot tell the two apart:
    from home, those lengths give home back, and the mirror pose is not reachable from here."""
    mod = controller_module("gough_stewart")
    robot = mod.Robot()
    kin = robot.kinematics
    T = kin.pose(robot.joint_values)
    M = np.diag([1.0, 1.0, -1.0])
    mirror = T.copy()
    mirror[:3, :3], mirror[:3, 3] = M @ T[:3, :3] @ M, M @ T[:3, 3]
    act = kin.legs.actuators
    for leg in kin.legs.legs:  # the premise: points in their planes
        assert abs(leg["M0"][2][3]) < 1e-12 and abs(leg["G"][2][3]) < 1e-12
    mirrored = np.array(
        [
            np.linalg.norm(mirror[:3, :3] @ g + mirror[:3, 3] - o)
            for g, o in zip(kin.legs.g, kin.legs.o0)
        ]
    )
    assert np.allclose(mirrored, robot.joint_values[act], atol=1e-12)
    with pytest.raises(mod.Unreachable, match="across a singularity"):
        robot.inverse(mirror)  # (its legs' Jacobian has the other sign)
    np.testing.assert_allclose(robot.forward(robot.inverse(T)), T, atol=1e-9)


def test_limit_error_and_no_half_move():
    mod = controller_module("single_scara")
    robot = mod.Robot()
    before = robot.state
    with pytest.raises(mod.LimitError):
        robot.actuate({"R0.yaw": 2.0, "R1.yaw": 0.0, "Z.z": 0.0})
    assert robot.state == before


def test_inverse_prefers_nearest_solution():
    """Two elbow solutions reach the point; the one nearer the current state is returned."""
    mod = controller_module("single_scara")
    robot = mod.Robot()
    robot.move((0.6, 0.3, -0.05))
    q = robot.inverse((0.62, 0.28, -0.05))
    assert abs(q["R1.yaw"] - robot.configuration["R1.yaw"]) < 0.2


@pytest.mark.parametrize("stem", ["single_scara", "dual_scara", "arm6"])
def test_ccd_solver_round_trip(stem):
    """The selectable cyclic-coordinate-descent solver reaches the same targets."""
    a = analysis(stem)
    mod = controller_module(stem)
    kin, configs = random_configurations(stem, 10, seed=9)
    for x in configs:
        robot = mod.Robot(solver="ccd")
        target = _target(mod, kin, x, a.mobility.task)
        pose = robot.forward(robot.inverse(target))
        want = target if target.shape == (3,) else target[:3, 3]
        assert np.linalg.norm(pose[:3, 3] - want) < 1e-6


def test_unknown_solver_is_refused():
    mod = controller_module("single_scara")
    with pytest.raises(ValueError):
        mod.Robot(solver="newton")


def test_planar_3rpr_leg_lengths():
    """Closed-form planar legs: each length is the distance from its ground pivot to its
    platform pivot, |p + R·b_i - a_i|."""
    mod = controller_module("planar_3rpr")
    robot = mod.Robot()
    anchors = [np.array([0.0, 0, 0]), np.array([1.2, 0, 0]), np.array([0.6, 1.0, 0])]
    pivots = [
        0.2 * np.array([math.cos(t), math.sin(t), 0])
        for t in (0, 2 * math.pi / 3, -2 * math.pi / 3)
    ]
    rng = np.random.default_rng(8)
    for _ in range(20):
        p = np.array([0.6, 0.4, 0]) + np.append(rng.uniform(-0.1, 0.1, 2), 0)
        T = mod.pose_matrix(p, (0, 0, rng.uniform(-0.3, 0.3)))
        q = robot.inverse(T)
        for i in range(3):
            expected = np.linalg.norm(p + T[:3, :3] @ pivots[i] - anchors[i])
            assert q[f"Leg{i + 1}.Prismatic1.x"] == pytest.approx(expected, abs=1e-9)


SENSED_TIP = """
R0 = Revolute(yaw in (-pi/2, pi/2), actuated)
R1 = Revolute(yaw in (-2.5, 2.5), actuated)
W = Revolute(yaw in (-pi, pi), sensed)
Arm = R0 -> Beam(length=0.4) -> R1 -> Beam(length=0.3) -> W -> Link(x=0.05)
Anchor(R0, (0, 0, 0.2))
EndEffector(W)
Home(W, (0.5, 0.2, 0.2))
"""


def test_joints_no_motor_steers_are_not_used_to_reach_a_target(tmp_path):
    """A sensed/passive joint tied to nothing cannot be set by the motors: a pose that only
    it could reach is Unreachable, not 'solved' with it (and forward would miss it)."""
    from mperl_compiler import pipeline
    from mperl_compiler.frontend import load
    from tests.robots import import_controller

    a = pipeline.analyse(load("sensed_tip.mperl", SENSED_TIP), {})
    mod = import_controller(a, str(tmp_path), "sensed")
    robot = mod.Robot()
    T = robot.forward({"R0.yaw": 0.3, "R1.yaw": 1.0})
    turned = T.copy()
    turned[:3, :3] = mod.pose_matrix((0, 0, 0), (0, 0, 2.0))[:3, :3] @ T[:3, :3]
    with pytest.raises(mod.Unreachable):
        robot.inverse(turned)
    q = robot.inverse(T)
    np.testing.assert_allclose(robot.forward(q), T, atol=1e-9)


def test_underactuated_arm_does_not_pretend(tmp_path):
    from mperl_compiler import pipeline
    from mperl_compiler.frontend import load
    from tests.robots import import_controller

    text = (
        "R0 = Revolute(yaw in (-pi, pi), actuated)\nR1 = Revolute()\n"
        "A = R0 -> Beam(length=1) -> R1 -> Beam(length=1)\nAnchor(R0, (0, 0, 0))\n"
        "EndEffector(A.tail)\n"
    )
    a = pipeline.analyse(load("underact.mperl", text), {"allow_underactuated": True})
    mod = import_controller(a, str(tmp_path), "underact")
    with pytest.raises(mod.Unreachable, match="the mechanism is underactuated"):
        mod.Robot().inverse((1.5, 0.5, 0.0))


@pytest.mark.parametrize("stem", ["gough_stewart", "planar_3rpr", "cable_robot"])
def test_forward_pose_is_the_pose_follow_reaches(stem):
    """``Robot.forward`` skips solving every leg angle where none can leave its limits: the
    pose and the verdict must be ``follow``'s, reachable actuator values or not."""
    robot = controller_module(stem).Robot()
    kin, x0 = robot.kinematics, robot.joint_values
    assert kin.legs.free
    rng = np.random.default_rng(8)
    verdicts = set()
    for k in range(40):
        target = x0.copy()
        target[kin.actuated] = rng.uniform(kin.lo[kin.actuated], kin.hi[kin.actuated])
        if k % 2:  # the lengths of a pose near home (a redundant robot's random ones fit none)
            near = kin.pose(x0)
            near[:2, 3] += rng.uniform(-0.05, 0.05, 2)  # in the plane of a planar robot
            target = kin.legs.solve(near, x0)
        T, _, ok = kin.forward_pose(x0, target, rng)
        y, _, ok_follow = kin.follow(x0, target, rng)
        assert ok == ok_follow
        if ok:
            assert np.max(np.abs(T - kin.pose(y))) < 1e-12
        verdicts.add(ok)
    assert verdicts == {True, False}  # both kinds of values were tried
