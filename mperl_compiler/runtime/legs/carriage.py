"""Carriage legs: an end effector riding a chain of passive joints of its own (a planar
cable robot's plate on an x-y table with a turntable, a gantry), held by distance legs
(cables, struts) -- ``carriage_legs`` in ``model/closed_form.py``.

The carriage reads ``M0 · T(Σ t_j·e_j) · R_a(θ) · Mk``: a platform pose ``T`` fixes its
joints (the translation and the turn of ``M0⁻¹·T·Mk⁻¹``, which must have no other part),
the legs' lengths are the distances from their anchors to their attachment points
(``DistanceLegs``), and the forward kinematics is Gauss-Newton on the carriage's few joints
with the analytic derivative of every length (``∂d/∂t_j = u·(R0·e_j)``,
``∂d/∂θ = u·(R0·(a × R_a(θ)·h))``), in plain floats: least squares where there are more
legs than joints (redundant actuation), exact where the lengths are consistent.
"""

from __future__ import annotations

import math

import numpy as np

from ..closed_form import LegValues, PoseFit, solver
from .common import LIMIT_SLACK, SHORTEST, _pick
from .distance import DistanceLegs

_ON_CARRIAGE = 1e-9  # how far a pose may be off the carriage's motions and still be one


def _turn(axis: int, angle: float) -> list[list[float]]:
    """The rotation by ``angle`` about coordinate axis ``axis``, as nested lists."""
    c, s = math.cos(angle), math.sin(angle)
    i, j = (axis + 1) % 3, (axis + 2) % 3
    R = [[0.0] * 3 for _ in range(3)]
    R[axis][axis] = 1.0
    R[i][i], R[i][j], R[j][i], R[j][j] = c, -s, s, c
    return R


@solver("carriage")
class CarriageLegs(DistanceLegs):
    """Distance legs on a carriage of passive joints, solved in closed form from the pose."""

    exact = True  # the pose fixes the carriage and the lengths: nothing else reaches it
    posed = True

    def __init__(self, data: dict, kin):
        super().__init__(data, kin)
        carriage = data["carriage"]
        self.C0 = np.array(carriage["M0"], dtype=float)
        self.Ck = np.array(carriage["Mk"], dtype=float)
        self.C0_inv, self.Ck_inv = np.linalg.inv(self.C0), np.linalg.inv(self.Ck)
        self.slides = [(int(a), int(v)) for a, v in carriage["slides"]]
        self.turn = None if carriage["turn"] is None else tuple(carriage["turn"])
        self.joints = np.array(
            [v for _, v in self.slides] + ([self.turn[1]] if self.turn else []), dtype=int
        )
        # The carriage's limits bound its joints: not every pose the Newton reaches is one;
        # where the legs' angles cannot leave theirs, the lengths and the carriage's joints
        # answer a pose (``actuator_values``).
        self.values_suffice = self.free
        self.free = False
        self.side_basis = None  # (the legs' Jacobian is on the carriage's joints, not six)
        self._float_tables(kin)

    def _float_tables(self, kin) -> None:
        """The constants of the plain-float paths (``forward``, ``solve``)."""
        # Per leg: its attachment point before the turn (``h = Mk·g``), its anchor in the
        # carriage's base frame (``M0⁻¹·o``), for ``forward`` in plain floats.
        h = self.g @ self.Ck[:3, :3].T + self.Ck[:3, 3]
        anchors = (self.o0 - self.C0[:3, 3]) @ self.C0[:3, :3]
        # In the turn's coordinates (i, j, its axis): the turn mixes i and j only.
        axis = self.turn[0] if self.turn is not None else 2
        self._ija = [(axis + 1) % 3, (axis + 2) % 3, axis]
        self._local = [
            (*hh[self._ija].tolist(), *oo[self._ija].tolist()) for hh, oo in zip(h, anchors)
        ]
        self._slots = [self._ija.index(a) for a, _ in self.slides]  # each slide's coordinate
        self._identity = bool(np.allclose(self.C0, np.eye(4)) and np.allclose(self.Ck, np.eye(4)))
        self._lo, self._hi = kin.lo[self.joints].tolist(), kin.hi[self.joints].tolist()
        self._periodic = kin.periodic[self.joints].tolist()
        # ``solve`` of one pose in plain floats where every leg is spatial (U/S-P-S: a
        # cable's two ends); numpy's per-call cost is most of the batched path on a few legs.
        self._spatial_floats = (
            [self._leg_floats(kin, j) for j in range(len(self.legs))]
            if len(self.spatial) == len(self.legs)
            else None
        )

    def _leg_floats(self, kin, j: int) -> tuple:
        """Leg ``j``'s constants and variables for ``_solve_floats``."""
        k = int(np.flatnonzero(self.spatial == j)[0])
        aim = self.base2[k].tolist()
        end = self.end[k].tolist()
        rows = aim + end
        limits = [kin.lo[rows].tolist(), kin.hi[rows].tolist(), kin.periodic[rows].tolist()]
        length = int(self.actuators[j])
        stroke = (
            max(float(kin.lo[length]) - LIMIT_SLACK, SHORTEST),
            float(kin.hi[length]) + LIMIT_SLACK,
            float(kin.lo[length]),
            float(kin.hi[length]),
        )
        roll = int(self.roll[k]) if self.has_roll[k] else None
        M0R, GR = self.M0[j, :3, :3], self.G[j, :3, :3]
        return (
            None if np.allclose(M0R, np.eye(3), atol=1e-15) else M0R.tolist(),
            self.o0[j].tolist(),
            None if np.allclose(GR, np.eye(3), atol=1e-15) else GR.tolist(),
            self.g[j].tolist(),
            length,
            stroke,
            aim,
            roll,
            end,
            limits,
        )

    def solve(self, T: np.ndarray, x0: np.ndarray) -> np.ndarray | None:
        """Every variable reaching pose ``T``, angles nearest ``x0``'s; None where a length,
        an angle or a carriage joint would leave its limits."""
        if self._spatial_floats is None:
            return super().solve(T, x0)
        q = self.carriage_joints(T)
        q = None if q is None else self._nearest(q, x0)
        if q is None:
            return None
        x = x0.copy()
        near = x0.tolist()
        TR, Tp = T[:3, :3].tolist(), T[:3, 3].tolist()
        for leg in self._spatial_floats:
            values = _spatial_leg(leg, TR, Tp, near)
            if values is None:
                return None
            for i, v in values:
                x[i] = v
        x[self.joints] = q
        return x

    # ---- the carriage: pose <-> joints
    def carriage_joints(self, T: np.ndarray) -> list[float] | None:
        """The carriage's joints (slides, then the turn) putting the end effector at ``T``,
        limits not checked; None where ``T`` is off the carriage's motions."""
        A = T if self._identity else self.C0_inv @ T @ self.Ck_inv
        R0, R1, R2 = A[:3].tolist()
        R, p = [R0[:3], R1[:3], R2[:3]], [R0[3], R1[3], R2[3]]
        i, j, a = self._ija
        slid = [k for k, _ in self.slides]
        if any(abs(p[k]) > _ON_CARRIAGE for k in range(3) if k not in slid):
            return None
        angle, c, s = [], 1.0, 0.0
        if self.turn is not None:
            angle = [math.atan2(R[j][i], R[i][i])]
            c, s = math.cos(angle[0]), math.sin(angle[0])
        # What is left, ``R·R_a(θ)ᵀ``, must be the identity.
        rest = [R[a][a] - 1.0, R[a][i], R[a][j], R[i][a], R[j][a]]
        rest += [R[i][i] - c, R[j][j] - c, R[j][i] - s, R[i][j] + s]
        if max(map(abs, rest)) > _ON_CARRIAGE:
            return None
        return [p[k] for k in slid] + angle

    def _nearest(self, q: list[float], x0: np.ndarray) -> list[float] | None:
        """``q`` with its turn wrapped towards ``x0``'s, inside the limits; None outside."""
        out = []
        for k, value in enumerate(q):
            near = float(x0[self.joints[k]])
            lo, hi = self._lo[k], self._hi[k]
            if k == len(self.slides):  # the turn: by whole turns towards ``near``
                value += 2 * math.pi * round((near - value) / (2 * math.pi))
                if self._periodic[k]:
                    value = lo + (value - lo) % (2 * math.pi)
            if not (lo - LIMIT_SLACK <= value <= hi + LIMIT_SLACK):
                return None
            out.append(min(max(value, lo), hi))
        return out

    def solve_many(self, T: np.ndarray, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``DistanceLegs.solve_many`` with the carriage's joints, nearest ``x0``'s."""
        X, ok = super().solve_many(T, x0)
        for b in range(len(T)):
            q = self.carriage_joints(T[b]) if ok[b] else None
            q = None if q is None else self._nearest(q, x0)
            if q is None:
                ok[b] = False
            else:
                X[b, self.joints] = q
        return X, ok

    def actuator_values(self, T: np.ndarray, x0: np.ndarray) -> LegValues:
        """Where ``values_suffice``: the lengths of pose ``T`` (``DistanceLegs``), None where
        the carriage cannot take ``T`` (off its motions or outside its joints' limits)."""
        q = self.carriage_joints(T)
        if q is None or self._nearest(q, x0) is None:
            return LegValues(None, None)
        return super().actuator_values(T, x0)

    def values_many(self, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``actuator_values`` of poses ``T`` (B, 4, 4): the lengths and the reached mask
        (the turn wrapped towards the middle of its range: only the limits count here)."""
        d, ok = self.lengths_many(T)
        middle = np.zeros(self.kin.lo.size)
        mids = [(lo + hi) / 2 for lo, hi in zip(self._lo, self._hi)]
        middle[self.joints] = [m if math.isfinite(m) else 0.0 for m in mids]
        for b in np.flatnonzero(ok):
            q = self.carriage_joints(T[b])
            ok[b] = q is not None and self._nearest(q, middle) is not None
        return d, ok

    # ---- forward: lengths -> the carriage's joints -> the pose
    def _pose(self, q: list[float]) -> np.ndarray:
        """The end-effector pose of carriage joints ``q``."""
        A = np.eye(4)
        for (a, _), t in zip(self.slides, q):
            A[a, 3] = t
        if self.turn is not None:
            A[:3, :3] = _turn(self.turn[0], q[-1])
        return A if self._identity else self.C0 @ A @ self.Ck

    def _residual(self, q: list[float], lengths: list[float]):
        """The length errors and their Jacobian (legs × joints) at carriage joints ``q``, in
        the carriage's base frame (``M0`` turns the vectors, not their lengths) and the
        turn's coordinates (``_ija``)."""
        t = [0.0, 0.0, 0.0]
        for slot, value in zip(self._slots, q):
            t[slot] = value
        ti, tj, ta = t
        turned = self.turn is not None
        c, s = (math.cos(q[-1]), math.sin(q[-1])) if turned else (1.0, 0.0)
        slots = self._slots
        r, J = [], []
        for (hi, hj, ha, oi, oj, oa), length in zip(self._local, lengths):
            ai, aj = c * hi - s * hj, s * hi + c * hj
            u = (ti + ai - oi, tj + aj - oj, ta + ha - oa)
            d = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
            if d > 0.0:
                u = (u[0] / d, u[1] / d, u[2] / d)
            row = [u[k] for k in slots]
            if turned:  # ∂arm/∂θ = axis × arm
                row.append(u[1] * ai - u[0] * aj)
            r.append(d - length)
            J.append(row)
        return r, J

    def forward(
        self, T0: np.ndarray, lengths: np.ndarray, tol: float, max_iter: int = 50
    ) -> PoseFit:
        """The pose with these leg lengths, by Gauss-Newton on the carriage's joints from
        ``T0``'s (the current pose: the nearest assembly), halving steps that would not
        reduce the squared error; converged where every length is within ``tol``."""
        q = self.carriage_joints(T0)
        if q is None:
            return PoseFit(T0, math.inf, False)
        target = [float(v) for v in lengths]
        r, J = self._residual(q, target)
        cost = sum(e * e for e in r)
        for _ in range(max_iter):
            if max(map(abs, r)) < tol:
                break
            step = _gauss_newton_step(J, r)
            moved = None if step is None else self._halved(q, step, target, cost)
            if moved is None:
                break
            q, r, J, cost = moved
        err = max(map(abs, r))
        return PoseFit(self._pose(q), err, err < tol)

    def _halved(self, q: list[float], step: list[float], target: list[float], cost: float):
        """``q - step``, the step halved until the squared error falls below ``cost`` (at
        most 12 times): the new joints, errors, Jacobian and cost; None where none does."""
        for _halving in range(12):
            trial = [a - b for a, b in zip(q, step)]
            r, J = self._residual(trial, target)
            new = sum(e * e for e in r)
            if new < cost:
                return trial, r, J, new
            step = [s * 0.5 for s in step]
        return None

    def forward_many(
        self, T0: np.ndarray, lengths: np.ndarray, tol: np.ndarray, max_iter=50
    ) -> PoseFit:
        """``forward`` of every start and lengths (B, L), one by one (a few joints each)."""
        tols = np.broadcast_to(np.asarray(tol, dtype=float), (len(T0),))
        fits = [self.forward(T0[b], lengths[b], float(tols[b]), max_iter) for b in range(len(T0))]
        return PoseFit(
            np.array([f.T for f in fits]),
            np.array([f.err for f in fits]),
            np.array([f.ok for f in fits]),
        )

    def sides(self, T: np.ndarray, lengths: np.ndarray) -> np.ndarray | None:
        """The carriage's legs cannot tell sides of their singularities (None)."""
        return None

    def side(self, T: np.ndarray, lengths: np.ndarray) -> float | None:
        """``sides`` of one configuration: None."""
        return None


def _gauss_newton_step(J: list[list[float]], r: list[float]) -> list[float] | None:
    """The least-squares step ``(JᵀJ)⁻¹·Jᵀ·r`` of a few joints (None where ``JᵀJ`` is
    singular), by Gaussian elimination with partial pivoting in plain floats."""
    A, b = _normal_equations(J, r)
    scale = max(A[i][i] for i in range(len(A))) or 1.0
    if len(A) == 3:  # (the planar carriage, a gantry: Cramer's rule, cheaper than elimination)
        return _solve3(A, b, scale)
    return _eliminate(A, b, scale)


def _normal_equations(J: list[list[float]], r: list[float]):
    """``JᵀJ`` and ``Jᵀr``."""
    n = len(J[0])
    A = [[0.0] * n for _ in range(n)]
    b = [0.0] * n
    for row, e in zip(J, r):
        for i, x in enumerate(row):
            b[i] += x * e
            Ai = A[i]
            for j in range(n):
                Ai[j] += x * row[j]
    return A, b


def _eliminate(A: list[list[float]], b: list[float], scale: float) -> list[float] | None:
    """``A⁻¹·b`` by Gaussian elimination with partial pivoting; None where a pivot is below
    ``1e-14·scale``."""
    n = len(A)
    for c in range(n):
        p = max(range(c, n), key=lambda k: abs(A[k][c]))
        if abs(A[p][c]) <= 1e-14 * scale:
            return None
        A[c], A[p], b[c], b[p] = A[p], A[c], b[p], b[c]
        for k in range(c + 1, n):
            f = A[k][c] / A[c][c]
            A[k] = [x - f * y for x, y in zip(A[k], A[c])]
            b[k] -= f * b[c]
    x = [0.0] * n
    for c in reversed(range(n)):
        x[c] = (b[c] - sum(A[c][k] * x[k] for k in range(c + 1, n))) / A[c][c]
    return x


def _solve3(A: list[list[float]], b: list[float], scale: float) -> list[float] | None:
    """``A⁻¹·b`` of a symmetric 3x3 ``A`` by cofactors; None where ``A`` is singular
    (its determinant below ``1e-14·scale³``)."""
    (a, d, e), (_, b2, f), (_, _, c) = A
    c0, c1, c2 = b2 * c - f * f, e * f - d * c, d * f - e * b2  # the first row's cofactors
    det = a * c0 + d * c1 + e * c2
    if abs(det) <= 1e-14 * scale**3:
        return None
    c4, c5, c8 = a * c - e * e, d * e - a * f, a * b2 - d * d
    x, y, z = b
    return [
        (c0 * x + c1 * y + c2 * z) / det,
        (c1 * x + c4 * y + c5 * z) / det,
        (c2 * x + c5 * y + c8 * z) / det,
    ]


def _spatial_leg(leg: tuple, TR: list, Tp: list, near: list) -> list | None:
    """One U/S-P-S leg's variables ``(index, value)`` at the pose ``TR``, ``Tp`` (as
    ``DistanceLegs._spatial`` for one pose): the length, the base's yaw and pitch aiming the
    slide, nearest ``near``, the end's Z-Y-X angles; None where one leaves its limits."""
    M0R, o0, GR, g, length, stroke, aim, roll, end, (lo, hi, periodic) = leg
    v = _from_base(M0R, o0, g, TR, Tp)
    d = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if not stroke[0] <= d <= stroke[1]:
        return None
    yaw, pitch = math.atan2(v[1], v[0]), math.atan2(-v[2], math.hypot(v[0], v[1]))
    options = ((yaw, pitch), (yaw + math.pi, math.pi - pitch))
    base = _pick(options, [near[aim[0]], near[aim[1]]], lo[:2], hi[:2], periodic[:2])
    if base is None:
        return None
    P = _zyx(base[0], base[1], near[roll] if roll is not None else 0.0)
    ends = _end_options(
        P if M0R is None else _matmul(M0R, P), TR if GR is None else _matmul(TR, GR)
    )
    angles = _pick(ends, [near[i] for i in end], lo[2:], hi[2:], periodic[2:])
    if angles is None:
        return None
    clamped = min(max(d, stroke[2]), stroke[3])
    return [(length, clamped), *zip(aim, base), *zip(end, angles)]


def _from_base(M0R: list | None, o0: list, g: list, TR: list, Tp: list) -> list:
    """The leg's end point ``T·g`` from its base point, in the base's frame (``M0R``; None:
    the world's)."""
    w = [TR[i][0] * g[0] + TR[i][1] * g[1] + TR[i][2] * g[2] + Tp[i] - o0[i] for i in range(3)]
    if M0R is None:
        return w
    return [M0R[0][i] * w[0] + M0R[1][i] * w[1] + M0R[2][i] * w[2] for i in range(3)]


def _matmul(A: list, B: list) -> list:
    """``A·B`` of 3x3 nested lists."""
    return [[sum(A[i][k] * B[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def _end_options(P: list, N: list) -> tuple:
    """Both Z-Y-X triples of the end's rotation ``Pᵀ·N`` (``P``: the base's frame, ``N``:
    the leg's end frame; only the five entries the angles need)."""

    def rest(i: int, j: int) -> float:  # (Pᵀ·N)[i][j]
        return P[0][i] * N[0][j] + P[1][i] * N[1][j] + P[2][i] * N[2][j]

    r00, r10, r20 = rest(0, 0), rest(1, 0), rest(2, 0)
    yaw, roll = math.atan2(r10, r00), math.atan2(rest(2, 1), rest(2, 2))
    pitch = math.atan2(-r20, math.hypot(r00, r10))
    return ((yaw, pitch, roll), (yaw + math.pi, math.pi - pitch, roll + math.pi))


def _zyx(yaw: float, pitch: float, roll: float) -> list:
    """``Rz(yaw)·Ry(pitch)·Rx(roll)`` as nested lists."""
    cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
    cr, sr = math.cos(roll), math.sin(roll)
    return [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
