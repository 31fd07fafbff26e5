"""The cable robot's straight-path certificate (``DistanceLegs.clear_paths``), checked against
the cable geometry written out here: wherever it calls a path clear, every cable length
along it, sampled densely, is inside its limits and the 8x6 Jacobian (finite differences
of those lengths) keeps rank 6; a path that leaves a limit between its ends is refused;
and the targets it lets through are where ``forward`` takes the robot."""

from __future__ import annotations

import numpy as np
import pytest

from tests.robots import controller_module, random_configurations
from tests.test_kinematics import CABLE_CORNERS, cable_end

CORNERS = np.array(CABLE_CORNERS, dtype=float)
ENDS = np.array([cable_end(c) for c in CABLE_CORNERS])


def _rotation(w: np.ndarray) -> np.ndarray:
    theta = float(np.linalg.norm(w))
    if theta < 1e-15:
        return np.eye(3)
    k = w / theta
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * K @ K


def _log(R: np.ndarray) -> np.ndarray:
    theta = np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return axis * (theta / (2 * np.sin(theta))) if theta > 1e-12 else 0.5 * axis


def _lengths(p: np.ndarray, R: np.ndarray) -> np.ndarray:
    return np.linalg.norm(p + ENDS @ R.T - CORNERS, axis=1)


def _path(T0: np.ndarray, T1: np.ndarray, samples: int):
    """Poses along the straight path: the origin on a line, the turn about one axis."""
    w = _log(T1[:3, :3] @ T0[:3, :3].T)
    for t in np.linspace(0.0, 1.0, samples):
        yield T0[:3, 3] + t * (T1[:3, 3] - T0[:3, 3]), _rotation(t * w) @ T0[:3, :3]


def _sigma_min(p: np.ndarray, R: np.ndarray, h: float = 1e-6) -> float:
    """The smallest singular value of ∂lengths/∂(p, ω), by central differences."""
    J = np.empty((len(CORNERS), 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = h
        plus = _lengths(p + e[:3], _rotation(e[3:]) @ R)
        minus = _lengths(p - e[:3], _rotation(-e[3:]) @ R)
        J[:, j] = (plus - minus) / (2 * h)
    return float(np.linalg.svd(J, compute_uv=False)[-1])


@pytest.fixture(scope="module")
def cable():
    mod = controller_module("cable_robot")
    robot = mod.Robot()
    kin, configs = random_configurations("cable_robot", 60, seed=23, spread=0.8)
    targets = np.array([kin.pose(x) for x in configs])
    return mod, robot, targets


def test_the_geometry_here_is_the_robots(cable):
    mod, robot, targets = cable
    legs = robot._kin.legs
    for T in targets[:5]:
        _, _, d = legs._reach(T[:3, :3], T[:3, 3])
        np.testing.assert_allclose(d, _lengths(T[:3, 3], T[:3, :3]), atol=1e-12)


def test_a_clear_path_is_inside_every_limit_and_never_singular(cable):
    mod, robot, targets = cable
    kin = robot._kin
    lo, hi = kin.lo[kin.legs.actuators], kin.hi[kin.legs.actuators]
    T0 = robot.pose
    clear = kin.legs.clear_paths(T0, targets)
    assert clear.mean() >= 0.8  # far targets too: the bounds are not so coarse as to say no
    for T in targets[clear][:25]:
        for p, R in _path(T0, T, 301):
            d = _lengths(p, R)
            assert np.all(d >= lo - 1e-9) and np.all(d <= hi + 1e-9)
            assert _sigma_min(p, R) > 1e-6


def test_a_path_leaving_a_limit_between_its_ends_is_refused(cable):
    """Limits tightened so that both ends are inside but the path's middle is not: a cable
    that pays out more in the middle of the path than at either end, or reels in more."""
    mod, robot, targets = cable
    kin = robot._kin
    T0 = robot.pose
    act = kin.legs.actuators
    refused = 0
    for T in targets:
        along = np.array([_lengths(p, R) for p, R in _path(T0, T, 201)])
        top = along.max(0) - np.maximum(along[0], along[-1])
        dip = np.minimum(along[0], along[-1]) - along.min(0)
        for excess, bound in ((top, kin.hi), (dip, kin.lo)):
            leg = int(np.argmax(excess))
            if excess[leg] < 1e-3:
                continue  # this path's lengths all peak (or bottom out) at an end
            saved = bound[act[leg]]
            inner = along[:, leg].max() if bound is kin.hi else along[:, leg].min()
            # just inside the extreme: only a sliver of the path is out, likely between samples
            bound[act[leg]] = inner + (0.01 if bound is kin.lo else -0.01) * excess[leg]
            try:
                assert not kin.legs.clear_paths(T0, T[None])[0]
            finally:
                bound[act[leg]] = saved
            refused += 1
    assert refused >= 5


def test_what_it_lets_through_is_where_the_lengths_take_the_robot(cable):
    """Targets that Newton from home at once cannot find (it stalls where the lengths fit
    only in the least-squares sense) but the path certificate reaches: ``inverse`` answers
    them, and ``forward`` of the answer lands on the target."""
    mod, robot, targets = cable
    kin = robot._kin
    legs, T0 = kin.legs, robot.pose
    stalled = 0
    for T in targets:
        _, _, ok = legs.forward(T0, _lengths(T[:3, 3], T[:3, :3]), kin.tol)
        if ok or not legs.clear_paths(T0, T[None])[0]:
            continue
        stalled += 1
        q = robot.inverse(T)
        np.testing.assert_allclose(
            [q[f"C{i + 1}.length"] for i in range(8)], _lengths(T[:3, 3], T[:3, :3]), atol=1e-9
        )
        np.testing.assert_allclose(robot.forward(q), T, atol=1e-7)
    assert stalled >= 1
