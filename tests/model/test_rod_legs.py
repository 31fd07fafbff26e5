"""Rod legs (runtime/legs/rod.py) on robots outside the examples: the motor values of
``inverse`` against closed forms written here from the source files' numbers, and
``forward(inverse(T))`` round trips."""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.frontend import load
from tests.robots import import_controller

OTHER = Path(__file__).resolve().parent.parent / "other_robots"


@cache
def _robot(stem: str, tmp: str):
    a = pipeline.analyse(load(str(OTHER / f"{stem}.mperl")), {})
    return a, import_controller(a, tmp, "rods").Robot


def _targets(stem: str, tmp: str, count: int, seed: int = 0):
    """Random motor values near home that ``forward`` assembles, and their poses."""
    a, Robot = _robot(stem, tmp)
    robot = Robot()
    kin = a.kinematics()
    act = kin.actuated
    lo, hi = kin.lo[act], kin.hi[act]
    rng = np.random.default_rng(seed)
    home = np.array(a.home)[act]
    out = []
    while len(out) < count:
        v = np.clip(home + rng.uniform(-0.25, 0.25, len(act)) * (hi - lo), lo, hi)
        try:
            out.append((v, robot.forward(dict(zip(robot.actuators, v.tolist())))))
        except Exception:  # noqa: BLE001 -- not assembled from home: drawn again
            continue
    return robot, out


@pytest.fixture(scope="module")
def tmp(tmp_path_factory) -> str:
    return str(tmp_path_factory.mktemp("rods"))


@pytest.mark.parametrize("stem", ["linear_delta", "three_rrr", "hexapod_6rus", "tripod_3prs"])
def test_the_rod_legs_solve_it(stem, tmp):
    a, _ = _robot(stem, tmp)
    assert type(a.kinematics().legs).__name__ == "RodLegs"


def test_linear_delta_carriages_are_the_closed_form(tmp):
    # Columns at -0.4·(cos φ, sin φ), rods 0.5, their platform ends 0.05 from the centre
    # towards the column: carriage height z ± √(0.25 − dx² − dy²).
    robot, cases = _targets("linear_delta", tmp, 20)
    for _, T in cases:
        q = robot.inverse(T[:3, 3])
        p = T[:3, 3]
        for phi, name in zip((0.0, 2 * math.pi / 3, -2 * math.pi / 3), robot.actuators):
            dx, dy = p[0] + 0.35 * math.cos(phi), p[1] + 0.35 * math.sin(phi)
            h = math.sqrt(0.25 - dx * dx - dy * dy)
            assert min(abs(q[name] - (p[2] + h)), abs(q[name] - (p[2] - h))) < 1e-9
        assert np.allclose(robot.forward(q)[:3, 3], p, atol=1e-9)


def test_hexapod_cranks_are_the_closed_form(tmp):
    # Motor k at 0.3·(cos β, sin β, 0), its crank 0.1 in the radial plane turning about the
    # tangent (elbow b + 0.1·(cos θ·r̂ − sin θ·ẑ)), rods 0.45 to p + 0.15·R·(cos ψ, sin ψ, 0):
    # A·cos θ + B·sin θ = C with A = 0.1·r̂·d, B = −0.1·d_z, C = (|d|² + 0.01 − 0.2025)/2.
    base = [-15, 15, 105, 135, 225, 255]
    plat = [-45, 45, 75, 165, 195, 285]
    robot, cases = _targets("hexapod_6rus", tmp, 20)
    for _, T in cases:
        q = robot.inverse(T)
        for b, s, name in zip(base, plat, robot.actuators):
            b, s = math.radians(b), math.radians(s)
            end = T[:3, 3] + 0.15 * T[:3, :3] @ np.array([math.cos(s), math.sin(s), 0.0])
            d = end - 0.3 * np.array([math.cos(b), math.sin(b), 0.0])
            A = 0.1 * (d[0] * math.cos(b) + d[1] * math.sin(b))
            B = -0.1 * d[2]
            C = 0.5 * (d @ d + 0.01 - 0.45**2)
            rho, base_angle = math.hypot(A, B), math.atan2(B, A)
            roots = [base_angle + math.acos(C / rho), base_angle - math.acos(C / rho)]
            assert min(abs(math.remainder(q[name] - r, 2 * math.pi)) for r in roots) < 1e-9
        assert np.allclose(robot.forward(q), T, atol=1e-9)


def test_three_rrr_cranks_are_the_closed_form(tmp):
    # Motor k at B_k (yaw φ_k), its crank 0.6 along φ_k + θ, a link 0.6 to the platform's
    # hinge p + 0.2·(cos(ψ + α_k), sin(ψ + α_k)): with d = hinge − B_k, |d − 0.6·u| = 0.6
    # gives d·u = |d|²/1.2, so φ_k + θ = atan2(d_y, d_x) ± acos(|d|/1.2).  Every target
    # drawn near home is answered by the legs themselves (``solve_actuators``: no search),
    # also where the nearest root of a leg lies across a singularity from home.
    bases = [(0.0, 0.0, 0.0), (1.5, 0.0, 2 * math.pi / 3), (0.75, 1.3, -2 * math.pi / 3)]
    alphas = [0.0, 2 * math.pi / 3, -2 * math.pi / 3]
    robot, cases = _targets("three_rrr", tmp, 40, seed=5)
    kin = robot.kinematics
    for _, T in cases:
        x = kin.solve_actuators(robot.joint_values, T)
        assert x is not None
        q = dict(zip(robot.actuators, x[kin.actuated].tolist()))
        psi = math.atan2(T[1, 0], T[0, 0])
        for (bx, by, phi), alpha, name in zip(bases, alphas, robot.actuators):
            d = T[:2, 3] + 0.2 * np.array([math.cos(psi + alpha), math.sin(psi + alpha)])
            d -= (bx, by)
            spread = math.acos(np.linalg.norm(d) / 1.2)
            roots = [math.atan2(d[1], d[0]) + s * spread - phi for s in (1.0, -1.0)]
            assert min(abs(math.remainder(q[name] - r, 2 * math.pi)) for r in roots) < 1e-9
        assert np.allclose(robot.forward(q), T, atol=1e-9)


def test_tripod_carriages_are_the_closed_form(tmp):
    # Column k at 0.35·(cos β_k, sin β_k), the rod 0.3 from the carriage to the platform's
    # ball p + 0.12·R·(cos β_k, sin β_k, 0), which the hinge keeps in the column's radial
    # plane: carriage height z ± √(0.09 − dx² − dy²).
    robot, cases = _targets("tripod_3prs", tmp, 20, seed=2)
    for _, T in cases:
        q = robot.inverse(T)
        for beta, name in zip((0.0, 2 * math.pi / 3, -2 * math.pi / 3), robot.actuators):
            radial = np.array([math.cos(beta), math.sin(beta), 0.0])
            ball = T[:3, 3] + 0.12 * T[:3, :3] @ radial
            assert abs(ball @ np.array([-radial[1], radial[0], 0.0])) < 1e-9  # in its plane
            dx, dy = ball[:2] - 0.35 * radial[:2]
            h = math.sqrt(0.09 - dx * dx - dy * dy)
            assert min(abs(q[name] - (ball[2] + h)), abs(q[name] - (ball[2] - h))) < 1e-9
        assert np.allclose(robot.forward(q), T, atol=1e-9)


@pytest.mark.parametrize("stem", ["three_rrr", "tripod_3prs"])
def test_round_trips(stem, tmp):
    robot, cases = _targets(stem, tmp, 15, seed=3)
    for _, T in cases:
        q = robot.inverse(T)
        assert np.allclose(robot.forward(q), T, atol=1e-7)
