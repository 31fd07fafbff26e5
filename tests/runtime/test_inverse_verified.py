"""``inverse``'s check of the closed-form legs' answer (``RobotBase.inverse``: ``forward`` of
it must land within ``VERIFY_TOLERANCE`` of the target), held to what any cheaper
certificate that replaces it must still do:

- an answer corrupted on purpose (one leg's value perturbed by 0.1 mm or mrad, the actuator
  values of another assembly mode) is never returned: ``inverse`` then answers something ``forward`` verifies, or
  refuses;
- where the legs answer a target that ``forward`` of that answer does not reach (the motors,
  moved straight from the current state, meet a singularity or end in another assembly:
  13-67 % of large random moves of the distance-leg examples), ``inverse`` does not return
  that answer.  A certificate evaluated only at the legs' configuration (closure and task
  residuals, limits, the sides of the singularities at both ends) accepts these, which is
  why ``forward`` is still the check (``docs/benchmarks.md``).
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from mperl_compiler.runtime.kinematics import Kinematics
from tests.robots import analysis, controller_module, random_configurations, same_mode

LEGS = ["dual_scara", "delta", "cable_robot", "gough_stewart", "planar_3rpr"]


def _target(robot, x: np.ndarray) -> np.ndarray:
    T = robot.kinematics.pose(x)
    return T[:3, 3].copy() if robot.kinematics.task_rows.size == 3 else T


def _values(robot, x: np.ndarray) -> dict[str, float]:
    kin = robot.kinematics
    return {n: float(x[kin.index[n]]) for n in robot.actuators}


def _answered_with(robot, monkeypatch, target, planted: np.ndarray):
    """``inverse(target)`` with the legs' answer replaced by ``planted``: the answer, or None
    (``Unreachable``); and the state is unchanged."""
    kin = robot.kinematics
    monkeypatch.setattr(kin, "solve_actuators", lambda x0, t: planted.copy())
    before = robot.state
    try:
        answer = robot.inverse(target)
    except sys.modules[type(robot).__module__].Unreachable:
        answer = None
    finally:
        monkeypatch.undo()
    assert robot.state == before
    return answer


def _check_not_planted(robot, target, planted, answer) -> None:
    if answer is None:
        return
    bad = _values(robot, planted)
    assert max(abs(answer[n] - bad[n]) for n in bad) > 1e-7, (answer, bad)
    pose = robot.forward(answer)
    if target.shape == (3,):
        miss = float(np.linalg.norm(pose[:3, 3] - target))
    else:
        miss = float(np.abs(pose[:3] - target[:3]).max())
    assert miss <= 10 * robot.VERIFY_TOLERANCE, miss


@pytest.mark.parametrize("stem", LEGS)
def test_a_perturbed_leg_value_is_never_returned(stem, monkeypatch):
    mod = controller_module(stem)
    robot = mod.Robot()
    kin = robot.kinematics
    _, xs = random_configurations(stem, 4, seed=31, spread=0.3)
    assert xs, stem
    for x in xs:
        target = _target(robot, x)
        good = kin.solve_actuators(robot.joint_values, target)
        if good is None:
            continue
        for leg in kin.legs.actuators[:2]:
            bad = good.copy()
            step = 1e-4 if bad[leg] + 1e-4 <= kin.hi[leg] else -1e-4
            bad[leg] += step
            assert robot._miss(_values(robot, bad), target) > robot.VERIFY_TOLERANCE
            _check_not_planted(robot, target, bad, _answered_with(robot, monkeypatch, target, bad))


def _other_assembly(kin, stem: str, home: np.ndarray, count: int, seed: int) -> list[np.ndarray]:
    """Assembled configurations inside the limits in another assembly mode than ``home``'s
    (their actuator values, followed from home, give another pose), projected by the
    compiler's own solver (a controller holds only what its robot uses)."""
    drawer = Kinematics(analysis(stem).runtime)
    rng = np.random.default_rng(seed)
    span = np.where(np.isfinite(kin.hi - kin.lo), kin.hi - kin.lo, 2.0)
    out: list[np.ndarray] = []
    for _ in range(200):
        x = home.copy()
        x[kin.solvable] += rng.uniform(-0.5, 0.5, kin.solvable.size) * span[kin.solvable]
        x, ok = drawer.project(np.clip(x, kin.lo, kin.hi))
        inside = np.all(x >= kin.lo - 1e-12) and np.all(x <= kin.hi + 1e-12)
        if ok and inside and kin.min_singular_value(x) > 1e-3 and not same_mode(kin, home, x):
            out.append(x)
            if len(out) == count:
                break
    return out


@pytest.mark.parametrize("stem", ["dual_scara", "planar_3rpr"])
def test_an_answer_in_another_assembly_mode_is_never_returned(stem, monkeypatch):
    """The legs' answer replaced by the actuator values of a configuration in another
    assembly mode that reaches the target there (the five-bar's elbows, the 3-RPR's
    platform, the other way): from home the motors take the mechanism elsewhere."""
    mod = controller_module(stem)
    robot = mod.Robot()
    kin = robot.kinematics
    others = _other_assembly(kin, stem, robot.joint_values, 3, seed=34)
    assert others, stem
    for y in others:
        target = _target(robot, y)
        planted = robot.joint_values.copy()
        planted[kin.actuated] = y[kin.actuated]
        assert robot._miss(_values(robot, planted), target) > robot.VERIFY_TOLERANCE
        answer = _answered_with(robot, monkeypatch, target, planted)
        _check_not_planted(robot, target, planted, answer)


@pytest.mark.parametrize("stem", LEGS)
def test_a_legs_answer_forward_does_not_reach_is_never_returned(stem):
    """From random starts, large moves: where ``forward`` of the legs' own answer misses the
    target, ``inverse`` does not return it."""
    mod = controller_module(stem)
    kin, xs = random_configurations(stem, 12, seed=33, spread=0.8)
    if len(xs) < 4:
        pytest.skip(f"{stem}: too few random assembled configurations")
    seen = 0
    for start in xs[:4]:
        robot = mod.Robot()
        try:
            robot.actuate(_values(robot, start))
        except mod.MperlError:
            continue
        for goal in xs[4:]:
            target = _target(robot, goal)
            legs = robot.kinematics.solve_actuators(robot.joint_values, target)
            if legs is None:
                continue
            if robot._miss(_values(robot, legs), target) <= robot.VERIFY_TOLERANCE:
                continue
            seen += 1
            try:
                answer = robot.inverse(target)
            except mod.Unreachable:
                continue
            _check_not_planted(robot, target, legs, answer)
    print(f"{stem}: {seen} legs' answers that forward does not reach")
    if stem == "gough_stewart":  # (15 of these pairs: the check is exercised)
        assert seen
