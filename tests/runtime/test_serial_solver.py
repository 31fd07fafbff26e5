"""The serial-arm solver's own parts (``runtime/serial.py``) against independent math: its
plain-float chain against the general batched evaluator and finite differences, its steps
ending at joint limits, and its closest miss."""

from __future__ import annotations

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.frontend import load
from mperl_compiler.runtime.kinematics import Kinematics
from mperl_compiler.runtime.serial import (
    AVOID,
    SerialArm,
    _gram3,
    _gram6,
    _halton,
    _solve3,
    _solve6,
    _spread,
)

ARM = """\
J1 = Revolute(yaw in (-2, 2), actuated)
J2 = Revolute(pitch in (-1.5, 1.5), actuated)
P3 = Prismatic(x in (0.1, 0.6), actuated)
J4 = Revolute(roll in (-pi, pi), actuated)
J5 = Revolute(pitch in (-2, 2), actuated)
J6 = Revolute(yaw in (-3, 3), actuated)
Arm = J1 -> Link(z=0.3, roll=0.4) -> J2 -> Link(x=0.1, y=-0.05) -> P3 -> J4 -> Link(x=0.2, pitch=-0.7) -> J5 -> Link(z=0.1) -> J6 -> Link(x=0.05, z=0.08)
Anchor(J1, (0.1, 0, 0.2), rpy=(0.1, 0.2, 0.3))
EndEffector(Arm.tail)
"""


@pytest.fixture(scope="module")
def kin():
    a = pipeline.analyse(load("serial6.mperl", ARM), {})
    return Kinematics(a.runtime)  # no generated code: SerialArm runs its plain-float chain


def test_plain_float_chain_matches_the_batched_evaluator(kin):
    arm = kin.serial
    assert isinstance(arm, SerialArm) and kin.frames[kin.ee].fast is None
    rng = np.random.default_rng(0)
    for _ in range(20):
        x = rng.uniform(kin.lo, kin.hi)
        T, J = kin.frames[kin.ee].evaluate(x[None])
        p, R, cols = arm.fast(x.tolist())
        assert np.allclose(p, T[0, :3, 3], atol=1e-14)
        assert np.allclose(np.reshape(R, (3, 3)), T[0, :3, :3], atol=1e-14)
        for var, *column in cols:
            assert np.allclose(column, J[0][:, var], atol=1e-13)


def test_jacobian_against_finite_differences(kin):
    arm = kin.serial
    x = np.random.default_rng(1).uniform(kin.lo, kin.hi) * 0.8
    p, R, cols = arm.fast(x.tolist())
    h = 1e-6
    for var, *column in cols:
        up, down = x.copy(), x.copy()
        up[var] += h
        down[var] -= h
        (pu, Ru, _), (pd, Rd, _) = arm.fast(up.tolist()), arm.fast(down.tolist())
        dp = (np.array(pu) - np.array(pd)) / (2 * h)
        dR = (np.reshape(Ru, (3, 3)) - np.reshape(Rd, (3, 3))) / (2 * h)
        W = dR @ np.reshape(R, (3, 3)).T  # [ω]×
        assert np.allclose(dp, column[:3], atol=1e-7)
        assert np.allclose((W[2, 1], W[0, 2], W[1, 0]), column[3:], atol=1e-7)


def test_round_trips_inside_the_limits(kin):
    rng = np.random.default_rng(2)
    x0 = (kin.lo + kin.hi) / 2
    for _ in range(30):
        own = rng.uniform(kin.lo, kin.hi)
        target = kin.pose(own)
        x, err, ok = kin.solve_target(x0, target, rng)
        assert ok and err < 1e-9
        assert np.all(x >= kin.lo) and np.all(x <= kin.hi)
        assert np.abs(kin.pose(x) - target).max() < 1e-9
        point = target[:3, 3]
        x, err, ok = kin.solve_target(x0, point, rng)
        assert ok and np.abs(kin.pose(x)[:3, 3] - point).max() < 1e-9


def test_a_point_beyond_the_reach_is_missed_by_its_distance(kin):
    """A point far out of reach: the closest miss is where the least-squares minimum ends
    (a start that stalls is taken on to it), no farther than the nearest of 4000 sampled
    reachable points, and it is the distance of the configuration returned."""
    rng = np.random.default_rng(3)
    x0 = (kin.lo + kin.hi) / 2
    far = np.array([5.0, 0.0, 0.2])
    x, miss, ok = kin.solve_target(x0, far, rng)
    assert not ok
    samples = rng.uniform(kin.lo, kin.hi, (4000, kin.n))
    points = kin.frames[kin.ee].evaluate(samples, jacobian=False)[0][:, :3, 3]
    assert miss <= np.linalg.norm(points - far, axis=1).min() + 1e-9
    assert miss == pytest.approx(np.linalg.norm(kin.pose(x)[:3, 3] - far))


def test_halton_points_are_spread():
    pts = _halton(256, 3)
    assert pts.min() > 0 and pts.max() < 1
    counts = np.histogram(pts[:, 0], bins=8, range=(0, 1))[0]
    assert counts.min() >= 30  # each eighth of the range gets its share (32)


@pytest.mark.parametrize("rows", [3, 6])
@pytest.mark.parametrize("n", [5, 6, 7, 9])
def test_damped_step_matches_numpy(rows, n):
    """``Jᵀ (J Jᵀ + λ I)⁻¹ e`` in plain floats against numpy's dense solve, from well
    conditioned to nearly singular Jacobians (a repeated column)."""
    gram, solve = (_gram3, _solve3) if rows == 3 else (_gram6, _solve6)
    rng = np.random.default_rng(n + rows)
    for trial in range(20):
        J = rng.normal(size=(6, n))
        if trial % 2:
            J[:, 1] = J[:, 0]  # rank-deficient in joint space
        e = rng.normal(size=6)
        lam = 10.0 ** rng.uniform(-10, 0)
        cols = tuple((k, *J[:, k].tolist()) for k in range(n))
        got = np.array(solve(gram(cols), cols, e.tolist(), lam))
        Jr = J[:rows]
        A = Jr @ Jr.T + lam * np.eye(rows)
        want = Jr.T @ np.linalg.solve(A, e[:rows])
        # both are rounded by about the condition number times the machine epsilon
        tol = max(1e-12, np.linalg.cond(A) * 1e-14) * max(1.0, np.abs(want).max())
        assert np.abs(got - want).max() <= tol


def test_a_step_past_the_limits_ends_at_them(kin):
    """A step that would take joints out of range: those joints end at their limit and the
    others take numpy's damped least-squares step for the error the held joints leave."""
    arm = kin.serial
    rng = np.random.default_rng(5)
    for _ in range(20):
        x = rng.uniform(kin.lo, kin.hi)
        q = x.tolist()
        p, R, cols = arm.fast(q)
        e = (rng.normal(size=6) * 2.0).tolist()
        lam = 1e-4
        step = _solve6(_gram6(cols), cols, e, lam)
        new = arm._at_limits(cols, _gram6(cols), e, q, step, lam, 6)
        qj = x[arm.joints]
        lo, hi = np.array(arm.lo), np.array(arm.hi)
        inside = np.array([t or (a <= v <= b) for t, a, b, v in zip(arm.turns, lo, hi, new)])
        assert inside.all()
        held = np.isclose(new, lo, atol=0) | np.isclose(new, hi, atol=0)
        J = np.array([c[1:] for c in cols]).T
        free = ~held
        left = np.array(e) - J[:, held] @ (np.array(new)[held] - qj[held])
        Jf = J[:, free]
        want = Jf.T @ np.linalg.solve(Jf @ Jf.T + lam * np.eye(6), left)
        moved = np.array(new)[free] - qj[free]
        # the free joints' step is the reduced solve (unless it was itself clipped last)
        assert np.allclose(moved, want, atol=1e-9) or held.sum() == arm.n


def _spread_by_hand(candidates, count, avoid):
    taken = []
    for c in candidates:
        if all(np.sum((c - o) ** 2) >= AVOID**2 for o in taken + list(avoid)):
            taken.append(c)
            if len(taken) == count:
                break
    return [t.tolist() for t in taken]


def test_spread_starts_keep_their_distance():
    rng = np.random.default_rng(6)
    for _ in range(30):
        candidates = rng.uniform(-1, 1, (int(rng.integers(0, 60)), 4))
        avoid = list(rng.uniform(-1, 1, (int(rng.integers(0, 3)), 4)))
        count = int(rng.integers(1, 10))
        assert np.allclose(
            np.reshape(_spread(candidates, count, avoid), (-1, 4)),
            np.reshape(_spread_by_hand(candidates, count, avoid), (-1, 4)),
        )
    assert _spread(np.zeros((0, 3)), 4, []) == []
