"""Distance to a singularity, checked against independent kinematics, and the workspace map.

The UR5 arm is written out here from its Denavit–Hartenberg table and the five-bar from
plane geometry (circle intersections, cross products), not taken from the compiler's model:
the minimum singular value must vanish exactly where that math says the robot is singular,
and nowhere else.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.analysis import workspace
from mperl_compiler.frontend import load
from mperl_compiler.runtime.kinematics import Kinematics
from tests.robots import ROOT, analysis, controller_module, random_configurations

# --------------------------------------------------------------------------- UR5 by DH
UR5_D = [0.089159, 0, 0, 0.10915, 0.09465, 0.0823]
UR5_A = [0, -0.425, -0.39225, 0, 0, 0]
UR5_ALPHA = [math.pi / 2, 0, 0, math.pi / 2, -math.pi / 2, 0]


def ur5_frames(q) -> list[np.ndarray]:
    """World frames 0..6 of the standard DH chain: T_i = Rz(q_i)·Tz(d_i)·Tx(a_i)·Rx(α_i)."""
    T = np.eye(4)
    out = [T]
    for qi, d, a, alpha in zip(q, UR5_D, UR5_A, UR5_ALPHA):
        c, s, ca, sa = math.cos(qi), math.sin(qi), math.cos(alpha), math.sin(alpha)
        A = np.array(
            [[c, -s * ca, s * sa, a * c], [s, c * ca, -c * sa, a * s], [0, sa, ca, d], [0, 0, 0, 1]]
        )
        T = T @ A
        out.append(T)
    return out


def ur5_jacobian(q) -> np.ndarray:
    """Geometric Jacobian (vx vy vz wx wy wz of the flange origin): column i is
    ``z_{i-1} × (p - p_{i-1})`` over ``z_{i-1}``."""
    frames = ur5_frames(q)
    p = frames[-1][:3, 3]
    cols = []
    for T in frames[:-1]:
        z, o = T[:3, 2], T[:3, 3]
        cols.append(np.concatenate([np.cross(z, p - o), z]))
    return np.array(cols).T


def arm6():
    a = analysis("arm6")
    kin = Kinematics(a.runtime)
    return kin, [kin.index[f"J{i}.yaw"] for i in range(1, 7)]


def test_arm6_jacobian_matches_dh():
    kin, idx = arm6()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(-math.pi, math.pi, 6)
        x = np.zeros(kin.n)
        x[idx] = q
        assert np.allclose(kin.pose(x), ur5_frames(q)[-1], atol=1e-12)
        columns = [list(kin.actuated).index(i) for i in idx]  # J1..J6 among the actuators
        assert np.allclose(kin.actuator_jacobian(x)[:, columns], ur5_jacobian(q), atol=1e-12)


@pytest.mark.parametrize("joint", [5, 3], ids=["wrist aligned (J5=0)", "elbow stretched (J3=0)"])
def test_arm6_msv_zero_at_singularities(joint):
    kin, idx = arm6()
    rng = np.random.default_rng(joint)
    for _ in range(5):
        q = rng.uniform(-math.pi, math.pi, 6)
        q[joint - 1] = 0.0
        # The DH Jacobian is rank deficient here (independent of the compiler's model).
        assert abs(np.linalg.det(ur5_jacobian(q))) < 1e-12
        x = np.zeros(kin.n)
        x[idx] = q
        assert kin.min_singular_value(x) < 1e-9


def test_arm6_msv_positive_elsewhere():
    kin, idx = arm6()
    rng = np.random.default_rng(7)
    checked = 0
    while checked < 10:
        q = rng.uniform(-math.pi, math.pi, 6)
        J = ur5_jacobian(q)
        sigma = np.linalg.svd(J, compute_uv=False).min()
        if sigma < 1e-3:  # the third UR5 singularity (wrist centre over the base axis)
            continue
        x = np.zeros(kin.n)
        x[idx] = q
        assert kin.min_singular_value(x) == pytest.approx(sigma, rel=1e-9)
        checked += 1


# --------------------------------------------------------------------------- five-bar
SHOULDER2 = np.array([2.0, 0.0])


def five_bar_state(kin, phi1: float, elbow1: float, phi2_world: float, elbow2: float):
    """The compiler's variables from world angles: arm 1's upper link at ``phi1``, its
    forearm ``elbow1`` further; arm 2 (anchored at (2, 0), turned by π) at ``phi2_world``."""
    x = np.zeros(kin.n)
    x[kin.index["R0.yaw"]] = phi1
    x[kin.index["R1.yaw"]] = elbow1
    x[kin.index["Arm2.R0.yaw"]] = _wrap(phi2_world - math.pi)
    x[kin.index["Arm2.R1.yaw"]] = _wrap(elbow2)
    return x


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _angle(v) -> float:
    return math.atan2(v[1], v[0])


def five_bar_from_points(kin, e1, p, e2):
    """State with elbows ``e1``, ``e2`` and the pen at ``p`` (all in the plane)."""
    phi1, phi2 = _angle(e1), _angle(e2 - SHOULDER2)
    x = five_bar_state(kin, phi1, _wrap(_angle(p - e1) - phi1), phi2, _angle(p - e2) - phi2)
    assert kin.closure_error(x) < 1e-12  # the geometry above is the robot's
    return x


def circle_meet(c1, c2, r=1.0):
    """Both intersections of two circles of radius ``r``."""
    d = np.linalg.norm(c2 - c1)
    mid = 0.5 * (c1 + c2)
    h = math.sqrt(max(r * r - 0.25 * d * d, 0.0))
    n = np.array([-(c2 - c1)[1], (c2 - c1)[0]]) / d
    return mid + h * n, mid - h * n


def cross(a, b) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def test_five_bar_msv_zero_with_an_arm_stretched():
    """Inverse (boundary) singularity: arm 1 straight, the pen can't move along it."""
    kin = Kinematics(analysis("dual_scara").runtime)
    found = 0
    for phi in (0.3, 0.6, 0.9):  # below 60°, where arm 2 can still reach the pen
        p = 2 * np.array([math.cos(phi), math.sin(phi)])
        e1 = p / 2
        assert np.linalg.norm(p - SHOULDER2) < 2
        for e2 in circle_meet(SHOULDER2, p):
            if not -math.pi / 2 <= _wrap(_angle(e2 - SHOULDER2) - math.pi) <= math.pi / 2:
                continue
            x = five_bar_from_points(kin, e1, p, e2)
            assert kin.min_singular_value(x) < 1e-9
            found += 1
    assert found >= 3


def test_five_bar_msv_zero_with_the_forearms_collinear():
    """Direct singularity: the two distal links in one line, the pen free to slide across it
    with both motors locked."""
    kin = Kinematics(analysis("dual_scara").runtime)
    found = 0
    for phi1 in (0.8, 1.0, 1.2):
        e1 = np.array([math.cos(phi1), math.sin(phi1)])

        # e2 = e1 + 2u must lie on the unit circle about (2, 0): solve for u's angle.
        def f(b, e1=e1):
            return np.linalg.norm(e1 + 2 * np.array([math.cos(b), math.sin(b)]) - SHOULDER2) - 1

        for beta in np.linspace(-math.pi, math.pi, 721)[:-1]:
            if f(beta) * f(beta + 2 * math.pi / 720) > 0:
                continue
            lo, hi = beta, beta + 2 * math.pi / 720
            for _ in range(60):
                m = 0.5 * (lo + hi)
                lo, hi = (m, hi) if f(lo) * f(m) > 0 else (lo, m)
            u = np.array([math.cos(lo), math.sin(lo)])
            p, e2 = e1 + u, e1 + 2 * u
            if not -math.pi / 2 <= _wrap(_angle(e2 - SHOULDER2) - math.pi) <= math.pi / 2:
                continue
            x = five_bar_from_points(kin, e1, p, e2)
            assert abs(cross(p - e1, p - e2)) < 1e-12
            assert kin.min_singular_value(x) < 1e-9
            found += 1
    assert found >= 2


def five_bar_jacobian(e1, p, e2) -> np.ndarray:
    """Pen velocity from shoulder rates: each forearm keeps its length,
    ``(p - e_i)·(ṗ - ė_i) = 0`` with ``ė_i = φ̇_i·perp(e_i - s_i)``."""
    A = np.array([p - e1, p - e2])

    def perp(v):
        return np.array([-v[1], v[0]])

    B = np.diag([(p - e1) @ perp(e1), (p - e2) @ perp(e2 - SHOULDER2)])
    return np.linalg.solve(A, B)


def test_five_bar_msv_positive_elsewhere_and_jacobian_matches_geometry():
    kin = Kinematics(analysis("dual_scara").runtime)
    rng = np.random.default_rng(5)
    checked = 0
    while checked < 20:
        phi1, phi2 = rng.uniform(-math.pi / 2, math.pi / 2), rng.uniform(math.pi / 2, 1.5 * math.pi)
        e1 = np.array([math.cos(phi1), math.sin(phi1)])
        e2 = SHOULDER2 + np.array([math.cos(phi2), math.sin(phi2)])
        if np.linalg.norm(e2 - e1) >= 2:
            continue  # cannot be assembled
        p = circle_meet(e1, e2)[rng.integers(2)]
        inverse = min(abs(cross(p - e1, e1)), abs(cross(p - e2, e2 - SHOULDER2)))
        direct = abs(cross(p - e1, p - e2))
        if min(inverse, direct) < 0.05:
            continue
        x = five_bar_from_points(kin, e1, p, e2)
        J = kin.actuator_jacobian(x)
        cols = [list(kin.actuated).index(kin.index[n]) for n in ("R0.yaw", "Arm2.R0.yaw")]
        assert np.allclose(J[:2, cols], five_bar_jacobian(e1, p, e2), atol=1e-9)
        assert kin.min_singular_value(x) > 1e-4
        checked += 1


# --------------------------------------------------------------------------- the map
STEMS = ["single_scara", "dual_scara", "delta", "gough_stewart", "arm6", "planar_3rpr"]


@pytest.mark.parametrize("stem", [*STEMS, "cable_robot"])
def test_batched_msv_equals_pointwise(stem):
    kin, configs = random_configurations(stem, 6, seed=2)
    X = np.array(configs)
    expected = np.array([kin.min_singular_value(x) for x in X])
    assert np.allclose(kin.min_singular_values(X), expected, rtol=1e-6, atol=1e-9)


@pytest.fixture(scope="module")
def maps():
    return {stem: workspace.singularity_map(analysis(stem)) for stem in ("dual_scara", "delta")}


def test_map_cell_counts(maps):
    assert maps["dual_scara"]["cells"] == 81  # planar
    assert maps["delta"]["cells"] == 541  # spatial
    for smap in maps.values():
        assert len(smap["points"]) == len(smap["msv"]) == smap["cells"] + smap["refined"]
        assert smap["refined"] > 0


def test_map_is_centred_on_home_and_measures_it(maps):
    for stem, smap in maps.items():
        a = analysis(stem)
        kin = Kinematics(a.runtime)
        assert np.allclose(smap["points"][0], kin.pose(a.home)[:3, 3])
        assert smap["msv"][0] == pytest.approx(kin.min_singular_value(a.home), rel=1e-6)


def test_five_bar_map_reachability_against_geometry(maps):
    """A point is reachable only inside both arms' reach (|p| ≤ 2 and |p - (2, 0)| ≤ 2);
    near the border of the lens the joint limits may cut in, so only far points are judged."""
    smap = maps["dual_scara"]
    for p, s in zip(smap["points"], smap["msv"]):
        p = np.asarray(p)
        assert abs(p[2]) < 1e-12  # in the motion plane
        outside = max(np.linalg.norm(p[:2]), np.linalg.norm(p[:2] - SHOULDER2)) - 2
        if outside > 1e-9:
            assert s is None
    assert sum(s is not None for s in smap["msv"]) > 20


@pytest.mark.parametrize("stem", ["single_scara", "dual_scara"])
def test_map_reachability_is_the_controllers(stem, maps):
    """``msv`` is null exactly where ``Robot().inverse`` from home fails (CONTRACT §3), and
    measured where it succeeds, at the configuration it gives: every reached point, and a
    sample of the unreached ones (each costs the controller's restarts).  The serial arm
    reaches some edge points only with its elbow flipped; the five-bar's continuation can
    cross a singular curve into an assembly mode the controller refuses."""
    smap = maps[stem] if stem in maps else workspace.singularity_map(analysis(stem))
    mod = controller_module(stem)
    robot = mod.Robot()
    kin, rng = robot.kinematics, np.random.default_rng(0)
    unreached = [p for p, s in zip(smap["points"], smap["msv"]) if s is None]
    for p, s in zip(smap["points"], smap["msv"]):
        if s is not None:
            x, _, ok = kin.solve_target(robot.joint_values, np.asarray(p), rng)
            assert ok and kin.min_singular_value(x) == pytest.approx(s, rel=1e-4, abs=1e-9)
    for k in np.random.default_rng(1).choice(len(unreached), 12, replace=False):
        with pytest.raises(mod.Unreachable):
            robot.inverse(unreached[k])


def test_map_threshold_and_near_singular_points(maps):
    for smap in maps.values():
        grid = [s for s in smap["msv"][: smap["cells"]] if s is not None]
        assert smap["threshold"] == pytest.approx(0.1 * float(np.median(grid)))
    # The five-bar's direct singularity through (1, 1) is found by refinement.
    smap = maps["dual_scara"]
    near = [
        p for p, s in zip(smap["points"], smap["msv"]) if s is not None and s < smap["threshold"]
    ]
    assert near


def test_build_writes_map_picture_and_controller_threshold(tmp_path):
    program = load(str(ROOT / "examples" / "dual_scara.mperl"))
    pipeline.build(program, {}, tmp_path)
    report = json.loads((tmp_path / "dual_scara.json").read_text())
    smap = report["singularity_map"]
    assert smap["cells"] == 81 and len(smap["points"]) == len(smap["msv"])
    assert all(s is None or s >= 0 for s in smap["msv"])
    png = (tmp_path / "dual_scara_singularities.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    controller = (tmp_path / "dual_scara.py").read_text()
    assert '"singularity_threshold"' in controller and '"singularity_map"' in controller


def test_check_does_not_compute_the_map():
    a = analysis("dual_scara")
    assert a.singularity_map is None and "singularity_map" not in a.runtime
    mapped = pipeline.with_workspace(a)  # the build's stage: a new analysis, this one unchanged
    assert mapped.singularity_map is not None and "singularity_map" in mapped.runtime
    assert a.singularity_map is None and "singularity_map" not in a.runtime
