"""The nearest-solution guarantee as a property (issue 21, item 1; the statement is in
``docs/design/task.md``, "The nearest solution").

``inverse`` from a start ``s`` returns a solution ``q`` whose distance from ``s`` is never more
than the tolerance above the nearest of the *known* solutions: the configuration the pose was
made from (a solution inside the limits), and -- where a closed form gives them all -- every
closed-form solution, each joint shifted by every whole turn that fits its range.  Distance
is the joints' travel (``Kinematics._distance``): plain for a joint whose range spans more or
less than one turn (3π is 3π on a joint of ±3π), the short way across the ends of a range of
exactly one turn (its ends are one angle).

* A UR-type arm (``examples/arm6.mperl``'s dimensions) with ranges of one, two and three
  turns: the eight DH solutions are taken from the closed form, verified here by ``forward``
  and shifted by whole turns here (every representative inside the range, not only the
  nearest), so a wrong wrap, a lost branch or a bad range check in the solver shows.
* ``examples/arm6.mperl`` itself (the one-turn case), ``examples/single_scara.mperl`` (its
  own configuration) and a planar 2R arm whose shoulder spans ±3π (both elbows, every
  shoulder turn, worked out by hand).
* Random six-joint arms (random offsets and axes, by seed) have no closed form: the numeric
  solver is held to the pose's own configuration, and there it is *not* always met (see
  ``test_random_arm_never_farther_than_the_own_configuration_strict``).
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.frontend import load

from ..robots import import_controller

ROOT = Path(__file__).resolve().parents[2]
TOLERANCE = 1e-9  # radians of travel


def _compile(source: str, folder, name: str):
    path = Path(folder) / f"{name}.mperl"
    path.write_text(source)
    return import_controller(pipeline.analyse(load(str(path)), {}), str(folder), name)


def arm6_with_ranges(ranges: list[str]) -> str:
    """``examples/arm6.mperl`` (a UR5's dimensions) with these joint ranges."""
    text = (ROOT / "examples" / "arm6.mperl").read_text()
    for k, r in enumerate(ranges, start=1):
        text = text.replace(f"J{k} = Revolute(yaw in (-pi, pi)", f"J{k} = Revolute(yaw in {r}")
    return text


def travel(robot, a: np.ndarray, b: np.ndarray) -> float:
    """The joints' travel from actuator values ``a`` to ``b``, as the contract defines it
    (written here, not the controller's): the short way only on a range of one turn."""
    d = []
    for name, x, y in zip(robot.actuators, a, b):
        lo, hi = robot.limits[name]
        step = y - x
        if abs((hi - lo) - 2 * math.pi) < 1e-9:
            step = math.remainder(step, 2 * math.pi)
        d.append(step)
    return float(np.linalg.norm(d))


def every_turn(robot, q: list[float]) -> list[np.ndarray]:
    """Every joint vector equal to ``q`` up to whole turns of each joint, inside the limits."""
    options = []
    for name, v in zip(robot.actuators, q):
        lo, hi = robot.limits[name]
        k0, k1 = (
            math.ceil((lo - v) / (2 * math.pi) - 1e-12),
            math.floor((hi - v) / (2 * math.pi) + 1e-12),
        )
        options.append([min(max(v + 2 * math.pi * k, lo), hi) for k in range(k0, k1 + 1)])
    return [np.array(c) for c in itertools.product(*options)]


def closed_form_solutions(robot, T: np.ndarray) -> list[np.ndarray]:
    """Every solution of the UR-type closed form for pose ``T`` inside the limits: its DH
    angles turned into actuator values, every whole-turn shift, each verified by
    ``forward``."""
    kin = robot.kinematics
    arm = kin.ur_arm
    assert arm is not None  # the closed form recognised the arm
    order = [kin.index[n] for n in robot.actuators]
    assert order == arm.joints
    out = []
    for thetas in arm.solutions(T, robot.joint_values.tolist()):
        q = [(t - t0) / s for t, t0, s in zip(thetas, arm.theta0, arm.sign)]
        for c in every_turn(robot, q):
            pose = robot.forward(dict(zip(robot.actuators, c)))
            if np.abs(pose - T).max() < 1e-9:
                out.append(c)
    return out


def _farther(robot, rng, count: int, closed_form: bool) -> tuple[list, int]:
    """From ``count`` random starts, ``inverse`` of the pose of a random configuration:
    the cases where the answer travels more than ``TOLERANCE`` beyond the nearest known
    solution, and how many known solutions there were in all."""
    names = robot.actuators
    lo = np.array([robot.limits[n][0] for n in names])
    hi = np.array([robot.limits[n][1] for n in names])
    farther, known = [], 0
    for _ in range(count):
        start = rng.uniform(lo, hi)
        robot.actuate(dict(zip(names, start)))
        own = rng.uniform(lo, hi)
        T = robot.forward(dict(zip(names, own)))
        solutions = [own] + (closed_form_solutions(robot, T) if closed_form else [])
        known += len(solutions)
        nearest = min(travel(robot, start, s) for s in solutions)
        q = robot.inverse(T)
        got = np.array([q[n] for n in names])
        assert np.abs(robot.forward(q) - T).max() < 1e-9
        assert np.all((got >= lo) & (got <= hi))
        d = travel(robot, start, got)
        if d > nearest + TOLERANCE:
            farther.append((round(d, 4), round(nearest, 4)))
    return farther, known


@pytest.mark.parametrize(
    "ranges",
    [
        ["(-pi, pi)"] * 6,  # the example's: one turn each (the short way across the ends)
        [
            "(-2*pi, 2*pi)",
            "(-pi, pi)",
            "(-2.8, 2.8)",
            "(-2*pi, 2*pi)",
            "(-3*pi, 3*pi)",
            "(-3*pi, 3*pi)",
        ],
    ],
    ids=["one_turn", "two_and_three_turns"],
)
def test_ur_arm_never_farther_than_any_closed_form_solution(ranges, tmp_path):
    module = _compile(arm6_with_ranges(ranges), tmp_path, "near_ur")
    robot = module.Robot(collisions=False)
    farther, known = _farther(robot, np.random.default_rng(21), 60, closed_form=True)
    assert not farther, farther
    assert known >= 60 * 5  # (the solutions were there to compare: ~8 per pose, more with turns)


def test_single_scara_never_farther_than_the_own_configuration():
    """``examples/single_scara.mperl`` (a positioning arm: point targets), from random
    starts: never farther than the configuration the point was made from."""
    from ..robots import controller_module

    robot = controller_module("single_scara").Robot(collisions=False)
    names = robot.actuators
    lo = np.array([robot.limits[n][0] for n in names])
    hi = np.array([robot.limits[n][1] for n in names])
    rng = np.random.default_rng(1)
    farther = []
    for _ in range(60):
        start = rng.uniform(lo, hi)
        robot.actuate(dict(zip(names, start)))
        own = rng.uniform(lo, hi)
        point = robot.forward(dict(zip(names, own)))[:3, 3]
        q = robot.inverse(tuple(point))
        got = np.array([q[n] for n in names])
        np.testing.assert_allclose(robot.forward(q)[:3, 3], point, atol=1e-9)
        if travel(robot, start, got) > travel(robot, start, own) + TOLERANCE:
            farther.append((travel(robot, start, got), travel(robot, start, own)))
    assert not farther, farther


# ---------------------------------------------------------------- ±3π, worked out by hand
PLANAR = """\
J1 = Revolute(yaw in (-3*pi, 3*pi), actuated)
J2 = Revolute(yaw in (-2.8, 2.8), actuated)
Arm = J1 -> Beam(length=0.6) -> J2 -> Beam(length=0.4)
Anchor(J1, (0, 0, 0))
EndEffector(Arm.tail)
"""


def test_planar_three_turn_shoulder_takes_the_least_travel(tmp_path):
    """Both elbows of a planar 2R arm by the law of cosines, each shoulder value at every
    whole turn inside (-3π, 3π): from random starts, the answer travels least."""
    robot = _compile(PLANAR, tmp_path, "near3").Robot(collisions=False)
    rng = np.random.default_rng(3)
    worse = []
    for trial in range(120):
        start = np.array([rng.uniform(-3 * math.pi, 3 * math.pi), rng.uniform(-2.8, 2.8)])
        robot.actuate(dict(zip(robot.actuators, start)))
        r, phi = rng.uniform(0.3, 0.98), rng.uniform(-math.pi, math.pi)
        x, y = r * math.cos(phi), r * math.sin(phi)
        c2 = (x * x + y * y - 0.6**2 - 0.4**2) / (2 * 0.6 * 0.4)
        solutions = []
        for sign in (1.0, -1.0):
            q2 = sign * math.acos(c2)
            q1 = math.atan2(y, x) - math.atan2(0.4 * math.sin(q2), 0.6 + 0.4 * math.cos(q2))
            solutions += every_turn(robot, [q1, q2])
        nearest = min(float(np.linalg.norm(s - start)) for s in solutions)
        q = robot.inverse((x, y, 0.0))
        got = np.array([q[n] for n in robot.actuators])
        assert abs(got[0]) <= 3 * math.pi
        if np.linalg.norm(got - start) > nearest + TOLERANCE:
            worse.append((trial, float(np.linalg.norm(got - start)), nearest))
    assert not worse, worse


# ---------------------------------------------------------------- numeric: the gap
def random_arm_source(seed: int, joints: int) -> str:
    from benchmarks.bench_serial import random_arm_source as source

    return source(seed, joints)


@pytest.mark.xfail(
    strict=True,
    reason="issue 21 item 1 not met by the numeric solver (runtime/serial.py): measured at"
    " 1e-6, 0-4 of 40 answers from home and 0-6 of 40 from random starts travel farther"
    " than the pose's own configuration on random arms of seeds 1-8 (a basin its starts"
    " miss stays unseen); what it guarantees is the descent's solution from the start",
)
@pytest.mark.parametrize("seed", [3, 8])
def test_random_arm_never_farther_than_the_own_configuration_strict(seed, tmp_path):
    robot = _compile(random_arm_source(seed, 6), tmp_path, "near_rand").Robot(collisions=False)
    farther, _ = _farther(robot, np.random.default_rng(seed), 40, closed_form=False)
    assert not farther, farther
