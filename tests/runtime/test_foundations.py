"""The runtime's foundations checked against independent math: ``se3`` (algebraic
properties), ``frames`` (a helical joint: two motions on one variable), ``lm`` (the batched
solver answers as the single one does) and the closed-form registry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mperl_compiler.runtime import se3
from mperl_compiler.runtime.closed_form import SOLVERS, ClosedForm, ClosedFormLegs
from mperl_compiler.runtime.frames import KinematicFrame
from mperl_compiler.runtime.kinematics import Kinematics
from mperl_compiler.runtime.lm import solve_least_squares, solve_least_squares_many

RNG = np.random.default_rng(7)


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_axis_rotations_are_rotations_about_their_axis(axis):
    angles = RNG.uniform(-4, 4, 20)
    R = se3.axis_rotation(axis, angles)
    assert np.allclose(R @ np.swapaxes(R, 1, 2), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(R), 1.0)
    assert np.allclose(R[:, :, axis], np.eye(3)[axis])  # the axis stays put
    # the rotation vector is the axis times the angle (wrapped into (-π, π])
    wrapped = np.remainder(angles + math.pi, 2 * math.pi) - math.pi
    assert np.allclose(se3.rotvec(R), np.eye(3)[axis] * wrapped[:, None], atol=1e-9)
    assert np.allclose(se3.axis_rotation(2, 0.3), _rz(0.3))
    M = se3.axis_rotation4(axis, angles)
    assert np.allclose(M[:, :3, :3], R) and np.allclose(M[:, 3], [0, 0, 0, 1])


def test_exp_and_log_are_inverse():
    u = RNG.normal(size=(50, 3))
    w = u / np.linalg.norm(u, axis=1, keepdims=True) * RNG.uniform(0, 3, (50, 1))  # below π
    R = se3.axis_angle_matrices(w)
    assert np.allclose(se3.rotvec(R), w, atol=1e-9)
    for v, Rv in zip(w[:5], R[:5]):
        assert np.allclose(se3.axis_angle_matrix(v), Rv, atol=1e-12)
        e, _ = se3.log_error(Rv)
        assert np.allclose(e, v, atol=1e-9)


def test_rpy_and_zyx_agree_with_axis_products():
    r, p, y = 0.3, -0.7, 1.9
    expected = se3.axis_rotation(2, y) @ se3.axis_rotation(1, p) @ se3.axis_rotation(0, r)
    assert np.allclose(se3.rpy_matrix(r, p, y), expected)
    assert np.allclose(se3.zyx_matrices(np.array([y]), np.array([p]), np.array([r]))[0], expected)
    triples = se3.euler_zyx(expected[None])
    for yaw, pitch, roll in triples[:, 0]:
        assert np.allclose(se3.rpy_matrix(roll, pitch, yaw), expected)


def test_motion_matrix():
    assert np.allclose(se3.motion_matrix(se3.ROT, 2, 0.4)[:3, :3], _rz(0.4))
    T = se3.motion_matrix(se3.TRANS, 1, 0.25)
    assert np.allclose(T[:3, 3], [0, 0.25, 0]) and np.allclose(T[:3, :3], np.eye(3))


def test_a_helical_joint_is_two_motions_on_one_variable():
    """A screw (``Helical(lead)``): a turn about z by q and a slide along z by lead·q/2π, on
    one variable, between two constant offsets.  Pose against the product written out,
    Jacobian against finite differences."""
    lead = 0.004
    M0, M1 = se3.pose_matrix((0.1, -0.2, 0.3), (0.2, 0.1, -0.4)), se3.pose_matrix((0.0, 0.05, 0.0))
    frame = KinematicFrame(
        {
            "name": "screw",
            "consts": [M0.tolist(), np.eye(4).tolist(), M1.tolist()],
            "ops": [[se3.ROT, 2, 0, 1.0, 0.0], [se3.TRANS, 2, 0, lead / (2 * math.pi), 0.0]],
        },
        1,
    )
    assert frame.variables == [0]
    q = RNG.uniform(-10, 10, (6, 1))
    T, J = frame.evaluate(q)
    for k, (qk,) in enumerate(q):
        screw = np.eye(4)
        screw[:3, :3] = _rz(qk)
        screw[2, 3] = lead * qk / (2 * math.pi)
        assert np.allclose(T[k], M0 @ screw @ M1, atol=1e-12)
    h = 1e-6
    Tp, _ = frame.evaluate(q + h)
    Tm, _ = frame.evaluate(q - h)
    v = (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * h)
    dR = (Tp[:, :3, :3] - Tm[:, :3, :3]) / (2 * h)
    W = dR @ np.swapaxes(T[:, :3, :3], 1, 2)  # [ω]×
    w = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], 1)
    assert np.allclose(J[:, :3, 0], v, atol=1e-7)
    assert np.allclose(J[:, 3:, 0], w, atol=1e-7)
    # the slide's rate: lead/2π along the screw's axis
    axis = M0[:3, :3] @ [0, 0, 1.0]
    assert np.allclose(J[:, 3:, 0], axis, atol=1e-12)


def test_batched_least_squares_answers_as_the_single_one():
    """Both solve a two-link arm's position targets from the same starts to the same
    answers (independent check: the answers reach their targets)."""
    model = {
        "variables": [
            {"name": "a", "role": "actuated", "lo": -3.0, "hi": 3.0, "unit": "rad"},
            {"name": "b", "role": "actuated", "lo": -3.0, "hi": 3.0, "unit": "rad"},
        ],
        "frames": [
            {
                "name": "tip",
                "consts": [
                    np.eye(4).tolist(),
                    se3.pose_matrix((1, 0, 0)).tolist(),
                    se3.pose_matrix((0.7, 0, 0)).tolist(),
                ],
                "ops": [[0, 2, 0, 1.0, 0.0], [0, 2, 1, 1.0, 0.0]],
            }
        ],
        "closures": [],
        "end_effector": 0,
        "plan": [{"unknowns": [0, 1], "closures": [], "task": True}],
        "task_rows": [0, 1, 2],
    }
    kin = Kinematics(model)
    targets = np.array([[1.2, 0.6, 0.0], [0.5, 1.1, 0.0], [0.2, 1.3, 0.0]])
    starts = np.full((3, 2), 0.3)

    def fun_many(X, rows):
        T, J = kin.frames[0].evaluate(X)
        return T[:, :3, 3] - targets[rows], J[:, :3]

    X, err, ok = solve_least_squares_many(
        fun_many, starts, [0, 1], kin.lo, kin.hi, kin.periodic, 1e-12, max_iter=200
    )
    assert ok.all() and (err < 1e-12).all()
    for x, t, s in zip(X, targets, starts):
        fun = lambda y, t=t: (kin.pose(y)[:3, 3] - t, kin.frames[0].evaluate(y[None])[1][0][:3])  # noqa: E731
        single = solve_least_squares(fun, s, [0, 1], kin.lo, kin.hi, kin.periodic, 1e-12)
        assert single.ok
        assert np.allclose(kin.pose(x)[:3, 3], t, atol=1e-11)
        assert np.allclose(single.x, x, atol=1e-8)  # the same branch from the same start


def test_every_solver_is_registered_behind_the_one_interface():
    assert {"legs", "points", "cranks", "ur_arm", "serial"} <= set(SOLVERS)
    for key in ("legs", "points", "cranks"):
        assert issubclass(SOLVERS[key], ClosedFormLegs)
    assert issubclass(SOLVERS["ur_arm"], ClosedForm)


def test_the_straight_line_code_of_a_helical_joint_matches_the_product():
    """The generated per-frame code (``model/symbolic.py``, what a controller runs for one
    configuration) of a frame with a screw's two motions on one variable equals the
    general product of motions, pose and Jacobian."""
    import math as m

    from mperl_compiler.model.symbolic import frame_function

    lead = 0.01
    data = {
        "name": "screw",
        "consts": [
            se3.pose_matrix((0.1, 0, 0.2), (0.3, 0, 0)).tolist(),
            np.eye(4).tolist(),
            se3.pose_matrix((0, 0.05, 0)).tolist(),
        ],
        "ops": [[se3.ROT, 2, 0, 1.0, 0.0], [se3.TRANS, 2, 0, lead / (2 * math.pi), 0.0]],
    }
    scope: dict = {"math": m}
    exec(frame_function(data, 1, "_frame"), scope)  # the code a controller holds for it
    fast = KinematicFrame(data, 1)
    fast.fast = scope["_frame"]
    slow = KinematicFrame(data, 1)
    for q in RNG.uniform(-7, 7, 5):
        T1, J1 = fast.evaluate(np.array([[q]]))
        T2, J2 = slow.evaluate(np.array([[q], [q]]))  # a batch of two: the general path
        assert np.allclose(T1[0], T2[0], atol=1e-12) and np.allclose(J1[0], J2[0], atol=1e-12)
