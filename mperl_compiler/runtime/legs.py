"""Closed-form kinematics of robots whose legs are distances (Stewart platforms, cable robots).

Inlined into generated controllers after ``core.py``.  A *distance leg* is a chain
``M0 · R_base(angles) · T(d, 0, 0) · R_end(z, y, x) · Mk`` from an anchor to the platform:
rotations about the base point, one slide, rotations about the end point.  With the platform
pose ``T`` known, the leg must reach ``W = T · G`` (G constant), so

* its length is the distance ``d = |o_W - o_M0|`` (the slide is the actuator),
* the base angles point the leg's x axis along ``o_W - o_M0``,
* the end angles are what is left of the rotation (a Z-Y-X decomposition),

and the forward kinematics is Newton's method on the platform pose alone (6 unknowns), with
the analytic derivative of every length: ``∂d/∂p = u``, ``∂d/∂ω = (R·g) × u``.
"""

from __future__ import annotations

import numpy as np

# inline: strip-begin
from .core import axis_angle_matrix

# inline: strip-end


def _nearest(options: np.ndarray, near: np.ndarray, lo: np.ndarray, hi: np.ndarray, periodic):
    """Per leg, the option (rows of angle triples, each wrapped by 2π towards ``near``)
    closest to ``near`` with every angle inside its limits (a full-turn joint has none: its
    angle is wrapped into its range).  ``options``: (k, L, m).  Returns the chosen (L, m)
    angles and a mask of the legs where some option fits."""
    wrapped = options + 2 * np.pi * np.round((near - options) / (2 * np.pi))
    fits = periodic | ((wrapped >= lo - 1e-12) & (wrapped <= hi + 1e-12))
    inside = np.all(fits, axis=2)  # (k, L)
    cost = np.where(inside, np.sum((wrapped - near) ** 2, axis=2), np.inf)
    pick = np.argmin(cost, axis=0)
    legs = np.arange(options.shape[1])
    chosen = wrapped[pick, legs]
    chosen = np.where(periodic, lo + np.mod(chosen - lo, 2 * np.pi), chosen)
    return chosen, np.isfinite(cost[pick, legs])


def _rot(axis: int, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices about one axis for a vector of angles: (L, 3, 3)."""
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros(angle.shape + (3, 3))
    a, b = (axis + 1) % 3, (axis + 2) % 3
    R[..., axis, axis] = 1.0
    R[..., a, a], R[..., a, b], R[..., b, a], R[..., b, b] = c, -s, s, c
    return R


def _euler_zyx(R: np.ndarray) -> np.ndarray:
    """Both Z-Y-X triples (yaw, pitch, roll) with ``R = Rz·Ry·Rx``: (2, L, 3)."""
    yaw = np.arctan2(R[:, 1, 0], R[:, 0, 0])
    pitch = np.arctan2(-R[:, 2, 0], np.hypot(R[:, 0, 0], R[:, 1, 0]))
    roll = np.arctan2(R[:, 2, 1], R[:, 2, 2])
    first = np.stack([yaw, pitch, roll], axis=1)
    second = np.stack([yaw + np.pi, np.pi - pitch, roll + np.pi], axis=1)
    return np.stack([first, second])


class DistanceLegs:
    """Every leg of a platform robot, solved in closed form from the platform pose."""

    def __init__(self, data: dict, kin):
        self.kin = kin
        self.legs = data["legs"]
        self.M0 = np.array([leg["M0"] for leg in self.legs], dtype=float)  # (L, 4, 4)
        self.G = np.array([leg["G"] for leg in self.legs], dtype=float)
        self.g = self.G[:, :3, 3]  # platform-frame point each leg reaches
        self.o0 = self.M0[:, :3, 3]  # each leg's base point
        self.length = np.array([leg["length"] for leg in self.legs], dtype=int)
        # Planar legs (R-P-R: one hinge at each end, about z) and spatial ones (U/S-P-S).
        planar = np.array([len(leg["base"]) == 1 for leg in self.legs])
        self.planar, self.spatial = np.flatnonzero(planar), np.flatnonzero(~planar)
        spatial = [self.legs[j] for j in self.spatial]
        self.base2 = np.array([leg["base"][:2] for leg in spatial], dtype=int).reshape(-1, 2)
        self.has_roll = np.array([len(leg["base"]) == 3 for leg in spatial], dtype=bool)
        self.roll = np.array([leg["base"][-1] for leg in spatial], dtype=int)  # the idle spin
        self.end = np.array([leg["end"] for leg in spatial], dtype=int).reshape(-1, 3)
        hinged = [self.legs[j] for j in self.planar]
        self.hinge0 = np.array([leg["base"][0] for leg in hinged], dtype=int)
        self.hinge1 = np.array([leg["end"][0] for leg in hinged], dtype=int)

    # ---- inverse: one platform pose -> every variable
    def lengths(self, T: np.ndarray) -> np.ndarray:
        ends = self.g @ T[:3, :3].T + T[:3, 3]
        return np.linalg.norm(ends - self.o0, axis=1)

    def solve(self, T: np.ndarray, x0: np.ndarray) -> np.ndarray | None:
        """All leg variables reaching platform pose ``T``, angles nearest ``x0``; None where
        a leg cannot (length or angle out of its limits).  All legs at once."""
        kin = self.kin
        W = T @ self.G  # (L, 4, 4): where each leg's end-rotation frame must be
        v = np.einsum("lji,lj->li", self.M0[:, :3, :3], W[:, :3, 3] - self.o0)
        d = np.linalg.norm(v, axis=1)
        i = self.length
        if np.any(d < 1e-12) or np.any(d < kin.lo[i] - 1e-12) or np.any(d > kin.hi[i] + 1e-12):
            return None
        x = x0.copy()
        x[i] = d
        if self.spatial.size and not self._spatial(W[self.spatial], v[self.spatial], x0, x):
            return None
        if self.planar.size and not self._planar(W[self.planar], v[self.planar], x0, x):
            return None
        return x

    def _spatial(self, W: np.ndarray, v: np.ndarray, x0: np.ndarray, x: np.ndarray) -> bool:
        """U/S-P-S legs: base angles point the slide along ``v``, the end's Z-Y-X angles
        take what is left of the rotation."""
        kin = self.kin
        M0R = self.M0[self.spatial, :3, :3]
        u = v / np.linalg.norm(v, axis=1)[:, None]
        yaw = np.arctan2(u[:, 1], u[:, 0])
        pitch = np.arctan2(-u[:, 2], np.hypot(u[:, 0], u[:, 1]))
        b = self.base2
        options = np.stack([np.stack([yaw, pitch], 1), np.stack([yaw + np.pi, np.pi - pitch], 1)])
        base, ok = _nearest(options, x0[b], kin.lo[b], kin.hi[b], kin.periodic[b])
        if not np.all(ok):
            return False
        roll = np.where(self.has_roll, x0[self.roll], 0.0)
        R1 = _rot(2, base[:, 0]) @ _rot(1, base[:, 1]) @ _rot(0, roll)
        R_end = np.swapaxes(M0R @ R1, 1, 2) @ W[:, :3, :3]
        e = self.end
        end, ok = _nearest(_euler_zyx(R_end), x0[e], kin.lo[e], kin.hi[e], kin.periodic[e])
        if not np.all(ok):
            return False
        x[b] = base
        x[e] = end
        return True

    def _planar(self, W: np.ndarray, v: np.ndarray, x0: np.ndarray, x: np.ndarray) -> bool:
        """R-P-R legs: the base hinge points the slide along ``v`` (which must lie in the
        hinge's plane), the end hinge takes the rest (which must be a turn about z)."""
        kin = self.kin
        d = np.linalg.norm(v, axis=1)
        if np.any(np.abs(v[:, 2]) > 1e-9 * np.maximum(d, 1.0)):
            return False
        h0, h1 = self.hinge0, self.hinge1
        yaw = np.arctan2(v[:, 1], v[:, 0])
        base, ok = _nearest(
            yaw[None, :, None],
            x0[h0][:, None],
            kin.lo[h0][:, None],
            kin.hi[h0][:, None],
            kin.periodic[h0][:, None],
        )
        if not np.all(ok):
            return False
        M0R = self.M0[self.planar, :3, :3]
        R_end = np.swapaxes(M0R @ _rot(2, base[:, 0]), 1, 2) @ W[:, :3, :3]
        if np.any(np.abs(R_end[:, 2, 2] - 1.0) > 1e-9):
            return False
        turn = np.arctan2(R_end[:, 1, 0], R_end[:, 0, 0])
        end, ok = _nearest(
            turn[None, :, None],
            x0[h1][:, None],
            kin.lo[h1][:, None],
            kin.hi[h1][:, None],
            kin.periodic[h1][:, None],
        )
        if not np.all(ok):
            return False
        x[h0] = base[:, 0]
        x[h1] = end[:, 0]
        return True

    # ---- forward: actuator values -> platform pose, Newton from the current pose
    def forward(self, T0: np.ndarray, lengths: np.ndarray, tol: float, max_iter: int = 50):
        """Platform pose with these leg lengths, by Gauss–Newton from ``T0`` (the current
        pose, so the nearest assembly), halving steps that would not reduce the error."""
        T = T0.copy()
        r = self.lengths(T) - lengths
        cost = float(r @ r)
        for _ in range(max_iter):
            if np.max(np.abs(r)) < tol:
                return T, float(np.max(np.abs(r))), True
            R, p = T[:3, :3], T[:3, 3]
            arm = self.g @ R.T  # R·g for every leg
            diff = arm + p - self.o0
            u = diff / np.linalg.norm(diff, axis=1)[:, None]
            J = np.hstack([u, np.cross(arm, u)])  # ∂d/∂(p, ω)
            step = np.linalg.solve(J.T @ J + 1e-12 * np.eye(6), -(J.T @ r))
            for _halving in range(12):
                trial = _moved(T, step)
                r_new = self.lengths(trial) - lengths
                cost_new = float(r_new @ r_new)
                if cost_new < cost:
                    T, r, cost = trial, r_new, cost_new
                    break
                step = step * 0.5
            else:
                break
        err = float(np.max(np.abs(r)))
        return T, err, err < tol


def _moved(T: np.ndarray, step: np.ndarray) -> np.ndarray:
    """``T`` translated by ``step[:3]`` and turned by the world rotation vector ``step[3:]``."""
    out = T.copy()
    out[:3, 3] = T[:3, 3] + step[:3]
    out[:3, :3] = axis_angle_matrix(step[3:]) @ T[:3, :3]
    return out
