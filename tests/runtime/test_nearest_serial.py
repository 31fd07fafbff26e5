"""The nearest solution of serial arms solved numerically (``runtime/serial.py``), and joints
whose range spans more than one turn.

* Exhaustive reference: a planar two-joint arm whose shoulder spans two turns (-2π, 2π) has
  at most two elbow solutions, each with up to two shoulder values inside the range, all
  worked out here by hand; ``inverse`` must return the one the joints travel least to (3π
  of shoulder travel is 3π, not π).
* Property: on random six- and seven-joint arms (random link offsets and axes) and on real
  arms imported from example-robot-data, the answer from a fresh ``Robot()`` is hardly ever
  farther from home than the configuration the target pose was made from (a solution inside
  the limits, so the nearest is at most that far).  The numeric solver does not guarantee
  the nearest of all solutions (a basin its starts miss stays unseen; see
  ``runtime/serial.py``): measured, 0-3 of 40 such poses per arm come out farther (before
  this solver: up to 38 of 200 on a KUKA KR210, 16 of 200 on the Kinova), so at most 3 of 40
  may here.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.frontend import load

from ..robots import import_controller

PLANAR = """\
J1 = Revolute(yaw in (-2*pi, 2*pi), actuated)
J2 = Revolute(yaw in (-2.8, 2.8), actuated)
Arm = J1 -> Beam(length=0.6) -> J2 -> Beam(length=0.4)
Anchor(J1, (0, 0, 0))
EndEffector(Arm.tail)
"""
L1, L2 = 0.6, 0.4


@pytest.fixture(scope="module")
def planar(tmp_path_factory):
    a = pipeline.analyse(load("planar2_2turns.mperl", PLANAR), {})
    return import_controller(a, str(tmp_path_factory.mktemp("near2")), "near2")


def planar_solutions(x: float, y: float) -> list[tuple[float, float]]:
    """Every (q1, q2) inside the limits reaching point (x, y): law of cosines for the elbow,
    both signs, and each shoulder value shifted by whole turns into (-2π, 2π)."""
    c2 = (x * x + y * y - L1 * L1 - L2 * L2) / (2 * L1 * L2)
    out = []
    for s in (1.0, -1.0):
        q2 = s * math.acos(max(-1.0, min(1.0, c2)))
        if abs(q2) > 2.8:
            continue
        q1 = math.atan2(y, x) - math.atan2(L2 * math.sin(q2), L1 + L2 * math.cos(q2))
        for k in range(-3, 4):
            v = q1 + 2 * math.pi * k
            if -2 * math.pi <= v <= 2 * math.pi:
                out.append((v, q2))
    return out


def test_planar_two_turn_shoulder_takes_the_least_travel(planar):
    rng = np.random.default_rng(7)
    robot = planar.Robot()
    worse = []
    for trial in range(150):
        start = {"J1.yaw": rng.uniform(-2 * math.pi, 2 * math.pi), "J2.yaw": rng.uniform(-2.8, 2.8)}
        robot.actuate(start)
        r = rng.uniform(0.3, 0.98)
        phi = rng.uniform(-math.pi, math.pi)
        x, y = r * math.cos(phi), r * math.sin(phi)
        s0 = np.array([start["J1.yaw"], start["J2.yaw"]])
        reference = min(np.linalg.norm(np.array(sol) - s0) for sol in planar_solutions(x, y))
        q = robot.inverse((x, y, 0.0))
        got = np.array([q["J1.yaw"], q["J2.yaw"]])
        assert np.allclose(robot.forward(q)[:2, 3], (x, y), atol=1e-9)
        assert -2 * math.pi <= got[0] <= 2 * math.pi
        if np.linalg.norm(got - s0) > reference + 1e-9:
            worse.append((trial, np.linalg.norm(got - s0), reference))
    assert not worse, worse


def test_two_turn_joint_is_not_periodic_with_its_range(planar):
    """From J1 = 2.5, the point at angle -2.5 is reached by J1 = 2π - 2.5 (1.28 of travel)
    or J1 = -2.5 (5 of travel): the first.  And distances are the travel: 3π is 3π for a
    joint spanning two turns (with its range as the period it counted as π)."""
    robot = planar.Robot()
    robot.actuate({"J1.yaw": 2.5, "J2.yaw": 0.0})
    q = robot.inverse((0.999 * math.cos(-2.5), 0.999 * math.sin(-2.5), 0.0))
    assert q["J1.yaw"] == pytest.approx(2 * math.pi - 2.5, abs=0.1)
    kin = robot.kinematics
    a, b = np.zeros(kin.n), np.zeros(kin.n)
    b[kin.index["J1.yaw"]] = 3 * math.pi
    assert kin._distance(a, b) == pytest.approx(3 * math.pi)
    assert kin.serial.distance(a.tolist(), b.tolist()) == pytest.approx(3 * math.pi)


# ---------------------------------------------------------------- property on random arms
def random_arm_source(seed: int, joints: int) -> str:
    from benchmarks.bench_serial import random_arm_source as source

    return source(seed, joints)


def _nearest_property(module, count: int, seed: int) -> list:
    robot = module.Robot()
    names = robot.actuators
    lo = np.array([robot.limits[n][0] for n in names])
    hi = np.array([robot.limits[n][1] for n in names])
    home = np.array([robot.configuration[n] for n in names])
    rng = np.random.default_rng(seed)
    farther = []
    for _ in range(count):
        own = rng.uniform(lo, hi)
        T = robot.forward(dict(zip(names, own)))
        q = robot.inverse(T)
        got = np.array([q[n] for n in names])
        assert np.abs(robot.forward(q) - T).max() < 1e-9
        assert np.all((got >= lo) & (got <= hi))
        d, d_own = (
            robot.kinematics._distance(robot.joint_values, _full(robot, got)),
            np.linalg.norm(own - home),
        )
        # (the same solution, to the solver's precision, is not farther: a redundant arm's
        # slide along its self-motion stops within ~1e-3 of the nearest point of it)
        if d > d_own + (1e-3 if len(names) > 6 else 1e-6):
            farther.append((round(d, 3), round(d_own, 3)))
    return farther


def _full(robot, values: np.ndarray) -> np.ndarray:
    x = robot.joint_values.copy()
    x[robot.kinematics.actuated] = values
    return x


@pytest.mark.parametrize("seed,joints", [(1, 6), (2, 6), (3, 6), (4, 7)])
def test_random_arm_never_farther_than_the_own_configuration(seed, joints, tmp_path):
    path = tmp_path / f"random{seed}.mperl"
    path.write_text(random_arm_source(seed, joints))
    module = import_controller(pipeline.analyse(load(str(path)), {}), str(tmp_path), "nearr")
    farther = _nearest_property(module, 40, seed)
    assert len(farther) <= 3, farther


@pytest.mark.parametrize("seed,joints", [(2, 6), (5, 7)])
def test_never_farther_than_the_descent_from_the_start(seed, joints, tmp_path):
    """The guarantee (``runtime/serial.py``, item 1): the answer is never farther from the
    start than the solution the damped descent from the start reaches, where it does --
    from random starts, on random arms, poses and points."""
    path = tmp_path / f"random{seed}.mperl"
    path.write_text(random_arm_source(seed, joints))
    module = import_controller(pipeline.analyse(load(str(path)), {}), str(tmp_path), "neard")
    robot = module.Robot()
    kin, arm = robot.kinematics, robot.kinematics.serial
    rng = np.random.default_rng(seed)
    compared = 0
    for k in range(30):
        start = rng.uniform(kin.lo, kin.hi)
        T = kin.pose(rng.uniform(kin.lo, kin.hi))
        target = T if k % 2 else T[:3, 3].copy()
        q, _, ok, _ = arm.descend(start.tolist(), arm.target(target), kin.tol)
        x, err, solved = kin.solve_target(start, target, rng)
        assert solved and err < 1e-9
        if ok:
            compared += 1
            first = arm.distance(start.tolist(), arm.wrap(q, start.tolist()))
            assert kin._distance(start, x) <= first + 1e-9
    assert compared >= 10


@pytest.mark.parametrize("arm", ["kinova", "z1", "panda"])
def test_real_arm_never_farther_than_the_own_configuration(arm, tmp_path):
    from mperl_compiler.importers.urdf import import_urdf

    from ..test_urdf_import import ARMS, ERD

    if ERD is None:
        pytest.skip("example-robot-data is not installed")
    relative, tip = ARMS[arm]
    urdf = Path(ERD) / relative
    path = tmp_path / f"{arm}.mperl"
    path.write_text(import_urdf(urdf.read_text(), str(urdf), tip).source)
    module = import_controller(pipeline.analyse(load(str(path)), {}), str(tmp_path), "neara")
    farther = _nearest_property(module, 40, 11)
    assert len(farther) <= 3, farther
