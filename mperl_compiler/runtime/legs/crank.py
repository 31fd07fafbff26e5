"""Crank legs: a motor turns a crank carrying a rod of fixed length to the platform (a delta
robot, a five-bar), solved in closed form; the class docstring has the derivation."""

from __future__ import annotations

import itertools
import math

import numpy as np

from ..closed_form import ClosedFormLegs, LegValues, PoseFit, solver
from ..se3 import axis_rotation, axis_rotation4
from .common import (
    _choose,
    _dot,
    _pick,
    _plane_basis,
    _sides,
    _trilaterate,
    _trilaterate_many,
)


@solver("cranks")
class CrankLegs(ClosedFormLegs):
    """Legs whose motor turns a crank carrying a rod of fixed length to the platform (a delta
    robot's upper arms and parallelogram forearms, a five-bar's arms).

    Each leg's elbow is ``e(θ) = M0 · R_a(θ) · c1``, on a circle about the motor axis, and its
    rod ends at platform point ``g`` (platform coordinates), so with the platform at
    ``(R, p)``: ``|p + R·g − e(θ)| = rod``.  Inverse kinematics: the crank angle is the
    intersection of that circle with the sphere of radius ``rod`` about ``p + R·g``
    (``A·cos θ + B·sin θ = C``, two solutions, the one nearest the current angle inside its
    limits); the passive joints of each leg, now a chain with both ends known, follow in
    closed form for the shapes ``_joints`` knows (elbow hinge + parallelogram, elbow hinge +
    rod + hinge) and from the block solver otherwise; every answer is checked against all
    closures.  Forward kinematics: Newton on the platform position alone (the compiler only
    uses these legs where the platform keeps its orientation or meets the legs in one point).
    """

    exact = False  # where these fail (a configuration they do not cover), the numeric solver runs
    posed = True

    def __init__(self, data: dict, kin):
        self.kin = kin
        legs = data["legs"]
        self.M0 = np.array([leg["M0"] for leg in legs], dtype=float)
        self.actuators = np.array([leg["crank"] for leg in legs], dtype=int)
        self.rod = np.array([leg["rod"] for leg in legs], dtype=float)
        self.g = np.array([leg["point"] for leg in legs], dtype=float)
        self.point_task = bool(data["point_task"])
        a = np.eye(3)[[leg["axis"] for leg in legs]]  # crank axes in the M0 frames
        c1 = np.array([leg["c1"] for leg in legs], dtype=float)
        self.c_par = a * (a * c1).sum(1)[:, None]
        self.c_perp = c1 - self.c_par
        self.c_side = np.cross(a, self.c_perp)  # R_a(θ)·c1 = c_par + cos θ·c_perp + sin θ·c_side
        self.c1_sq = (c1 * c1).sum(1)
        self.axes = [leg["axis"] for leg in legs]
        self.C1 = np.array([leg["C1"] for leg in legs], dtype=float)
        self.rod_vector = np.array([leg["rod_vector"] for leg in legs], dtype=float)
        self.Rk = np.array([leg["Rk"] for leg in legs], dtype=float)
        self.GR = np.array([leg["G"] for leg in legs], dtype=float)[:, :3, :3]
        self.leg_frame = self.GR @ np.swapaxes(self.Rk, 1, 2)  # platform → last rotation
        self.oriented = [leg["oriented"] for leg in legs]
        self.shapes = [leg["shape"] for leg in legs]
        self._lo, self._hi = kin.lo.tolist(), kin.hi.tolist()
        self._periodic = kin.periodic.tolist()
        self.groups = self._groups(self.shapes, self.oriented, kin)
        self._shortcut(kin, a, c1)
        self._side_setup(a)
        self._crank_limits = [  # ``_pick``'s lo, hi, periodic for each crank
            ([self._lo[i]], [self._hi[i]], [self._periodic[i]]) for i in self.actuators.tolist()
        ]
        # Per leg, for ``_cranks``: g, o, M0's rotation, the crank's circle, rod², variable.
        self._floats = list(
            zip(
                self.g.tolist(),
                self.M0[:, :3, 3].tolist(),
                self.M0[:, :3, :3].tolist(),
                self.c_par.tolist(),
                self.c_perp.tolist(),
                self.c_side.tolist(),
                self.c1_sq.tolist(),
                (self.rod**2).tolist(),
                self.actuators.tolist(),
            )
        )

    def _shortcut(self, kin, a: np.ndarray, c1: np.ndarray) -> None:
        """``values_suffice`` and the numbers ``actuator_values`` checks with.

        Where the crank angles alone answer a point target: every leg's joints have a
        closed form here and turn freely, its elbow hinge is parallel to its crank, and no
        end hinge's angle must fit the platform's orientation.  Then what ``_joints`` checks
        does not depend on the crank angle: that the platform is turned as a parallelogram
        allows (R·``_frame_axis`` along ``_turn``) and that a hinge leg's rod end lies in
        its elbow's plane (``_turn``·(end − base) = ``_plane``)."""
        e_b = np.eye(3)[[shape["elbow"]["axis"] if shape else 0 for shape in self.shapes]]
        along = np.einsum("lij,lj,li->l", self.C1[:, :3, :3], e_b, a)  # ±1 where parallel
        free = self.groups is not None and bool(
            np.all(kin.periodic[np.concatenate([g["rows"].ravel() for g in self.groups])])
        )
        self.values_suffice = bool(
            free
            and np.all(np.abs(np.abs(along) - 1.0) < 1e-12)
            and all(
                shape["kind"] == "parallelogram" or shape["end"] is None or not known
                for shape, known in zip(self.shapes, self.oriented)
            )
        )
        if not self.values_suffice:
            return
        turn = (along[:, None] * np.einsum("lij,lj->li", self.M0[:, :3, :3], a)).tolist()
        frame_axis = np.einsum("lij,lj->li", self.leg_frame, e_b).tolist()
        plane = (along * (a * c1).sum(1) + (self.rod_vector * e_b).sum(1)).tolist()
        kinds = [shape["kind"] for shape in self.shapes]
        self._hinge_floats = [
            (k, turn[k], plane[k], 1e-9 * max(1.0, float(self.rod[k])))
            for k in range(len(kinds))
            if kinds[k] != "parallelogram"
        ]
        self._parallelogram_floats = [
            (turn[k], frame_axis[k]) for k in range(len(kinds)) if kinds[k] == "parallelogram"
        ]

    def _side_setup(self, a: np.ndarray) -> None:
        """The platform position's motions on which the rods' Jacobian is square
        (``sides``): all three for three legs, the plane square to the crank axes for two
        parallel ones; None otherwise."""
        count = len(self.actuators)
        self.side_basis = np.eye(3) if count == 3 else None
        if count == 2:
            plane = _plane_basis(np.einsum("lij,lj->li", self.M0[:, :3, :3], a))
            self.side_basis = None if plane is None else plane.T
        self._basis_floats = [] if self.side_basis is None else self.side_basis.T.tolist()

    def _groups(self, shapes, oriented, kin) -> list[dict] | None:
        """The legs whose joints are solved alike, grouped (one shape, the same axes), with
        the variables each solves: None if some leg has no closed form here."""
        groups: dict[tuple, dict] = {}
        for k, (shape, known) in enumerate(zip(shapes, oriented)):
            if shape is None or (shape["kind"] == "parallelogram" and not known):
                return None
            rows = [shape["elbow"]["var"]]
            end_axis = None
            if shape["kind"] == "parallelogram":
                rows += [shape["yaw"], shape["pitch"]]
            elif shape["end"] is not None and known:  # else the end hinge is free
                end_axis = shape["end"]["axis"]
                rows.append(shape["end"]["var"])
            if not all(r in kin.steerable_set for r in rows):
                return None
            key = (shape["kind"], self.axes[k], shape["elbow"]["axis"], end_axis)
            group = groups.setdefault(
                key,
                {
                    "kind": key[0],
                    "crank_axis": key[1],
                    "elbow_axis": key[2],
                    "end_axis": end_axis,
                    "legs": [],
                    "rows": [],
                },
            )
            group["legs"].append(k)
            group["rows"].append(rows)
        return [
            dict(g, legs=np.array(g["legs"]), rows=np.array(g["rows"])) for g in groups.values()
        ]

    def elbows(self, theta: np.ndarray) -> np.ndarray:
        """World positions of the elbows at crank angles ``theta`` (..., L): (..., L, 3)."""
        local = self.c_par + np.cos(theta)[..., None] * self.c_perp
        local = local + np.sin(theta)[..., None] * self.c_side
        return (self.M0[:, :3, :3] @ local[..., None])[..., 0] + self.M0[:, :3, 3]

    def alternatives(self):
        """The other choices of crank angles ``solve`` can make (sets of legs whose crank
        takes its farther solution), fewest flips first: another working mode may be the
        one the motors reach from the current state."""
        legs = range(len(self.actuators))
        return [set(c) for n in range(1, len(legs) + 1) for c in itertools.combinations(legs, n)]

    def solve(self, T: np.ndarray, x0: np.ndarray, flip=frozenset()) -> np.ndarray | None:
        """Every variable reaching platform pose ``T`` (for a point task, its position), the
        crank angles nearest ``x0``'s (the other one for the legs in ``flip``); None where a
        crank cannot reach or the legs' joints cannot follow.  One pose in plain floats (a
        solve's latency); ``solve_many`` is the same for arrays of poses
        (``tests/test_inverse_many.py`` holds them to one answer)."""
        kin = self.kin
        found = self._cranks(T, x0, flip)
        if found is None:
            return None
        theta, ends = found
        i = self.actuators
        x = x0.copy()
        x[i] = theta
        target = T[:3, 3].copy() if self.point_task else T
        if self._joints(T, theta, ends, x0, x) and kin.mismatch(x, target) < 10 * kin.tol:
            return x
        x, _, ok = kin.solve_planned(x, target, fixed=i)  # shapes without a closed form
        return x if ok else None

    def actuator_values(self, T: np.ndarray, x0: np.ndarray) -> LegValues:
        """Where ``values_suffice``: the crank angles ``solve`` gives a point target's
        platform pose ``T`` (None where it refuses the pose), and the pose's side (``sides``:
        a float, or None); the
        joints' angles are not solved (``tests/test_crank_legs.py`` holds the two to one
        answer).  Plain floats."""
        found = self._cranks(T, x0)
        if found is None:
            return LegValues(None, None)
        theta, ends = found
        for k, turn, plane, tol in self._hinge_floats:  # each rod's end in its hinge's plane
            o = self._floats[k][1]
            height = _dot([ends[k][0] - o[0], ends[k][1] - o[1], ends[k][2] - o[2]], turn)
            if abs(height - plane) > tol:
                return LegValues(None, None)
        R = T[:3, :3].tolist()
        for turn, f in self._parallelogram_floats:  # the platform turned as they let it
            w = [R[i][0] * f[0] + R[i][1] * f[1] + R[i][2] * f[2] for i in range(3)]
            off = [turn[1] * w[2] - turn[2] * w[1], turn[2] * w[0] - turn[0] * w[2]]
            off.append(turn[0] * w[1] - turn[1] * w[0])  # the sine between: at most 1e-9
            if max(map(abs, off)) > 1e-9 or _dot(turn, w) <= 0.0:
                return LegValues(None, None)
        return LegValues(np.array(theta), self._float_side(theta, ends))

    def side(self, T: np.ndarray, theta: np.ndarray) -> float | None:
        """``sides`` of one configuration (platform pose ``T``, crank angles ``theta``),
        plain floats."""
        R, p = T[:3, :3].tolist(), T[:3, 3].tolist()
        ends = [[_dot(R[i], g) + p[i] for i in range(3)] for g in self.g.tolist()]
        return self._float_side(theta.tolist(), ends)

    def _float_side(self, theta: list, ends: list) -> float | None:
        """``_sides`` of one configuration from its crank angles and rod ends (lists)."""
        if self.side_basis is None:
            return None
        rows, scale = [], 1.0
        for k, th in enumerate(theta):
            _, o, M, c_par, c_perp, c_side = self._floats[k][:6]
            c, s = math.cos(th), math.sin(th)
            l0, l1, l2 = (c_par[i] + c * c_perp[i] + s * c_side[i] for i in range(3))
            rod = [
                ends[k][i] - o[i] - (M[i][0] * l0 + M[i][1] * l1 + M[i][2] * l2) for i in range(3)
            ]
            scale *= math.sqrt(rod[0] * rod[0] + rod[1] * rod[1] + rod[2] * rod[2])
            rows.append(rod if len(theta) == 3 else [_dot(rod, e) for e in self._basis_floats])
        if len(rows) == 2:
            det = rows[0][0] * rows[1][1] - rows[0][1] * rows[1][0]
        else:
            (a, b, c) = rows
            det = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
            det += a[2] * (b[0] * c[1] - b[1] * c[0])
        return (1.0 if det > 0 else -1.0) if abs(det) > 1e-9 * scale else 0.0  # as ``_sides``

    def _cranks(self, T: np.ndarray, x0: np.ndarray, flip=frozenset()):
        """``solve``'s crank angles for platform pose ``T`` and the rods' ends (lists, in the
        order of ``actuators``), or None where a crank cannot reach.  Plain floats."""
        R, p = T[:3, :3].tolist(), T[:3, 3].tolist()
        theta, ends = [], []
        for k, (g, o, M, c_par, c_perp, c_side, c1_sq, rod_sq, var) in enumerate(self._floats):
            end = [R[i][0] * g[0] + R[i][1] * g[1] + R[i][2] * g[2] + p[i] for i in range(3)]
            d = [end[0] - o[0], end[1] - o[1], end[2] - o[2]]
            u0, u1, u2 = (M[0][i] * d[0] + M[1][i] * d[1] + M[2][i] * d[2] for i in range(3))
            A = u0 * c_perp[0] + u1 * c_perp[1] + u2 * c_perp[2]  # (M0ᵀ·d written out)
            B = u0 * c_side[0] + u1 * c_side[1] + u2 * c_side[2]
            C = 0.5 * (u0 * u0 + u1 * u1 + u2 * u2 + c1_sq - rod_sq)
            C -= u0 * c_par[0] + u1 * c_par[1] + u2 * c_par[2]
            rho = math.hypot(A, B)
            if abs(C) > rho * (1.0 + 1e-12) + 1e-15:
                return None  # the sphere about the rod's end misses the elbow's circle
            base = math.atan2(B, A)
            half = math.acos(min(1.0, max(-1.0, C / rho if rho > 0 else C)))
            options = [(base + half,), (base - half,)]
            near, limits = [float(x0[var])], self._crank_limits[k]
            chosen = _pick(options, near, *limits)
            if chosen is not None and k in flip:  # the other crank angle, if it fits
                near_first = abs(math.remainder(chosen[0] - options[0][0], 2 * math.pi)) < 1e-8
                other = options[1] if near_first else options[0]
                chosen = _pick([other], near, *limits)
            if chosen is None:
                return None  # the crank angle(s) outside the motor's limits
            theta += chosen
            ends.append(end)
        return theta, ends

    def _joints(self, T, theta, ends, x0, x) -> bool:
        """Each leg's passive angles in closed form, into ``x``, nearest ``x0`` inside their
        limits; False where a leg's joints have no closed form here or cannot reach."""
        kin = self.kin
        for k, shape in enumerate(self.shapes):
            if shape is None:
                return False
            E = self.M0[k] @ axis_rotation4(self.axes[k], theta[k]) @ self.C1[k]  # the elbow frame
            ER = E[:3, :3]
            v = ER.T @ (ends[k] - E[:3, 3])  # the rod in the elbow frame
            b = shape["elbow"]["axis"]
            a, c = (b + 1) % 3, (b + 2) % 3
            rows = [shape["elbow"]["var"]]
            if shape["kind"] == "parallelogram":  # the elbow alone turns the rod's frame
                if not self.oriented[k]:
                    return False
                Q = ER.T @ T[:3, :3] @ self.GR[k] @ self.Rk[k].T
                if abs(Q[b, b] - 1.0) > 1e-9:
                    return False  # the platform is turned in a way this leg cannot follow
                e = math.atan2(Q[c, a], Q[a, a])
                w = axis_rotation(b, np.array([-e]))[0] @ v / self.rod[k]  # = Rz(yaw)·Ry(pitch)·x̂
                yaw, pitch = math.atan2(w[1], w[0]), math.atan2(-w[2], math.hypot(w[0], w[1]))
                rows += [shape["yaw"], shape["pitch"]]
                options = [[e, yaw, pitch], [e, yaw + math.pi, math.pi - pitch]]
            else:  # a hinge turns the rod about its axis onto v
                t = self.rod_vector[k]
                if abs(v[b] - t[b]) > 1e-9 * max(1.0, self.rod[k]):
                    return False  # the rod's end is off the hinge's plane
                e = math.atan2(v[c], v[a]) - math.atan2(t[c], t[a])
                options = [[e]]
                end = shape["end"]
                if end is not None and self.oriented[k]:
                    Q = (
                        (ER @ axis_rotation(b, np.array([e]))[0]).T
                        @ T[:3, :3]
                        @ self.GR[k]
                        @ self.Rk[k].T
                    )
                    ea = end["axis"]
                    if abs(Q[ea, ea] - 1.0) > 1e-9:
                        return False
                    a2, c2 = (ea + 1) % 3, (ea + 2) % 3
                    rows.append(end["var"])
                    options[0].append(math.atan2(Q[c2, a2], Q[a2, a2]))
            chosen = self._pick(options, x0, rows)
            if chosen is None or not all(r in kin.steerable_set for r in rows):
                return False
            x[rows] = chosen
        return True

    def _pick(self, options, x0: np.ndarray, rows: list[int]) -> list[float] | None:
        return _pick(
            options,
            [float(x0[r]) for r in rows],
            [self._lo[r] for r in rows],
            [self._hi[r] for r in rows],
            [self._periodic[r] for r in rows],
        )

    def solve_many(self, T: np.ndarray, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``solve`` in closed form for platform poses ``T`` (B, 4, 4): the configurations
        and a mask of those every leg's joints reach (each checked against all closures;
        the shapes without a closed form are left to ``solve`` one by one)."""
        kin, batch = self.kin, len(T)
        ends = np.einsum("bij,lj->bli", T[:, :3, :3], self.g) + T[:, None, :3, 3]
        u = np.einsum("lji,blj->bli", self.M0[:, :3, :3], ends - self.M0[:, :3, 3])
        A = (u * self.c_perp).sum(2)
        B = (u * self.c_side).sum(2)
        C = 0.5 * ((u * u).sum(2) + self.c1_sq - self.rod**2) - (u * self.c_par).sum(2)
        rho = np.hypot(A, B)
        meets = np.all(np.abs(C) <= rho * (1.0 + 1e-12) + 1e-15, axis=1)  # circle and sphere
        base = np.arctan2(B, A)
        half = np.arccos(np.clip(C / np.where(rho > 0, rho, 1.0), -1.0, 1.0))
        options = np.stack([base + half, base - half]).reshape(2, -1, 1)
        theta, fits = _choose(options, x0, self.actuators[:, None], kin, batch)
        theta = theta[..., 0]  # (B, L)
        X = np.repeat(x0[None], batch, axis=0)
        X[:, self.actuators] = theta
        ok = fits & meets & self._joints_many(T, theta, ends, x0, X)
        if ok.any():
            targets = T[ok, :3, 3] if self.point_task else T[ok]
            ok[ok] = kin.mismatch_many(X[ok], targets) < 10 * kin.tol
        return X, ok

    def _joints_many(self, T, theta, ends, x0, X) -> np.ndarray:
        """Each leg's passive angles in closed form, into ``X``, nearest ``x0`` inside their
        limits; False for the poses where some leg's joints have no closed form here or
        cannot reach.  Legs of one shape (``self.groups``) are solved together."""
        kin, batch = self.kin, len(T)
        if self.groups is None:
            return np.zeros(batch, dtype=bool)
        ok = np.ones(batch, dtype=bool)
        for group in self.groups:
            ks, b, rows = group["legs"], group["elbow_axis"], group["rows"]
            a, c = (b + 1) % 3, (b + 2) % 3
            E = self.M0[ks] @ axis_rotation4(group["crank_axis"], theta[:, ks]) @ self.C1[ks]
            ER = E[..., :3, :3]  # (B, G, 3, 3): the elbow frames
            v = np.einsum("bgji,bgj->bgi", ER, ends[:, ks] - E[..., :3, 3])  # the rods in them
            frame = T[:, None, :3, :3] @ self.leg_frame[ks]  # each leg's last rotation
            if group["kind"] == "parallelogram":  # the elbow alone turns the rod's frame
                Q = np.swapaxes(ER, 2, 3) @ frame
                ok &= np.all(np.abs(Q[..., b, b] - 1.0) <= 1e-9, axis=1)  # else it turned
                e = np.arctan2(Q[..., c, a], Q[..., a, a])
                w = np.einsum("bgji,bgj->bgi", axis_rotation(b, e), v) / self.rod[ks, None]
                yaw = np.arctan2(w[..., 1], w[..., 0])  # w = Rz(yaw)·Ry(pitch)·x̂
                pitch = np.arctan2(-w[..., 2], np.hypot(w[..., 0], w[..., 1]))
                first = np.stack([e, yaw, pitch], -1)
                second = np.stack([e, yaw + np.pi, np.pi - pitch], -1)
                options = np.stack([first, second]).reshape(2, -1, 3)
            else:  # a hinge turns the rod about its axis onto v
                t = self.rod_vector[ks]
                scale = np.maximum(1.0, self.rod[ks])
                ok &= np.all(np.abs(v[..., b] - t[:, b]) <= 1e-9 * scale, axis=1)  # in plane
                e = np.arctan2(v[..., c], v[..., a]) - np.arctan2(t[:, c], t[:, a])
                columns = [e]
                if group["end_axis"] is not None:
                    ea = group["end_axis"]
                    Q = np.swapaxes(ER @ axis_rotation(b, e), 2, 3) @ frame
                    ok &= np.all(np.abs(Q[..., ea, ea] - 1.0) <= 1e-9, axis=1)
                    a2, c2 = (ea + 1) % 3, (ea + 2) % 3
                    columns.append(np.arctan2(Q[..., c2, a2], Q[..., a2, a2]))
                options = np.stack(columns, -1).reshape(1, -1, len(columns))
            chosen, fits = _choose(options, x0, rows, kin, batch)
            X[:, rows] = chosen
            ok &= fits
        return ok

    def sides(self, T: np.ndarray, theta: np.ndarray) -> np.ndarray | None:
        """``_sides`` of platform poses ``T`` (B, 4, 4) with crank angles ``theta`` (B, L):
        which side of the plane (line) through the rods' elbow ends the platform point is
        on; None where the rods' Jacobian is not square (``side_basis``)."""
        if self.side_basis is None:
            return None
        return self._sides(
            np.einsum("bij,lj->bli", T[:, :3, :3], self.g) + T[:, None, :3, 3], theta
        )

    def _sides(self, ends: np.ndarray, theta: np.ndarray) -> np.ndarray | None:
        """``sides`` from the rods' ends (B, L, 3) and the crank angles."""
        if self.side_basis is None:
            return None
        rods = ends - self.elbows(theta)
        return _sides(rods @ self.side_basis, np.prod(np.sqrt((rods * rods).sum(2)), axis=1))

    def forward(self, T0: np.ndarray, theta: np.ndarray, tol: float, max_iter: int = 50) -> PoseFit:
        """Platform pose with these crank angles, by Newton on its position from ``T0``'s
        (its orientation kept; ``_trilaterate``)."""
        base = self.elbows(theta) - self.g @ T0[:3, :3].T  # the origin lies ``rod`` from these
        p, err = _trilaterate(T0[:3, 3], base, self.rod, tol, max_iter)
        T = T0.copy()
        T[:3, 3] = p
        return PoseFit(T, err, err < tol)

    def forward_many(
        self, T0: np.ndarray, theta: np.ndarray, tol: np.ndarray, max_iter=50
    ) -> PoseFit:
        """``forward`` for many starts at once -- poses ``T0`` (B, 4, 4), crank angles (B, L),
        tolerances (B,) -- step for step the same iteration."""
        base = self.elbows(theta) - np.einsum("bij,lj->bli", T0[:, :3, :3], self.g)
        rod = np.broadcast_to(self.rod, base.shape[:2])
        p, err = _trilaterate_many(T0[:, :3, 3], base, rod, tol, max_iter)
        T = T0.copy()
        T[:, :3, 3] = p
        return PoseFit(T, err, err < tol)
