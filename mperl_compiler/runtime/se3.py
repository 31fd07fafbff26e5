"""Rigid motions: the one home of rotations about an axis, roll-pitch-yaw, rotation
vectors (the log map and its inverse) and the Z-Y-X angles the closed forms use.

Plain numpy (and plain floats where a function runs in every Newton step); batched forms
take a leading batch axis.  ``ROT`` and ``TRANS`` number the two elementary motions of the
model's frames (``frames.py``)."""

from __future__ import annotations

import math

import numpy as np

ROT, TRANS = 0, 1


def axis_rotation(axis: int, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices about axis 0, 1 or 2 (x, y, z) for an array of angles: (..., 3, 3)."""
    angle = np.asarray(angle, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros(angle.shape + (3, 3))
    a, b = (axis + 1) % 3, (axis + 2) % 3
    R[..., axis, axis] = 1.0
    R[..., a, a], R[..., a, b], R[..., b, a], R[..., b, b] = c, -s, s, c
    return R


def axis_rotation4(axis: int, angle) -> np.ndarray:
    """``axis_rotation`` as homogeneous 4x4 matrices: (..., 4, 4)."""
    angle = np.asarray(angle, dtype=float)
    M = np.zeros(angle.shape + (4, 4))
    M[..., :3, :3] = axis_rotation(axis, angle)
    M[..., 3, 3] = 1.0
    return M


def motion_matrix(kind: int, axis: int, value: float) -> np.ndarray:
    """The 4x4 of one elementary motion: a rotation (``ROT``) by ``value`` about local axis
    ``axis``, or a translation (``TRANS``) by ``value`` along it."""
    if kind == ROT:
        return axis_rotation4(axis, value)
    M = np.eye(4)
    M[axis, 3] = value
    return M


def skew(v: np.ndarray) -> np.ndarray:
    """The cross-product matrix ``[v]×`` of a 3-vector."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``R_z(yaw)·R_y(pitch)·R_x(roll)`` (the contract's order)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def pose_matrix(position, rpy=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The 4x4 pose at ``position`` turned by ``rpy_matrix(*rpy)``."""
    T = np.eye(4)
    T[:3, :3] = rpy_matrix(*rpy)
    T[:3, 3] = position
    return T


def zyx_matrices(yaw: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """``Rz(yaw)·Ry(pitch)·Rx(roll)`` for vectors of angles: (L, 3, 3)."""
    cz, sz, cy, sy, cx, sx = (f(a) for a in (yaw, pitch, roll) for f in (np.cos, np.sin))
    R = np.empty(yaw.shape + (3, 3))
    R[..., 0, 0], R[..., 1, 0], R[..., 2, 0] = cz * cy, sz * cy, -sy
    R[..., 0, 1] = cz * sy * sx - sz * cx
    R[..., 1, 1] = sz * sy * sx + cz * cx
    R[..., 2, 1] = cy * sx
    R[..., 0, 2] = cz * sy * cx + sz * sx
    R[..., 1, 2] = sz * sy * cx - cz * sx
    R[..., 2, 2] = cy * cx
    return R


def euler_zyx(R: np.ndarray) -> np.ndarray:
    """Both Z-Y-X triples (yaw, pitch, roll) with ``R = Rz·Ry·Rx``: (2, L, 3)."""
    yaw = np.arctan2(R[:, 1, 0], R[:, 0, 0])
    pitch = np.arctan2(-R[:, 2, 0], np.hypot(R[:, 0, 0], R[:, 1, 0]))
    roll = np.arctan2(R[:, 2, 1], R[:, 2, 2])
    first = np.stack([yaw, pitch, roll], axis=1)
    second = np.stack([yaw + np.pi, np.pi - pitch, roll + np.pi], axis=1)
    return np.stack([first, second])


def rotvec(R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis × angle) of rotation matrices ``R`` of shape ``(..., 3, 3)``."""
    skew = np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]],
        axis=-1,
    )
    cos = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) * 0.5, -1.0, 1.0)
    sin = 0.5 * np.linalg.norm(skew, axis=-1)
    angle = np.arctan2(sin, cos)
    small = sin < 1e-7
    scale = np.where(small, 0.5 + angle**2 / 12.0, angle / (2.0 * np.where(small, 1.0, sin)))
    out = skew * scale[..., None]
    near_pi = small & (cos < 0)
    if np.any(near_pi):  # angle ≈ π: the axis comes from R + I = 2·u·uᵀ
        flat_R, flat_out = R.reshape(-1, 3, 3), out.reshape(-1, 3)
        flat_skew, flat_angle = skew.reshape(-1, 3), angle.reshape(-1)
        for i in np.flatnonzero(near_pi.ravel()):
            S = flat_R[i] + np.eye(3)
            u = S[:, int(np.argmax(np.diagonal(S)))]
            u = u / np.linalg.norm(u)
            if u @ flat_skew[i] < 0:
                u = -u
            flat_out[i] = u * flat_angle[i]
        out = flat_out.reshape(out.shape)
    return out


def axis_angle_matrix(v: np.ndarray) -> np.ndarray:
    """The rotation matrix of rotation vector ``v`` (Rodrigues' formula, in plain floats:
    it runs in every Newton step)."""
    x, y, z = float(v[0]), float(v[1]), float(v[2])
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-12:
        return np.eye(3)
    s, c = math.sin(angle), 1.0 - math.cos(angle)
    x, y, z = x / angle, y / angle, z / angle
    return np.array(
        (
            (1.0 - c * (y * y + z * z), c * x * y - s * z, c * x * z + s * y),
            (c * x * y + s * z, 1.0 - c * (x * x + z * z), c * y * z - s * x),
            (c * x * z - s * y, c * y * z + s * x, 1.0 - c * (x * x + y * y)),
        )
    )


def axis_angle_matrices(w: np.ndarray) -> np.ndarray:
    """``axis_angle_matrix`` for rotation vectors ``w`` (B, 3): (B, 3, 3)."""
    angle = np.sqrt((w * w).sum(1))
    safe = np.where(angle < 1e-12, 1.0, angle)
    k = w / safe[:, None]
    K = np.zeros((len(w), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = k[:, 2], -k[:, 1], k[:, 0]
    s, c = np.sin(angle)[:, None, None], (1.0 - np.cos(angle))[:, None, None]
    R = np.eye(3) + s * K + c * (K @ K)
    R[angle < 1e-12] = np.eye(3)
    return R


def log_error(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation vector ``e`` of one rotation matrix and the inverse left Jacobian
    ``J_l⁻¹(e)``: for ``R(t) = exp([ω t]) R``, ``de/dt = J_l⁻¹(e)·ω``, so Gauss–Newton on a
    rotation error with the geometric Jacobian converges quadratically."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    cos = max(-1.0, min(1.0, (tr - 1.0) * 0.5))
    sx, sy, sz = R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]
    sin = 0.5 * math.sqrt(sx * sx + sy * sy + sz * sz)
    angle = math.atan2(sin, cos)
    if sin < 1e-7 and cos < 0:  # angle ≈ π: no usable derivative direction; plain log
        return rotvec(R[None])[0], np.eye(3)
    scale = 0.5 + angle * angle / 12.0 if sin < 1e-7 else angle / (2.0 * sin)
    e = np.array((sx * scale, sy * scale, sz * scale))
    P = np.array(((0.0, -e[2], e[1]), (e[2], 0.0, -e[0]), (-e[1], e[0], 0.0)))
    if angle < 1e-6:
        k = 1.0 / 12.0
    elif math.pi - angle < 1e-3:
        return e, np.eye(3)
    else:
        k = 1.0 / angle**2 - (1.0 + cos) / (2.0 * angle * sin)
    return e, np.eye(3) - 0.5 * P + k * (P @ P)


def rotation_error(Ra: np.ndarray, Rb: np.ndarray, Jw: np.ndarray):
    """Error ``log(Ra·Rbᵀ)`` (batch) and its Jacobian from the angular-velocity rows ``Jw``
    (the difference of the two frames' ``ω`` rows)."""
    M = Ra @ np.swapaxes(Rb, 1, 2)
    if M.shape[0] == 1:
        e, Jinv = log_error(M[0])
        return e[None], (Jinv @ Jw[0])[None]
    return rotvec(M), Jw
