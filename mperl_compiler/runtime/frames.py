"""The robot's frames and closures as data: each frame a product of constant 4x4 matrices
and elementary motions, each closure two frames that must agree.

A frame is ``M0 · op1(q) · M1 · op2(q) · ... · Mk``, each op ``(kind, axis, variable, coeff,
offset)`` a rotation (``ROT``) or translation (``TRANS``) along a local axis by ``coeff *
q[variable] + offset``.  A joint may carry several ops on one variable (a helical joint: a
turn about z and a slide along z by ``lead / 2π`` per radian); each adds its own column term
to the Jacobian.  Frames are evaluated for a batch of configurations at once (``q`` of shape
``(B, n)``); the Jacobian is geometric (twist of the frame origin in the world, rows vx vy vz
wx wy wz) and exact.  For one configuration the generated straight-line code (``fast``)
replaces the loop."""

from __future__ import annotations

import numpy as np

from .se3 import ROT, TRANS, rotation_error


class KinematicFrame:
    """A frame as a product of constant matrices and elementary motions (see the module doc)."""

    def __init__(self, data: dict, n: int):
        self.name: str = data["name"]
        self.consts = [np.asarray(m, dtype=float) for m in data["consts"]]
        self.ops = [tuple(op) for op in data["ops"]]
        self.n = n
        self.variables = sorted({int(op[2]) for op in self.ops})
        # Skip multiplying by identities: most constants between joint ops are identity.
        # (``np.allclose(m, I, atol=0)`` written out: it cost 0.1 ms a matrix, seconds over a
        # long chain's frames.)
        eye = np.eye(4)
        self._identity = [bool(np.all(np.abs(m - eye) <= 1e-5 * eye)) for m in self.consts]
        # Generated straight-line code for one configuration (see model/symbolic.py).
        self.fast = None

    def evaluate(self, q: np.ndarray, jacobian: bool = True):
        """Pose ``(B, 4, 4)`` and Jacobian ``(B, 6, n)`` at configurations ``q`` ``(B, n)``."""
        B = q.shape[0]
        if B == 1 and self.fast is not None:
            return self._evaluate_fast(q[0], jacobian)
        T = np.broadcast_to(self.consts[0], (B, 4, 4)).copy()
        records = []
        for k, (kind, axis, var, coeff, offset) in enumerate(self.ops):
            value = coeff * q[:, var] + offset
            if kind == ROT:
                a, b = (axis + 1) % 3, (axis + 2) % 3
                if jacobian:
                    records.append((ROT, var, coeff, T[:, :3, axis].copy(), T[:, :3, 3].copy()))
                c, s = np.cos(value)[:, None], np.sin(value)[:, None]
                ca, cb = T[:, :3, a].copy(), T[:, :3, b]
                T[:, :3, a] = c * ca + s * cb
                T[:, :3, b] = c * cb - s * ca
            else:
                if jacobian:
                    records.append((TRANS, var, coeff, T[:, :3, axis].copy(), None))
                T[:, :3, 3] += value[:, None] * T[:, :3, axis]
            if not self._identity[k + 1]:
                T = T @ self.consts[k + 1]
        if not jacobian:
            return T, None
        return T, _columns(records, T[:, :3, 3], B, self.n)

    def _evaluate_fast(self, q: np.ndarray, jacobian: bool):
        p, R, columns = self.fast(q.tolist())
        T = np.empty((1, 4, 4))
        T[0, :3, :3] = np.reshape(R, (3, 3))
        T[0, :3, 3] = p
        T[0, 3] = (0.0, 0.0, 0.0, 1.0)
        if not jacobian:
            return T, None
        J = np.zeros((1, 6, self.n))
        if columns:
            cols = np.array(columns, dtype=float)
            J[0][:, cols[:, 0].astype(int)] = cols[:, 1:].T
        return T, J


def _skew_apply(v: np.ndarray, J: np.ndarray) -> np.ndarray:
    """``[v]× · J`` for ``v (B,3)`` and ``J (B,3,n)`` (written out: ``np.cross`` with axis
    arguments costs more than the whole product here)."""
    vx, vy, vz = v[:, 0, None], v[:, 1, None], v[:, 2, None]
    Jx, Jy, Jz = J[:, 0], J[:, 1], J[:, 2]
    return np.stack([vy * Jz - vz * Jy, vz * Jx - vx * Jz, vx * Jy - vy * Jx], axis=1)


def _columns(records: list, p: np.ndarray, B: int, n: int) -> np.ndarray:
    """The Jacobian ``(B, 6, n)`` from the motions' records: every turn's ``ω × (p - o)``
    and ``ω``, every slide's axis, all motions at once (one ``np.cross`` per motion was
    most of a long chain's evaluation), summed per variable in the motions' order."""
    J = np.zeros((n, B, 6))
    if not records:
        return J.transpose(1, 2, 0).copy()
    turn = np.array([kind == ROT for kind, *_ in records])
    w = np.stack([r[3] for r in records])  # (motions, B, 3)
    origin = np.stack([p if r[4] is None else r[4] for r in records])
    coeff = np.array([r[2] for r in records])[:, None, None]
    lin = np.where(turn[:, None, None], np.cross(w, p[None] - origin), w)
    ang = np.where(turn[:, None, None], w, 0.0)
    np.add.at(J, np.array([r[1] for r in records]), coeff * np.concatenate([lin, ang], axis=2))
    return J.transpose(1, 2, 0).copy()


class Closure:
    """Two frames that must agree on a pose, a position, or a position and one axis."""

    SIZES = {"pose": 6, "position": 3, "position+axis": 6}

    def __init__(self, data: dict):
        self.kind: str = data["kind"]
        self.a: int = data["a"]
        self.b: int = data["b"]
        self.axis: int = data.get("axis", 2)
        self.vertex: str = data["vertex"]
        self.size = self.SIZES[self.kind]

    def residual(self, poses, jacs):
        Ta, Tb = poses[self.a], poses[self.b]
        Ja, Jb = jacs[self.a], jacs[self.b]
        r_pos = Ta[:, :3, 3] - Tb[:, :3, 3]
        J_pos = Ja[:, :3] - Jb[:, :3]
        if self.kind == "position":
            return r_pos, J_pos
        if self.kind == "pose":
            r_rot, J_rot = rotation_error(Ta[:, :3, :3], Tb[:, :3, :3], Ja[:, 3:] - Jb[:, 3:])
            return np.concatenate([r_pos, r_rot], 1), np.concatenate([J_pos, J_rot], 1)
        za, zb = Ta[:, :3, self.axis], Tb[:, :3, self.axis]
        J_axis = -_skew_apply(za, Ja[:, 3:]) + _skew_apply(zb, Jb[:, 3:])
        return np.concatenate([r_pos, za - zb], 1), np.concatenate([J_pos, J_axis], 1)

    def mismatch(self, poses) -> np.ndarray:
        """Per configuration, the largest difference of the compared entries of the two
        poses (B, 4, 4) (no Jacobians)."""
        Ta, Tb = poses[self.a], poses[self.b]
        gap = np.abs(Ta[:, :3, 3] - Tb[:, :3, 3]).max(1)
        if self.kind == "pose":
            return np.maximum(gap, np.abs(Ta[:, :3, :3] - Tb[:, :3, :3]).max((1, 2)))
        if self.kind == "position+axis":
            return np.maximum(gap, np.abs(Ta[:, :3, self.axis] - Tb[:, :3, self.axis]).max(1))
        return gap


def task_residual(T: np.ndarray, J: np.ndarray, target: np.ndarray):
    """End-effector error against a 3-vector (position) or a 4x4 (pose) target."""
    if target.shape == (3,):
        return T[:, :3, 3] - target, J[:, :3]
    Rt = np.broadcast_to(target[:3, :3], T[:, :3, :3].shape)
    r_rot, J_rot = rotation_error(T[:, :3, :3], Rt, J[:, 3:])
    return np.concatenate([T[:, :3, 3] - target[:3, 3], r_rot], 1), np.concatenate(
        [J[:, :3], J_rot], 1
    )
