"""The compiler's batched shortcuts give what their one-at-a-time originals give: the motor
loads over many configurations (``batch_loads``) against ``MotorLoads.loads`` at each, the
cable robot's actuator Jacobians against ``actuator_jacobian``, the mesh mass properties
against trimesh's (and a box's closed form), and the continuation map's assembly check
against a point that is in another assembly mode."""

from __future__ import annotations

import numpy as np
import pytest

from mperl_compiler.analysis.batch_loads import loads_many
from mperl_compiler.analysis.cables import actuator_jacobians
from mperl_compiler.analysis.workspace import BatchSolver, _depths, _follows
from mperl_compiler.backends.tree import mass_properties
from mperl_compiler.runtime.statics import MotorLoads
from tests.robots import analysis


def _assembled(a, count: int, seed: int) -> np.ndarray:
    """Configurations of ``a``'s robot near home (assembled, for closed loops)."""
    kin = a.kinematics()
    home = np.asarray(a.home, dtype=float)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        x = home.copy()
        x[kin.actuated] += rng.uniform(-0.05, 0.05, kin.actuated.size)
        x, ok = kin.project(np.clip(x, kin.lo, kin.hi))
        if ok:
            out.append(x)
    return np.array(out)


@pytest.mark.parametrize("stem", ["single_scara", "delta", "cable_robot"])
def test_batched_loads_equal_each_point(stem):
    a = analysis(stem)
    statics = MotorLoads(a.kinematics(), a.runtime["loads"])
    X = _assembled(a, 6, 1)
    assert len(X) >= 3
    one = np.array([statics.loads(x) for x in X])
    assert np.abs(one).max() > 1e-3  # gravity loads something
    np.testing.assert_allclose(loads_many(statics, X), one, rtol=1e-9, atol=1e-9)
    assert loads_many(statics, X[:0]).shape == (0, one.shape[1])


def test_batched_cable_jacobians_equal_each_point():
    a = analysis("cable_robot")
    kin = a.kinematics()
    X = _assembled(a, 5, 2)
    for V, x in zip(actuator_jacobians(kin, X), X):
        np.testing.assert_allclose(V, kin.actuator_jacobian(x), rtol=1e-9, atol=1e-9)


def test_mass_properties_of_a_box_and_against_trimesh():
    trimesh = pytest.importorskip("trimesh")
    box = trimesh.creation.box((0.1, 0.2, 0.3))
    R = trimesh.transformations.rotation_matrix(0.7, (1, 2, 3))[:3, :3]
    tris = np.asarray(box.triangles) @ R.T + (1.0, -2.0, 0.5)
    volume, com, inertia = mass_properties(tris)
    assert volume == pytest.approx(0.006, rel=1e-12)
    np.testing.assert_allclose(com, (1.0, -2.0, 0.5), atol=1e-12)
    own = volume / 12 * np.diag([0.2**2 + 0.3**2, 0.1**2 + 0.3**2, 0.1**2 + 0.2**2])
    np.testing.assert_allclose(inertia, R @ own @ R.T, atol=1e-15)
    theirs = trimesh.triangles.mass_properties(tris, density=1.0)
    assert volume == theirs.volume
    assert np.array_equal(inertia, theirs.inertia)


def test_follow_check_refuses_the_other_assembly_mode():
    """A five-bar's tip reached in home's mode follows from home; another assembly of home's
    motor angles (the passive joints solved from random starts: the tip elsewhere) does
    not."""
    a = analysis("dual_scara")
    kin = a.kinematics()
    home = np.asarray(a.home, dtype=float)
    near = _assembled(a, 3, 3)
    assert _follows(kin, np.repeat(home[None], len(near), 0), near).all()
    rng = np.random.default_rng(4)
    starts = np.repeat(home[None], 40, 0)
    starts[:, kin.passive] = rng.uniform(-np.pi, np.pi, (40, kin.passive.size))
    X, _, ok = BatchSolver(kin, None, kin.passive).solve(starts, None)
    tips = kin.evaluate(X, [kin.ee], jacobian=False)[0][kin.ee][:, :3, 3]
    other = ok & (np.abs(tips - kin.pose(home)[:3, 3]).max(1) > 1e-3)
    assert other.any()  # a five-bar has a second assembly mode
    assert not _follows(kin, np.repeat(home[None], int(other.sum()), 0), X[other]).any()


def test_depths_follow_parents():
    assert _depths(np.array([-1, 0, 1, 0, 2])).tolist() == [0, 1, 2, 1, 3]
