"""Rod legs: a motor's crank or carriage carries a rod of fixed length to a platform that may
turn (a linear delta, a 3-RRR, a rotary 6-RUS hexapod, a 3-PRS tripod), solved in closed
form per leg; the class docstring has the derivation."""

from __future__ import annotations

import itertools
import math

import numpy as np

from ..closed_form import ClosedFormLegs, LegValues, PoseFit, solver
from .common import LIMIT_SLACK, _backtrack, _det_small, _pick, _solve_small


def _turn(w: list) -> list:
    """``axis_angle_matrix`` of rotation vector ``w`` in plain floats (rows)."""
    t = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    if t < 1e-300:
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    x, y, z = w[0] / t, w[1] / t, w[2] / t
    c, s = math.cos(t), math.sin(t)
    v = 1.0 - c
    return [
        [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
        [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
        [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
    ]


@solver("rods")
class RodLegs(ClosedFormLegs):
    """Legs whose motor moves an elbow -- a crank about an axis, ``e(θ) = M0·R_a(θ)·c1`` on a
    circle, or a carriage along one, ``e(s) = M0·(c1 + s·a)`` on a line -- carrying a rod
    of length ``rod`` to platform point ``g`` (``rod_legs`` in ``model/closed_form.py``).

    With the platform at ``(R, p)`` each leg keeps ``|p + R·g − e| = rod``; a leg whose
    rod turns about one hinge fixed in the world (normal ``n``) keeps its end in the
    hinge's plane too, ``n·(p + R·g − e) = 0``.  Inverse kinematics, per leg: the crank angle
    where the circle meets the sphere about ``p + R·g`` (``A·cos θ + B·sin θ = C``), or the
    carriage where the line does (``s = b ± √(b² − |v|² + rod²)``), the one nearest the
    current value inside the limits; a hinge leg's plane is checked.  Forward kinematics:
    Newton on the platform pose (its position alone where parallelograms keep the
    orientation) with the analytic derivatives of the equations: ``∂/∂p = u``,
    ``∂/∂ω = (R·g) × u`` (``u`` the rod's unit vector, or ``n`` for a plane)."""

    posed = True

    def __init__(self, data: dict, kin):
        self.kin = kin
        legs = data["legs"]
        self.point_task = bool(data["point_task"])
        self.locked = None if data["locked"] is None else np.array(data["locked"], dtype=float)
        self.actuators = np.array([leg["var"] for leg in legs], dtype=int)
        self.g = np.array([leg["point"] for leg in legs], dtype=float)
        self.rod = np.array([leg["rod"] for leg in legs], dtype=float)
        angles = [i for i in range(len(kin.lo)) if i not in set(self.actuators.tolist())]
        # Every passive angle turns freely: any pose the equations allow is assembled, so the
        # motor values alone answer a target (``actuator_values``) and Newton's pose is the
        # forward kinematics (``Kinematics.forward_pose``).
        self.free = self.values_suffice = bool(np.all(kin.periodic[angles]))
        # Then, too, the equations are the whole mechanism: what they refuse, nothing
        # reaches (else the block solver is asked where these legs fail).
        self.exact = self.free
        self._floats(legs)
        self._fit = None  # (pose and values, the Jacobian there): ``forward``'s last
        self._limits = [
            ([float(kin.lo[i])], [float(kin.hi[i])], [bool(kin.periodic[i])])
            for i in self.actuators.tolist()
        ]
        rows = len(legs) + sum(leg["normal"] is not None for leg in legs)
        self._columns = 3 if self.locked is not None else 6
        self.square = rows == self._columns  # (else no sides: more equations than motions)
        # The hinge legs (indices): their plane equations follow the distances.
        self._plane_list = [k for k, leg in enumerate(legs) if leg["normal"] is not None]
        size = float(np.max(np.sqrt((self.g * self.g).sum(1))))
        self._turn_scale = 1.0 / max(size, 1e-3)  # moments in units of the platform's size

    def _floats(self, legs: list) -> None:
        """The legs in plain floats (``_leg_floats``), their elbows' paths (``_path``) and
        ``|w1|²``, and the sets of legs on their other root, by how many there are."""
        self._legs = [self._leg_floats(leg) for leg in legs]
        self._paths = [self._path(leg) for leg in self._legs]
        self._perp_sq = [float(np.dot(w1, w1)) if w2 else 0.0 for _, w1, w2 in self._paths]
        L = range(len(legs))
        self._flip_sets = [
            [frozenset(c) for c in itertools.combinations(L, n)] for n in range(1, len(L) + 1)
        ]

    @staticmethod
    def _leg_floats(leg: dict) -> tuple:
        """Per leg, in plain floats: kind, base point, M0's rotation (rows), the elbow's
        circle (``c_par``, ``c_perp``, ``c_side``, ``|c1|²``) or line (``c1``, ``a``), g,
        rod², the plane's normal (world; None), its offset ``n·e`` and the rod's length."""
        M0 = np.array(leg["M0"], dtype=float)
        a = np.eye(3)[leg["axis"]]
        c1 = np.array(leg["c1"], dtype=float)
        c_par = a * (a @ c1)
        c_perp = c1 - c_par
        circle = (c_par.tolist(), c_perp.tolist(), np.cross(a, c_perp).tolist(), float(c1 @ c1))
        line = (c1.tolist(), a.tolist())
        n = leg["normal"]
        # The hinge's plane does not move with the motor (``rod_legs`` checks it): its
        # offset is that of the elbow at any value, here at 0.
        offset = None if n is None else float(np.array(n) @ (M0[:3, 3] + M0[:3, :3] @ c1))
        return (
            leg["kind"],
            M0[:3, 3].tolist(),
            M0[:3, :3].tolist(),
            circle if leg["kind"] == "turn" else line,
            leg["point"],
            leg["rod"] ** 2,
            n,
            offset,
            leg["rod"],
        )

    # ---- the elbows
    def _elbow(self, k: int, value: float) -> list:
        """Leg ``k``'s elbow (world) at motor value ``value``: ``w0 + cos θ·w1 + sin θ·w2``
        on a crank's circle, ``w0 + s·w1`` on a carriage's line."""
        w0, w1, w2 = self._paths[k]
        if w2 is None:
            return [w0[0] + value * w1[0], w0[1] + value * w1[1], w0[2] + value * w1[2]]
        c, s = math.cos(value), math.sin(value)
        return [w0[i] + c * w1[i] + s * w2[i] for i in range(3)]

    @staticmethod
    def _path(leg: tuple) -> tuple:
        """Leg ``leg``'s (``_leg_floats``) elbow path in world vectors: ``(w0, w1, w2)``
        (``w2`` None for a carriage's line)."""
        kind, o, M, shape = leg[:4]
        o, M = np.array(o), np.array(M)
        if kind == "turn":
            c_par, c_perp, c_side, _ = shape
            w = [o + M @ c_par, M @ c_perp, M @ c_side]
        else:
            c1, a = shape
            w = [o + M @ c1, M @ a, None]
        return tuple(None if v is None else v.tolist() for v in w)

    def _options(self, k: int, end: list) -> list | None:
        """Leg ``k``'s motor values putting its elbow ``rod`` from ``end`` (both, or None):
        on a crank's circle ``w0 + cos θ·w1 + sin θ·w2`` (``w1 ⊥ w2``, both of length
        ``|c_perp|``) ``A·cos θ + B·sin θ = C`` with ``d = end − w0``, ``A = d·w1``,
        ``B = d·w2``, ``C = (|d|² + |c_perp|² − rod²)/2``; on a carriage's line ``w0 + s·w1``
        (``w1`` a unit vector) ``s = b ± √(b² − |d|² + rod²)``, ``b = d·w1``."""
        w0, w1, w2 = self._paths[k]
        rod_sq = self._legs[k][5]
        d0, d1, d2 = end[0] - w0[0], end[1] - w0[1], end[2] - w0[2]
        dd = d0 * d0 + d1 * d1 + d2 * d2
        A = d0 * w1[0] + d1 * w1[1] + d2 * w1[2]
        if w2 is None:
            disc = A * A - dd + rod_sq
            if disc < -1e-12 * rod_sq:
                return None
            root = math.sqrt(max(disc, 0.0))
            return [A + root, A - root]
        B = d0 * w2[0] + d1 * w2[1] + d2 * w2[2]
        C = 0.5 * (dd + self._perp_sq[k] - rod_sq)
        rho = math.hypot(A, B)
        if abs(C) > rho * (1.0 + 1e-12) + 1e-15:
            return None
        base = math.atan2(B, A)
        half = math.acos(min(1.0, max(-1.0, C / rho if rho > 0 else C)))
        return [base + half, base - half]

    # ---- inverse kinematics
    def _values(self, T: np.ndarray, x0: np.ndarray, flip=frozenset()) -> list | None:
        """The motor values reaching platform pose ``T``, nearest ``x0``'s (the other root
        for the legs in ``flip``); None where a leg cannot."""
        if self.locked is not None and not self.point_task:
            if float(np.abs(T[:3, :3] - self.locked).max()) > 1e-9:
                return None  # the parallelograms keep the platform turned as it is
        (R0, R1, R2), p = T[:3, :3].tolist(), T[:3, 3].tolist()
        near = x0[self.actuators].tolist()
        values = []
        for k, leg in enumerate(self._legs):
            g, n = leg[4], leg[6]
            end = [
                R0[0] * g[0] + R0[1] * g[1] + R0[2] * g[2] + p[0],
                R1[0] * g[0] + R1[1] * g[1] + R1[2] * g[2] + p[1],
                R2[0] * g[0] + R2[1] * g[1] + R2[2] * g[2] + p[2],
            ]
            if n is not None and abs(n[0] * end[0] + n[1] * end[1] + n[2] * end[2] - leg[7]) > 1e-9:
                return None  # the rod's end off its hinge's plane
            value = self._leg_value(k, end, near[k], k in flip)
            if value is None:
                return None
            values.append(value)
        return values

    def _leg_value(self, k: int, end: list, near: float, flip: bool) -> float | None:
        """Leg ``k``'s motor value with its rod reaching ``end``: the root nearest ``near``
        inside the limits (the other one, if it fits, where ``flip``); None."""
        options = self._options(k, end)
        if options is None:
            return None
        lo, hi, periodic = self._limits[k]
        if self._legs[k][0] == "slide":  # a length: no turns to wrap
            return _slide_pick(options, near, lo[0], hi[0], flip)
        if not flip:
            return _angle_pick(options, near, lo[0], hi[0], periodic[0])
        chosen = _pick([(v,) for v in options], [near], lo, hi, periodic)
        if chosen is not None:
            first = abs(math.remainder(chosen[0] - options[0], 2 * math.pi)) < 1e-8
            chosen = _pick([(options[1 if first else 0],)], [near], lo, hi, periodic)
        return None if chosen is None else chosen[0]

    def actuator_values(self, T: np.ndarray, x0: np.ndarray) -> LegValues:
        """The motor values of platform pose ``T`` nearest ``x0``'s and the pose's side."""
        found = self._values(T, x0)
        if found is None:
            return LegValues(None, None)
        values = np.array(found)
        side = self.side(T, values)
        here = self.kin._here(x0)[1] if side is not None else None
        if here and side != here:
            # The nearest root of some leg crosses a singularity (a 3-RRR's elbow flipped,
            # the platform on the other side): the motors cannot take it there from here,
            # but the other root of that leg may be on this side.
            other = self._same_side(T, x0, here)
            if other is not None:
                return LegValues(other, here)
        return LegValues(values, side)

    def _same_side(self, T: np.ndarray, x0: np.ndarray, here: float) -> np.ndarray | None:
        """The motor values of pose ``T`` on side ``here`` of the legs' singularities with
        the fewest legs on their other root (of those, nearest ``x0``'s); None."""
        x = x0.copy()
        for flips in self._flip_sets:
            best, best_distance = None, math.inf
            for flip in flips:
                found = self._values(T, x0, flip)
                if found is None or self.side(T, np.array(found)) != here:
                    continue
                x[self.actuators] = found
                distance = self.kin._distance(x0, x)
                if distance < best_distance:
                    best, best_distance = np.array(found), distance
            if best is not None:
                return best
        return None

    def solve(self, T: np.ndarray, x0: np.ndarray, flip=frozenset()) -> np.ndarray | None:
        """Every variable reaching platform pose ``T``: the motor values in closed form, the
        passive angles by the block solver from ``x0``'s (with the motors held); None."""
        found = self._values(T, x0, flip)
        if found is None:
            return None
        x = x0.copy()
        x[self.actuators] = found
        target = T[:3, 3].copy() if self.point_task else T
        x, _, ok = self.kin.solve_planned(x, target, fixed=self.actuators)
        return x if ok and self.kin.mismatch(x, target) < 10 * self.kin.tol else None

    def solve_many(self, T: np.ndarray, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``solve`` of poses ``T`` (B, 4, 4), one by one."""
        X = np.repeat(x0[None], len(T), axis=0)
        ok = np.zeros(len(T), dtype=bool)
        for b in range(len(T)):
            x = self.solve(T[b], x0)
            if x is not None:
                X[b], ok[b] = x, True
        return X, ok

    def values_many(self, T: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """``actuator_values`` of poses ``T`` (B, 4, 4), nearest the current state's."""
        return None

    def alternatives(self) -> list:
        """The other roots ``solve`` can take (sets of legs), fewest first."""
        return [set(flip) for flips in self._flip_sets for flip in flips]

    # ---- forward kinematics
    def _equations(self, R: list, p: list, elbows: list):
        """The residuals of every equation at platform pose ``(R, p)`` (plain floats, rows)
        with the elbows at ``elbows`` (L lists), and the Jacobian's rows: the distances,
        then the planes.  (Written out: this is most of ``forward``'s time.)"""
        (R0, R1, R2), (p0, p1, p2) = R, p
        r, J, arms = [], [], []
        turns = self._columns == 6
        for leg, e in zip(self._legs, elbows):
            g0, g1, g2 = leg[4]
            a0 = R0[0] * g0 + R0[1] * g1 + R0[2] * g2  # R·g
            a1 = R1[0] * g0 + R1[1] * g1 + R1[2] * g2
            a2 = R2[0] * g0 + R2[1] * g1 + R2[2] * g2
            d0, d1, d2 = a0 + p0 - e[0], a1 + p1 - e[1], a2 + p2 - e[2]
            length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            u0, u1, u2 = d0 / length, d1 / length, d2 / length
            r.append(length - leg[8])
            if turns:  # [u, (R·g) × u]
                J.append([u0, u1, u2, a1 * u2 - a2 * u1, a2 * u0 - a0 * u2, a0 * u1 - a1 * u0])
            else:
                J.append([u0, u1, u2])
            arms.append((a0, a1, a2))
        for k in self._plane_list:
            (n0, n1, n2), (a0, a1, a2) = self._legs[k][6], arms[k]
            r.append(n0 * (a0 + p0) + n1 * (a1 + p1) + n2 * (a2 + p2) - self._legs[k][7])
            if turns:  # [n, (R·g) × n]
                J.append([n0, n1, n2, a1 * n2 - a2 * n1, a2 * n0 - a0 * n2, a0 * n1 - a1 * n0])
            else:
                J.append([n0, n1, n2])
        return r, J

    def _elbows(self, values) -> list:
        return [self._elbow(k, v) for k, v in enumerate(values.tolist())]

    def forward(
        self, T0: np.ndarray, values: np.ndarray, tol: float, max_iter: int = 50
    ) -> PoseFit:
        """Platform pose with these motor values, by Newton from ``T0`` (halving steps that
        do not reduce the error; ``_backtrack``), in plain floats."""
        elbows = self._elbows(values)
        R, p = T0[:3, :3].tolist(), T0[:3, 3].tolist()
        r, J = self._equations(R, p, elbows)
        cost = sum(v * v for v in r)
        for _ in range(max_iter):
            if max(map(abs, r)) < tol:
                break
            step = self._step(J, r)
            if step is None:
                break

            def attempt(factor, step=step, R=R, p=p):
                p_new = [p[i] + factor * step[i] for i in range(3)]
                turn = [factor * w for w in step[3:]]
                R_new = _matmul(_turn(turn), R) if turn else R
                r_new, J_new = self._equations(R_new, p_new, elbows)
                return (R_new, p_new, r_new, J_new), sum(v * v for v in r_new)

            accepted = _backtrack(attempt, cost)
            if accepted is None:
                break
            (R, p, r, J), cost = accepted
        (R0, R1, R2), (p0, p1, p2) = R, p
        T = np.array([[*R0, p0], [*R1, p1], [*R2, p2], [0.0, 0.0, 0.0, 1.0]])
        err = max(map(abs, r))
        # ``side`` of the pose reached, asked next by the following (``_follow_pose``), needs
        # this Jacobian: kept with what it is of.
        self._fit = (T.tobytes() + values.tobytes(), J)
        return PoseFit(T, err, err < tol)

    def _step(self, J: list, r: list) -> list | None:
        """The Newton step: ``-J⁻¹·r`` (square), least squares for more equations; None
        where ``J`` is singular."""
        if len(J) != len(J[0]):  # more equations than motions
            J, r = _normal_equations(J, r)
        step, det = _solve_small(J, r)
        if step is None or (det is not None and abs(det) < 1e-12):
            return None  # (a position's step: as ``_position_step`` refuses it)
        return step if all(map(math.isfinite, step)) else None

    def forward_many(self, T0: np.ndarray, values: np.ndarray, tol: np.ndarray, max_iter=50):
        """``forward`` of many starts and values, one by one."""
        T, err, ok = T0.copy(), np.zeros(len(T0)), np.zeros(len(T0), dtype=bool)
        for b in range(len(T0)):
            T[b], err[b], ok[b] = self.forward(T0[b], values[b], float(tol[b]), max_iter)
        return PoseFit(T, err, ok)

    # ---- sides of the singularities
    def side(self, T: np.ndarray, values: np.ndarray) -> float | None:
        """The sign of the equations' Jacobian's determinant at platform pose ``T`` with
        these motor values (0 near a singularity); None where it is not square."""
        if not self.square:
            return None
        fit = self._fit  # (read once: another thread may replace it)
        if fit is not None and fit[0] == T.tobytes() + values.tobytes():
            J = fit[1]
        else:
            _, J = self._equations(T[:3, :3].tolist(), T[:3, 3].tolist(), self._elbows(values))
        # (the turn columns in units of the platform's size: a determinant that does not
        # depend on the units)
        det = _det_small(J) * (self._turn_scale**3 if self._columns == 6 else 1.0)
        return (1.0 if det > 0 else -1.0) if abs(det) > 1e-9 else 0.0

    def sides(self, T: np.ndarray, values: np.ndarray) -> np.ndarray | None:
        """``side`` of many configurations."""
        if not self.square:
            return None
        return np.array([self.side(T[b], values[b]) for b in range(len(T))])


def _normal_equations(J: list, r: list) -> tuple[list, list]:
    """``(JᵀJ, Jᵀr)`` of a tall ``J`` (rows), plain floats: the least-squares step's system."""
    cols = range(len(J[0]))
    Jr = [sum(row[i] * v for row, v in zip(J, r)) for i in cols]
    return [[sum(row[i] * row[j] for row in J) for j in cols] for i in cols], Jr


def _slide_pick(options: list, near: float, lo: float, hi: float, flip: bool) -> float | None:
    """Of a carriage's two roots, the one nearest ``near`` inside ``lo``..``hi`` (the farther
    one, if it fits, where ``flip``), clipped into them; None where none fits."""
    first, second = options
    if abs(second - near) < abs(first - near):
        first, second = second, first
    for v in (second,) if flip else (first, second):
        if lo - LIMIT_SLACK <= v <= hi + LIMIT_SLACK:
            return min(max(v, lo), hi)
    return None


def _angle_pick(options: list, near: float, lo: float, hi: float, periodic: bool):
    """``_pick`` of one angle: of a crank's roots (each wrapped by 2π towards ``near``), the
    one nearest ``near`` inside ``lo``..``hi`` (a ``periodic`` one wrapped into its range
    instead); None where none fits."""
    best, best_cost = None, math.inf
    for v in options:
        w = v + 2 * math.pi * round((near - v) / (2 * math.pi))
        if not periodic and not (lo - LIMIT_SLACK <= w <= hi + LIMIT_SLACK):
            continue
        cost = (w - near) ** 2
        if cost < best_cost:
            best_cost = cost
            best = lo + (w - lo) % (2 * math.pi) if periodic else min(max(w, lo), hi)
    return best


def _matmul(A: list, B: list) -> list:
    """``A·B`` of two 3x3 matrices (rows), plain floats."""
    (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = B
    return [
        [
            a0 * b00 + a1 * b10 + a2 * b20,
            a0 * b01 + a1 * b11 + a2 * b21,
            a0 * b02 + a1 * b12 + a2 * b22,
        ]
        for a0, a1, a2 in A
    ]
