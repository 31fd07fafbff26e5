"""Recognise six-joint arms of the Universal Robots family, whose inverse kinematics has a
closed form (``runtime/analytic6r.py``), from the runtime end-effector frame alone.

The test is geometric, on the joint axes at ``q = 0`` (lines in the world): a serial chain
of exactly six rotations, each of its own actuated variable, with

* axes 1 and 2 perpendicular and intersecting (the shoulder),
* axes 2, 3 and 4 parallel and distinct (the planar elbow: two non-zero link lengths),
* axes 4 and 5 perpendicular and intersecting, axes 5 and 6 perpendicular and intersecting
  (the offset wrist: d4, d5 along the axes, nothing else).

Every such chain, however it was written, equals ``B · A1(θ1) ··· A6(θ6) · E`` with the
standard Denavit–Hartenberg joints ``Ai = Rz(θi)·T(ai, 0, di)·Rx(αi)`` of one canonical
UR form, ``α = (π/2, 0, 0, π/2, -π/2, 0)``, ``a = (0, a2, a3, 0, 0, 0)``,
``d = (d1, 0, 0, d4, d5, d6)``, and ``θi = θ0_i + σi·q_i`` (``σi = ±1``), where ``B`` and
``E`` are constant base and tool transforms (product of exponentials: the chain turns about
its q = 0 axes).  The DH frames are built from the axis lines; the result is checked against
the frame's own forward kinematics at random configurations, so a recognition error can only
return None (the numeric solver stays in charge), never a wrong model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..runtime.se3 import ROT, axis_rotation4
from .controller_model import KinematicCore

TOL = 1e-9  # geometric tests (unit directions; lengths relative to the arm's size)


def _rotation(axis: int, angle: float) -> np.ndarray:
    return axis_rotation4(axis, angle)


def _frame_product(consts: list[np.ndarray], ops: list, q: np.ndarray) -> np.ndarray:
    """``M0 · op1(q) · M1 ··· Mk`` for rotation-only ops (the runtime's own definition)."""
    T = consts[0].copy()
    for k, (_kind, axis, var, coeff, offset) in enumerate(ops):
        T = T @ _rotation(int(axis), coeff * q[int(var)] + offset) @ consts[k + 1]
    return T


def dh_matrix(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """Standard Denavit–Hartenberg joint ``Rz(θ)·T(a, 0, d)·Rx(α)``."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


ALPHA = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)


def ur_forward(data: dict, q) -> np.ndarray:
    """The recognised model's pose ``B · ΠAi(θ0_i + σi·q[var_i]) · E`` (for checks/tests)."""
    d1, a2, a3, d4, d5, d6 = (data[k] for k in ("d1", "a2", "a3", "d4", "d5", "d6"))
    d, a = (d1, 0.0, 0.0, d4, d5, d6), (0.0, a2, a3, 0.0, 0.0, 0.0)
    T = np.asarray(data["base"], dtype=float)
    for i in range(6):
        theta = data["theta0"][i] + data["sign"][i] * q[data["joints"][i]]
        T = T @ dh_matrix(theta, d[i], a[i], ALPHA[i])
    return T @ np.asarray(data["tool"], dtype=float)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _closest_on_first(p1, u1, p2, u2) -> np.ndarray:
    """Point of line 1 nearest line 2 (non-parallel lines)."""
    w = p1 - p2
    b, d, e = u1 @ u2, u1 @ w, u2 @ w
    t = (b * e - d) / (1.0 - b * b)
    return p1 + t * u1


def _line_distance(p1, u1, p2, u2) -> float:
    n = np.cross(u1, u2)
    norm = np.linalg.norm(n)
    if norm < TOL:
        return float(np.linalg.norm(np.cross(p2 - p1, u1)))
    return float(abs((p2 - p1) @ n) / norm)


def _angle_about(x_from: np.ndarray, x_to: np.ndarray, axis: np.ndarray) -> float:
    return math.atan2(float(np.cross(x_from, x_to) @ axis), float(x_from @ x_to))


def _pose(x: np.ndarray, z: np.ndarray, o: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, o
    return T


@dataclass(frozen=True)
class URArmSpec:
    """The ``ur_arm`` data of ``runtime/analytic6r.py``: the canonical UR form's
    Denavit–Hartenberg lengths, each joint's variable, sign and offset, base and tool."""

    joints: tuple[int, ...]
    sign: tuple[float, ...]
    theta0: tuple[float, ...]
    lengths: tuple[float, ...]  # d1, a2, a3, d4, d5, d6
    base: np.ndarray
    tool: np.ndarray

    def to_dict(self) -> dict:
        out = {"joints": list(self.joints), "sign": list(self.sign), "theta0": list(self.theta0)}
        out.update(zip(LENGTHS, self.lengths))
        out["base"] = self.base.tolist()
        out["tool"] = self.tool.tolist()
        return out


LENGTHS = ("d1", "a2", "a3", "d4", "d5", "d6")


def _chain(core: KinematicCore):
    """The end-effector frame's constants and ops if it is a serial chain of six rotations
    of six distinct, actuated, whole-radian variables (±1 coefficients), else None."""
    if core.closures:
        return None
    variables = core.variables
    frame = core.frames[core.end_effector]
    ops = [tuple(op) for op in frame.ops]
    if len(variables) != 6 or len(ops) != 6:
        return None
    if any(v.role != "actuated" or v.unit != "rad" for v in variables):
        return None
    if any(int(op[0]) != ROT or abs(abs(float(op[3])) - 1.0) > 1e-15 for op in ops):
        return None
    if sorted(int(op[2]) for op in ops) != list(range(6)):
        return None
    consts = list(frame.consts)
    for M in consts:
        R = M[:3, :3]
        if M.shape != (4, 4) or not np.allclose(R @ R.T, np.eye(3), atol=1e-12):
            return None
        if abs(np.linalg.det(R) - 1.0) > 1e-12 or not np.allclose(M[3], (0, 0, 0, 1)):
            return None
    return consts, ops


def ur_arm(core: KinematicCore) -> URArmSpec | None:
    """The ``ur_arm`` data for ``runtime/analytic6r.py``, or None if the robot is not a
    UR-type 6R arm (see the module doc for the criteria)."""
    chain = _chain(core)
    if chain is None:
        return None
    consts, ops = chain
    p, u, tip = _axis_lines(consts, ops)
    scale = max(1.0, max(float(np.linalg.norm(x - p[0])) for x in (*p, tip[:3, 3])))
    tol = TOL * scale
    if not _ur_shaped(p, u, tol):
        return None
    frames = _dh_frames(p, u, tip, tol)
    if frames is None:
        return None
    data = _dh_data(ops, tip, *frames)
    if abs(data["a2"]) < tol or abs(data["a3"]) < tol:
        return None
    # The model must reproduce the chain exactly, or it is not used.
    rng = np.random.default_rng(12345)
    for q in [np.zeros(6), *rng.uniform(-math.pi, math.pi, (16, 6))]:
        if np.max(np.abs(ur_forward(data, q) - _frame_product(consts, ops, q))) > tol:
            return None
    return URArmSpec(
        tuple(data["joints"]),
        tuple(data["sign"]),
        tuple(data["theta0"]),
        tuple(data[k] for k in LENGTHS),
        np.round(data["base"], 15),
        np.round(data["tool"], 15),
    )


def _axis_lines(consts: list[np.ndarray], ops: list):
    """Joint axes at q = 0 as world lines (points, directions signed by the coefficient),
    and the tip's pose."""
    T = consts[0].copy()
    points, dirs = [], []
    for k, (_kind, axis, _var, coeff, offset) in enumerate(ops):
        points.append(T[:3, 3].copy())
        dirs.append(float(np.sign(coeff)) * T[:3, int(axis)].copy())
        T = T @ _rotation(int(axis), offset) @ consts[k + 1]
    return points, dirs, T


def _ur_shaped(p: list, u: list, tol: float) -> bool:
    """Axes 2, 3, 4 parallel; 1-2, 4-5 and 5-6 perpendicular and intersecting."""

    def parallel(i: int, j: int) -> bool:
        return float(np.linalg.norm(np.cross(u[i], u[j]))) < TOL

    def meet_square(i: int, j: int) -> bool:  # perpendicular and intersecting
        return abs(float(u[i] @ u[j])) < TOL and _line_distance(p[i], u[i], p[j], u[j]) < tol

    return (
        parallel(1, 2)
        and parallel(2, 3)
        and meet_square(0, 1)
        and meet_square(3, 4)
        and meet_square(4, 5)
    )


def _dh_frames(p: list, u: list, tip: np.ndarray, tol: float):
    """DH frames 0..6 from the lines, ``(sign, z, x, o)``; None for coincident elbow axes.
    Joint i turns about z_{i-1} = σi·u_i."""
    sign = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    z = [u[0], u[1], None, None, u[4], u[5], u[5]]
    sign[2] = 1.0 if u[2] @ z[1] > 0 else -1.0
    sign[3] = 1.0 if u[3] @ z[1] > 0 else -1.0
    z[2] = z[3] = z[1]
    x: list = [None] * 7
    o: list = [None] * 7
    x[1] = _unit(np.cross(z[0], z[1]))  # α1 = +π/2
    x[0] = x[1]  # θ0_1 = 0
    o[1] = _closest_on_first(p[1], u[1], p[0], u[0])  # where axes 1 and 2 meet
    o[0] = p[0]
    for i in (2, 3):  # parallel axes: common normal through the previous origin (d = 0)
        w = p[i] - o[i - 1]
        o[i] = p[i] + u[i] * float(-(w @ u[i]))
        v = o[i] - o[i - 1]
        if np.linalg.norm(v) < tol:
            return None  # coincident axes: no planar elbow (a2 = 0 or a3 = 0)
        x[i] = _unit(v)
        if x[i] @ x[i - 1] < 0:  # the sign that continues the previous x (θ0 near 0)
            x[i] = -x[i]
    o[4] = _closest_on_first(p[3], u[3], p[4], u[4])  # axes 4 and 5 meet
    x[4] = _unit(np.cross(z[3], z[4]))  # α4 = +π/2
    o[5] = _closest_on_first(p[4], u[4], p[5], u[5])  # axes 5 and 6 meet
    x[5] = _unit(np.cross(z[5], z[4]))  # α5 = -π/2
    x[6] = x[5]
    o[6] = o[5] + z[5] * float((tip[:3, 3] - o[5]) @ z[5])  # the tool point's foot on axis 6
    return sign, z, x, o


def _dh_data(ops: list, tip: np.ndarray, sign, z, x, o) -> dict:
    """The canonical form's joints, signs, offsets and lengths, base and tool."""
    theta0 = [_angle_about(x[i], x[i + 1], z[i]) for i in range(6)]
    data = {
        "joints": [int(op[2]) for op in ops],
        "sign": sign,
        "theta0": theta0,
        "d1": float((o[1] - o[0]) @ z[0]),
        "a2": float((o[2] - o[1]) @ x[2]),
        "a3": float((o[3] - o[2]) @ x[3]),
        "d4": float((o[4] - o[3]) @ z[3]),
        "d5": float((o[5] - o[4]) @ z[4]),
        "d6": float((o[6] - o[5]) @ z[5]),
        "base": _pose(x[0], z[0], o[0]),
        "tool": np.linalg.inv(_pose(x[6], z[6], o[6])) @ tip,
    }
    return data
