"""``Robot.inverse_many``: the same answers as one ``inverse`` call per target (the closed-form
legs of platform robots solve them together), NaN and False where a target is unreachable."""

from __future__ import annotations

import numpy as np
import pytest

from mperl_compiler.runtime import legs
from tests.robots import analysis, controller_module, random_configurations


def _targets(stem: str, count: int):
    a = analysis(stem)
    kin, configs = random_configurations(stem, count, seed=21)
    poses = [kin.pose(x) for x in configs]
    if a.mobility.task == "position":
        return [T[:3, 3].copy() for T in poses] + [np.array([40.0, 0.0, 0.0])]
    far = np.eye(4)
    far[:3, 3] = (40.0, 0.0, 0.0)
    return poses + [far]


@pytest.mark.parametrize("stem", ["gough_stewart", "cable_robot", "planar_3rpr", "delta"])
def test_inverse_many_is_inverse_of_each(stem):
    mod = controller_module(stem)
    robot = mod.Robot()
    before = robot.state
    targets = _targets(stem, 25)
    values, reached = robot.inverse_many(targets)
    assert robot.state == before
    assert values.shape == (len(targets), len(robot.actuators))
    for t, row, ok in zip(targets, values, reached):
        try:
            q = robot.inverse(t)
        except mod.Unreachable:
            assert not ok and np.all(np.isnan(row))
            continue
        assert ok
        assert np.max(np.abs(row - [q[n] for n in robot.actuators])) < 1e-9
    assert reached[:-1].all() and not reached[-1]  # the far target is out of reach


def test_inverse_many_checks_its_targets():
    robot = controller_module("gough_stewart").Robot()
    with pytest.raises(ValueError, match="sequence of points"):
        robot.inverse_many([[1.0, 2.0]])
    with pytest.raises(ValueError, match="finite"):
        robot.inverse_many([[0.0, 0.0, float("nan")]])
    bad = np.eye(4)[None].repeat(2, 0)
    bad[1, 0, 0] = 2.0
    with pytest.raises(ValueError, match="rotation"):
        robot.inverse_many(bad)


def test_batched_newton_is_the_single_newton():
    """``forward_many`` takes the steps ``forward`` takes: same poses from the same starts."""
    robot = controller_module("gough_stewart").Robot()
    kin = robot.kinematics
    rng = np.random.default_rng(3)
    starts, lengths = [], []
    for _ in range(20):
        T = kin.pose(robot.joint_values).copy()
        T[:3, 3] += rng.uniform(-0.05, 0.05, 3)
        starts.append(T)
        lengths.append(robot.joint_values[kin.legs.actuators] + rng.uniform(-0.08, 0.08, 6))
    starts, lengths = np.array(starts), np.array(lengths)
    T, err, ok = kin.legs.forward_many(starts, lengths, np.full(20, 1e-10))
    for b in range(20):
        Tb, eb, okb = kin.legs.forward(starts[b], lengths[b], 1e-10)
        assert okb == ok[b]
        if okb:
            assert np.max(np.abs(Tb - T[b])) < 1e-9


def test_nearest_and_pick_choose_alike():
    """The array and the plain-float choice of leg angles give the same answers."""
    rng = np.random.default_rng(4)
    for _ in range(300):
        k, m = rng.integers(1, 4), rng.integers(1, 4)
        options = rng.uniform(-8, 8, (k, 1, m))
        near = rng.uniform(-4, 4, (1, m))
        lo = rng.uniform(-3, 0, (1, m))
        hi = lo + rng.uniform(0.5, 7, (1, m))
        periodic = hi - lo >= 2 * np.pi
        chosen, ok = legs._nearest(options, near, lo, hi, periodic)
        picked = legs._pick(
            options[:, 0].tolist(),
            near[0].tolist(),
            lo[0].tolist(),
            hi[0].tolist(),
            periodic[0].tolist(),
        )
        assert ok[0] == (picked is not None)
        if picked is not None:
            assert np.allclose(chosen[0], picked, atol=1e-12)


def _forward_reaches(mod, robot, values, t) -> bool:
    """Whether ``forward(values)`` lands within 1e-6 of target ``t``."""
    try:
        pose = robot.forward(values)
    except mod.MperlError:
        return False
    if t.shape == (3,):
        return float(np.linalg.norm(pose[:3, 3] - t)) <= 1e-6
    return float(np.max(np.abs(pose - t))) <= 1e-6


@pytest.mark.parametrize("stem", ["gough_stewart", "cable_robot", "planar_3rpr"])
def test_inverse_of_lengths_alone_is_the_full_solve(stem):
    """Where no leg angle can refuse a pose, ``inverse`` solves the lengths alone: where that
    answers, the full solve of every variable (not following the motors there: neither
    does ``inverse``) gives the same values; for a far target, one across a singularity
    (the pose mirrored through the base plane) and, for planar legs, poses off their
    plane, it does not answer, and ``inverse`` raises as the full solve says."""
    mod = controller_module(stem)
    robot = mod.Robot()
    kin, x0 = robot.kinematics, robot.joint_values
    assert kin.legs.values_suffice
    targets = _targets(stem, 15)
    far = targets.pop()
    home = kin.pose(x0)
    mirror = home.copy()
    M = np.diag([1.0, 1.0, -1.0])
    mirror[:3, :3], mirror[:3, 3] = M @ home[:3, :3] @ M, M @ home[:3, 3]
    answered = 0
    for t in targets + [T[:3, 3].copy() for T in targets[:5]]:
        fast = kin.solve_actuators(x0, t)
        if fast is None:
            continue
        answered += 1
        x, _, ok = kin.solve_target(x0, t, robot._rng, same_mode=False)
        assert ok and np.max(np.abs(fast[kin.actuated] - x[kin.actuated])) < 1e-12
        q = robot.inverse(t)
        if _forward_reaches(mod, robot, {n: fast[kin.index[n]] for n in robot.actuators}, t):
            assert max(abs(q[n] - x[kin.index[n]]) for n in robot.actuators) < 1e-12
        else:  # forward refuses the legs' own values (a point: some orientation of it): the
            # full solver's answer, which forward does reproduce (issue #20)
            assert _forward_reaches(mod, robot, q, t)
    assert answered >= len(targets)  # every pose target, and most points
    refused = [far, mirror] if stem == "gough_stewart" else [far]
    if stem == "planar_3rpr":  # lifted off the plane; tilted out of it
        lifted, tilted = home.copy(), home.copy()
        lifted[2, 3] += 0.01
        tilted[:3, :3] = mod.axis_angle_matrix(np.array([0.05, 0.0, 0.0])) @ home[:3, :3]
        refused += [lifted, tilted]
    for t in refused:
        assert kin.solve_actuators(x0, t) is None
        assert not kin.solve_target(x0, t, robot._rng)[2]
        with pytest.raises(mod.Unreachable):
            robot.inverse(t)


@pytest.mark.parametrize("stem", ["gough_stewart", "planar_3rpr"])
def test_sides_are_the_sign_of_the_leg_lengths_jacobian(stem):
    """``sides`` against the determinant of the leg lengths' derivative by the platform's
    motion (its slides and turns: all six, or the plane's three), by central differences of
    |p + R·g − a| from each leg's platform point g and base point a."""
    from tests.model.test_crank_legs import _finite_difference_sign

    mod = controller_module(stem)
    robot = mod.Robot()
    legs = robot.kinematics.legs
    home = robot.pose
    rng = np.random.default_rng(4)
    planar = stem == "planar_3rpr"
    seen = set()
    for _ in range(80):
        T = home.copy()
        turn = np.array([0.0, 0.0, rng.normal()]) if planar else rng.normal(size=3) * 0.5
        T[:3, :3] = mod.axis_angle_matrix(turn) @ home[:3, :3]
        T[:3, 3] += rng.normal(size=3) * 0.2 * (np.array([1, 1, 0]) if planar else 1)

        def lengths(d, T=T):
            slide = np.array([d[0], d[1], 0.0]) if planar else d[:3]
            spin = np.array([0.0, 0.0, d[2]]) if planar else d[3:]
            R = mod.axis_angle_matrix(spin) @ T[:3, :3]
            return np.linalg.norm(legs.g @ R.T + T[:3, 3] + slide - legs.o0, axis=1)

        side = legs.sides(T[None], None)[0]
        assert side == _finite_difference_sign(lengths, 3 if planar else 6)
        assert legs.side(T, None) == side  # one pose, plain floats
        seen.add(side)
    assert seen == {-1.0, 1.0}


@pytest.mark.parametrize("stem", ["gough_stewart", "planar_3rpr", "cable_robot"])
def test_one_pose_in_plain_floats_is_the_batched_lengths(stem):
    """``actuator_values`` (one pose, plain floats) gives ``lengths_many``'s lengths, refusals
    and sides on 600 random poses: near home, far out of the legs' strokes, and for the
    planar legs lifted off or tilted out of their plane."""
    mod = controller_module(stem)
    robot = mod.Robot()
    legs, home = robot.kinematics.legs, robot.pose
    rng = np.random.default_rng(8)
    refused = 0
    for k in range(600):
        T = home.copy()
        T[:3, :3] = mod.axis_angle_matrix(rng.normal(size=3) * 0.4) @ home[:3, :3]
        T[:3, 3] += rng.normal(size=3) * (0.1 if k % 4 else 1.0)
        if stem == "planar_3rpr" and k % 3:  # in the plane, or just off it
            T[:3, :3] = mod.axis_angle_matrix(np.array([0.0, 0.0, rng.normal()])) @ home[:3, :3]
            T[2, 3] = home[2, 3] + (0.0 if k % 3 == 1 else 1e-6)
        one, side = legs.actuator_values(T, robot.joint_values)
        lengths, ok = legs.lengths_many(T[None])
        sides = legs.sides(T[None], None)
        assert (one is not None) == bool(ok[0])
        if one is None:
            refused += 1
            continue
        assert np.max(np.abs(one - lengths[0])) < 1e-12
        assert (side is None) == (sides is None) and (side is None or side == sides[0])
    assert 20 < refused < 580
