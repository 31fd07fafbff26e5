"""Closed-form inverse kinematics of six-joint arms of the Universal Robots family.

The compiler (``model/analytic6r.py``)
has rewritten the chain as ``T = B · A1(θ1) ··· A6(θ6) · E`` with standard DH joints
``Ai = Rz(θi)·T(ai, 0, di)·Rx(αi)``, ``α = (π/2, 0, 0, π/2, -π/2, 0)``,
``a = (0, a2, a3, 0, 0, 0)``, ``d = (d1, 0, 0, d4, d5, d6)`` and ``θi = θ0_i + σi·q_i``.
For a target ``T06 = B⁻¹·T·E⁻¹`` (columns X, Y, Z, P) the classic derivation gives up to
eight solutions:

* θ1: axes 2, 3, 4 are parallel to ``z1 = (sin θ1, -cos θ1, 0)`` and the wrist point
  ``p5 = P - d6·Z`` lies ``d4`` along it: ``p5 · z1 = d4`` (two roots, shoulder left/right);
* θ5: ``Z · z1 = cos θ5`` and ``w = R06ᵀ·z1 = (sin θ5 cos θ6, -sin θ5 sin θ6, cos θ5)``:
  ``θ5 = atan2(±|w_xy|, w_z)`` (wrist flip), then θ6 from ``w_x, w_y``;
* θ3, θ2, θ4: the planar 2R elbow in frame 1 (law of cosines, two roots), and the sum
  ``θ2 + θ3 + θ4`` from the direction of ``x4``.

Each solution is wrapped into the joint limits (towards the current configuration), and
they are tried nearest first, each verified by the model's own forward kinematics.
Singular cases keep the current value of the joint that is free there: θ6 when the wrist
axes 4 and 6 align (sin θ5 = 0), θ1 when the wrist point is on the base axis (d4 = 0 only).
"""

from __future__ import annotations

import math

import numpy as np

from .closed_form import ClosedForm, solver

TWO_PI = 2.0 * math.pi
SINGULAR = 1e-10  # |sin θ5| (or the wrist point's distance from axis 1) below this: singular
VERIFY = 1e-9  # largest pose error (entries of the 3x4 [R | p]) a solution may have


@solver("ur_arm")
class URArm(ClosedForm):
    """Closed-form inverse kinematics of one UR-type arm (data from ``model/analytic6r``)."""

    def __init__(self, data: dict, kin):
        self.kin = kin
        self.joints = [int(j) for j in data["joints"]]
        self.sign = [float(s) for s in data["sign"]]
        self.theta0 = [float(t) for t in data["theta0"]]
        self.d1, self.a2, self.a3 = float(data["d1"]), float(data["a2"]), float(data["a3"])
        self.d4, self.d5, self.d6 = float(data["d4"]), float(data["d5"]), float(data["d6"])
        base = np.asarray(data["base"], dtype=float)
        tool = np.asarray(data["tool"], dtype=float)
        eye = np.eye(4)
        self.base_inv = None if np.array_equal(base, eye) else np.linalg.inv(base)
        self.tool_inv = None if np.array_equal(tool, eye) else np.linalg.inv(tool)
        self.lo = [float(kin.lo[j]) for j in self.joints]
        self.hi = [float(kin.hi[j]) for j in self.joints]
        # A range of exactly one turn has its ends at one angle: crossing them is the short
        # way (as ``Kinematics._distance`` measures it), so its cost stays the wrapped step.
        self._one_turn = [abs(h - lo - TWO_PI) <= 1e-9 for lo, h in zip(self.lo, self.hi)]
        self._per_joint = list(zip(self.sign, self.theta0, self.lo, self.hi, self._one_turn))

    # ---- all solutions in DH angles
    def solutions(self, T: np.ndarray, x0: list[float]) -> list[list[float]]:
        """Every closed-form solution ``(θ1..θ6)`` (DH angles, unwrapped) for pose ``T``;
        ``x0`` (all variables, a list) gives the free joint's value at a singularity."""
        if self.base_inv is not None:
            T = self.base_inv @ T
        if self.tool_inv is not None:
            T = T @ self.tool_inv
        (Xx, Yx, Zx, Px), (Xy, Yy, Zy, Py), (Xz, Yz, Zz, Pz) = T[:3].tolist()
        d1, a2, a3, d4, d5, d6 = self.d1, self.a2, self.a3, self.d4, self.d5, self.d6
        sign, theta0 = self.sign, self.theta0
        j1, j6 = self.joints[0], self.joints[5]
        # θ1: the wrist point p5 lies d4 along z1 = (sin θ1, -cos θ1, 0).
        wx, wy, wz = Px - d6 * Zx, Py - d6 * Zy, Pz - d6 * Zz
        r = math.hypot(wx, wy)
        if r < SINGULAR:
            if abs(d4) >= SINGULAR:
                return []
            theta1s = [theta0[0] + sign[0] * x0[j1]]  # on the base axis: θ1 is free
        else:
            s = d4 / r
            if abs(s) > 1.0:
                if abs(s) > 1.0 + 1e-12:
                    return []
                s = math.copysign(1.0, s)
            psi, alpha = math.atan2(wy, wx), math.asin(s)
            theta1s = [psi + alpha, psi + math.pi - alpha]
        out = []
        aa = 2.0 * a2 * a3
        for t1 in theta1s:
            c1, s1 = math.cos(t1), math.sin(t1)
            # w = R06ᵀ·z1 = (sin θ5 cos θ6, -sin θ5 sin θ6, cos θ5)
            ux, uy, uz = Xx * s1 - Xy * c1, Yx * s1 - Yy * c1, Zx * s1 - Zy * c1
            h = math.hypot(ux, uy)
            if h < SINGULAR:  # axes 4 and 6 aligned: θ6 is free, keep the current one
                wrists = [(math.atan2(0.0, uz), theta0[5] + sign[5] * x0[j6])]
            else:
                wrists = [
                    (math.atan2(h, uz), math.atan2(-uy, ux)),
                    (math.atan2(-h, uz), math.atan2(uy, -ux)),
                ]
            for t5, t6 in wrists:
                c5, s5, c6, s6 = math.cos(t5), math.sin(t5), math.cos(t6), math.sin(t6)
                # Frame 5's x and y in the world; frame 4's x and origin.
                x5x, x5y, x5z = c6 * Xx - s6 * Yx, c6 * Xy - s6 * Yy, c6 * Xz - s6 * Yz
                y5x, y5y, y5z = s6 * Xx + c6 * Yx, s6 * Xy + c6 * Yy, s6 * Xz + c6 * Yz
                x4x, x4y, x4z = c5 * x5x - s5 * Zx, c5 * x5y - s5 * Zy, c5 * x5z - s5 * Zz
                p4x, p4y, p4z = wx + d5 * y5x, wy + d5 * y5y, wz + d5 * y5z
                # The planar elbow in frame 1 (x1 = (c1, s1, 0), y1 = (0, 0, 1)).
                px, py = c1 * p4x + s1 * p4y, p4z - d1
                t234 = math.atan2(x4z, c1 * x4x + s1 * x4y)
                c3 = (px * px + py * py - a2 * a2 - a3 * a3) / aa
                if abs(c3) > 1.0:
                    if abs(c3) > 1.0 + 1e-12:
                        continue
                    c3 = math.copysign(1.0, c3)
                s3p = math.sqrt(max(0.0, 1.0 - c3 * c3))
                phi = math.atan2(py, px)
                for s3 in (s3p, -s3p) if s3p > 0.0 else (0.0,):
                    t3 = math.atan2(s3, c3)
                    t2 = phi - math.atan2(a3 * s3, a2 + a3 * c3)
                    out.append([t1, t2, t3, t234 - t2 - t3, t5, t6])
        return out

    # ---- the solution nearest x0
    def candidates(self, T: np.ndarray, x0: list[float]) -> list[tuple[float, list[float]]]:
        """``(squared distance to x0, joint values)`` of every solution that fits the joint
        limits, each joint wrapped by 2π to its representative nearest ``x0`` (all variables,
        a list), nearest first; not yet verified."""
        near = [x0[j] for j in self.joints]
        per_joint = self._per_joint
        remainder = math.remainder
        out = []
        for thetas in self.solutions(T, x0):
            q, cost = [], 0.0
            for t, n, (s, t0, lo, hi, one_turn) in zip(thetas, near, per_joint):
                step = remainder(s * (t - t0) - n, TWO_PI)  # to the representative nearest n
                v = n + step
                if not lo <= v <= hi:
                    if v > hi + 1e-12:
                        v -= TWO_PI
                    elif v < lo - 1e-12:
                        v += TWO_PI
                    if not lo - 1e-12 <= v <= hi + 1e-12:
                        break
                    v = min(max(v, lo), hi)
                    if not one_turn:
                        step = v - n
                q.append(v)
                cost += step * step
            else:
                out.append((cost, q))
        out.sort(key=lambda item: item[0])
        return out

    def solve(self, T: np.ndarray, x0: np.ndarray) -> np.ndarray | None:
        """The verified solution nearest ``x0`` (all variables), or None if there is none
        inside the limits (or none the closed form computes to within ``VERIFY``).  A point
        target (3-vector) keeps the current orientation."""
        T = np.asarray(T, dtype=float)
        if T.shape == (3,):
            point = T
            T = self.kin.pose(x0)
            T[:3, 3] = point
        (r00, r01, r02, p0), (r10, r11, r12, p1), (r20, r21, r22, p2) = T[:3].tolist()
        wanted = (p0, p1, p2, r00, r01, r02, r10, r11, r12, r20, r21, r22)
        fast = self.kin.frames[self.kin.ee].fast
        joints = self.joints
        start = x0.tolist()
        for _cost, q in self.candidates(T, start):
            x = start.copy()
            for j, v in zip(joints, q):
                x[j] = v
            if fast is not None:
                p, R, _ = fast(x)
                got = (*p, *R)
            else:
                M = self.kin.pose(np.array(x))
                got = (*M[:3, 3].tolist(), *M[:3, :3].ravel().tolist())
            if max([abs(a - b) for a, b in zip(got, wanted)]) <= VERIFY:
                return np.array(x)
        return None
