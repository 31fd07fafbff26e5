"""Closed-form kinematics of parallel robots whose legs have a known shape.

*Distance legs* (``DistanceLegs``: Stewart platforms, cable robots, planar R-P-R legs) and
*crank legs* (``CrankLegs``: a delta robot, a five-bar) in ``crank.py``.

A *distance leg* is a chain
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

import math

import numpy as np

from ..closed_form import ClosedFormLegs, LegValues, PoseFit, solver
from ..se3 import axis_angle_matrices, axis_angle_matrix, axis_rotation, euler_zyx, zyx_matrices
from .common import (
    _I1,
    _I2,
    LIMIT_SLACK,
    SHORTEST,
    _aim,
    _beyond_reach,
    _choose,
    _dot,
    _newton_many,
    _plane_basis,
    _reach_from_base,
    _sides,
    _stroke,
)


@solver("legs")
class DistanceLegs(ClosedFormLegs):
    """Every leg of a platform robot, solved in closed form from the platform pose."""

    exact = True  # no other solver would find what this one does not
    posed = True  # a pose target fixes every leg variable

    def __init__(self, data: dict, kin):
        self.kin = kin
        self.legs = data["legs"]
        self.M0 = np.array([leg["M0"] for leg in self.legs], dtype=float)  # (L, 4, 4)
        self.G = np.array([leg["G"] for leg in self.legs], dtype=float)
        self.g = self.G[:, :3, 3]  # platform-frame point each leg reaches
        self.o0 = self.M0[:, :3, 3]  # each leg's base point
        self.actuators = np.array([leg["length"] for leg in self.legs], dtype=int)
        self._group_legs()
        angles = [v for leg in self.legs for v in (*leg["base"], *leg["end"])]
        # No angle can leave its limits, no slide can shrink to nothing (``solve_many``
        # refuses a zero length): every pose the legs' Newton reaches is assembled.
        self.free = bool(np.all(kin.periodic[angles]) and np.all(kin.lo[self.actuators] > 0))
        # The lengths alone answer a pose (``actuator_values``; ``lengths`` checks the planar
        # legs' planes).
        self.values_suffice = self.free
        self.side_basis = self._side_basis(kin)
        self._floats = self._float_table(kin)
        # The legs' moments (``_sides``) in units of the base's size, so that the threshold
        # of a singularity does not depend on the robot's scale.
        size = float(np.max(np.sqrt(((self.o0 - self.o0.mean(0)) ** 2).sum(1))))
        self._moment_scale = 1.0 / max(size, 1e-3)
        o_scaled = self.o0 * self._moment_scale
        self._o0_cross = np.zeros((len(self.legs), 3, 3))  # o0 × v / size = _o0_cross @ v
        self._o0_cross[:, [2, 0, 1], [1, 2, 0]] = o_scaled
        self._o0_cross[:, [1, 2, 0], [2, 0, 1]] = -o_scaled

    def _group_legs(self) -> None:
        """The legs by kind, and each kind's variables as index arrays."""
        # Planar legs (R-P-R: one hinge at each end, about z), spatial ones (U/S-P-S) and
        # S-P-U ones (a ball joint at the base, a universal joint at the end).
        planar = np.array([len(leg["base"]) == 1 for leg in self.legs])
        universal = np.array([len(leg["end"]) == 2 for leg in self.legs])
        self.planar, self.spu = np.flatnonzero(planar), np.flatnonzero(universal)
        self.spatial = np.flatnonzero(~planar & ~universal)
        spatial = [self.legs[j] for j in self.spatial]
        spu = [self.legs[j] for j in self.spu]
        self.spu_aim = np.array([leg["base"][:2] for leg in spu], dtype=int).reshape(-1, 2)
        # The base's roll and the universal joint's two angles, solved together.
        self.spu_rest = np.array([[leg["base"][2], *leg["end"]] for leg in spu], dtype=int).reshape(
            -1, 3
        )
        self.base2 = np.array([leg["base"][:2] for leg in spatial], dtype=int).reshape(-1, 2)
        self.has_roll = np.array([len(leg["base"]) == 3 for leg in spatial], dtype=bool)
        self.roll = np.array([leg["base"][-1] for leg in spatial], dtype=int)  # the idle spin
        self.end = np.array([leg["end"] for leg in spatial], dtype=int).reshape(-1, 3)
        hinged = [self.legs[j] for j in self.planar]
        self.hinge0 = np.array([leg["base"][0] for leg in hinged], dtype=int)
        self.hinge1 = np.array([leg["end"][0] for leg in hinged], dtype=int)
        self.plane_normals = self.M0[self.planar, :3, 2]  # the hinges' axes, world
        self.plane_z = self.G[self.planar, :3, 2]  # their end frames' z, platform frame

    def _side_basis(self, kin) -> np.ndarray | None:
        """The platform motions on which the legs' Jacobian is square (``sides``): all six
        for six spatial legs; for three planar ones their plane's two slides and the turn
        about its normal.  None otherwise (more legs than freedoms: no sides to tell)."""
        if len(self.legs) == 6 and not self.planar.size and not kin.redundant:
            return np.eye(6)
        if len(self.legs) != 3 or self.planar.size != 3:
            return None
        normals = self.M0[:, :3, 2]
        plane = _plane_basis(normals)
        if plane is None:
            return None
        basis = np.zeros((6, 3))
        basis[:3, :2] = plane.T
        basis[3:, 2] = normals[0] / np.linalg.norm(normals[0])
        return basis

    def _float_table(self, kin) -> list[tuple]:
        """Per leg, for ``actuator_values``: g, the base point, the length's limits with the
        slack ``_stroke`` allows and without, and a planar leg's hinge axis and end z."""
        lo, hi = kin.lo[self.actuators].tolist(), kin.hi[self.actuators].tolist()
        normal = dict(zip(self.planar.tolist(), self.plane_normals.tolist()))
        end_z = dict(zip(self.planar.tolist(), self.plane_z.tolist()))
        return [
            (g, o, max(lo[k] - LIMIT_SLACK, SHORTEST), hi[k] + LIMIT_SLACK, lo[k], hi[k])
            + (normal.get(k), end_z.get(k))
            for k, (g, o) in enumerate(zip(self.g.tolist(), self.o0.tolist()))
        ]

    # ---- inverse: one platform pose -> every variable

    def solve(self, T: np.ndarray, x0: np.ndarray) -> np.ndarray | None:
        """All leg variables reaching platform pose ``T``, angles nearest ``x0``; None where
        a leg cannot (length or angle out of its limits)."""
        X, ok = self.solve_many(T[None], x0)
        return X[0] if ok[0] else None

    def solve_many(self, T: np.ndarray, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``solve`` for platform poses ``T`` (B, 4, 4), every leg of every pose at once:
        the configurations (B, n) and a mask of the poses every leg reaches."""
        W, v, d, ok = self._lengths(T)
        X = np.repeat(x0[None], T.shape[0], axis=0)
        X[:, self.actuators] = d
        if self.spatial.size:
            ok &= self._spatial(W[:, self.spatial], v[:, self.spatial], x0, X)
        if self.planar.size:
            ok &= self._planar(W[:, self.planar], v[:, self.planar], x0, X)
        if self.spu.size:
            ok &= self._ball_universal(W[:, self.spu], v[:, self.spu], x0, X)
        return X, ok

    def _spatial(self, W: np.ndarray, v: np.ndarray, x0: np.ndarray, X: np.ndarray):
        """U/S-P-S legs: base angles point the slide along ``v``, the end's Z-Y-X angles
        take what is left of the rotation.  ``W``, ``v``: (B, L, ...)."""
        batch = W.shape[0]
        roll = np.tile(np.where(self.has_roll, x0[self.roll], 0.0), batch)
        base, ok_base, R_end = self._aimed(self.spatial, self.base2, W, v, x0, roll)
        end, ok_end = _choose(euler_zyx(R_end), x0, self.end, self.kin, batch)
        X[:, self.base2] = base
        X[:, self.end] = end
        return ok_base & ok_end

    def _aimed(self, group, rows, W: np.ndarray, v: np.ndarray, x0: np.ndarray, roll=None):
        """For the legs ``group``: the base angles ``rows`` (L, 2) that point each slide along
        ``v``, nearest ``x0``, with the base's roll (``roll``, per leg of every pose; none by
        default) after them; and what is left of each leg's frame ``W`` for its end.  ``W``,
        ``v``: (B, L, ...).  Returns the angles (B, L, 2), a mask of the poses where they fit
        and the rest (B·L, 3, 3)."""
        batch = W.shape[0]
        W, v = W.reshape(-1, 4, 4), v.reshape(-1, 3)
        aim, ok = _choose(_aim(v), x0, rows, self.kin, batch)
        flat = aim.reshape(-1, 2)
        R1 = zyx_matrices(flat[:, 0], flat[:, 1], np.zeros(len(flat)) if roll is None else roll)
        M0R = np.tile(self.M0[group, :3, :3], (batch, 1, 1))
        return aim, ok, np.swapaxes(M0R @ R1, 1, 2) @ W[:, :3, :3]

    def _ball_universal(self, W: np.ndarray, v: np.ndarray, x0: np.ndarray, X: np.ndarray):
        """S-P-U legs: the ball joint's yaw and pitch point the slide along ``v``; what is left
        of the rotation, ``Q``, must be ``Rx(roll)·Rz(a)·Ry(b)`` (the ball's roll about the
        slide, then the universal joint), so ``Rx(roll)ᵀ·Q`` has no (2, 1) entry: two rolls,
        π apart, each with its universal angles."""
        batch = W.shape[0]
        aim, ok_aim, Q = self._aimed(self.spu, self.spu_aim, W, v, x0)
        first = np.arctan2(Q[:, 2, 1], Q[:, 1, 1])
        options = []
        for roll in (first, first + np.pi):
            R = np.swapaxes(axis_rotation(0, roll), 1, 2) @ Q  # = Rz(a)·Ry(b)
            a = np.arctan2(-R[:, 0, 1], R[:, 1, 1])
            b = np.arctan2(-R[:, 2, 0], R[:, 2, 2])
            options.append(np.stack([roll, a, b], 1))
        rest, ok_rest = _choose(np.stack(options), x0, self.spu_rest, self.kin, batch)
        flat = rest.reshape(-1, 3)
        built = (
            axis_rotation(0, flat[:, 0])
            @ axis_rotation(2, flat[:, 1])
            @ axis_rotation(1, flat[:, 2])
        )
        fits = np.abs(built - Q).max((1, 2)).reshape(batch, -1).max(1) <= 1e-9
        X[:, self.spu_aim] = aim
        X[:, self.spu_rest] = rest
        return ok_aim & ok_rest & fits

    def _planar(self, W: np.ndarray, v: np.ndarray, x0: np.ndarray, X: np.ndarray):
        """R-P-R legs: the base hinge points the slide along ``v`` (which must lie in the
        hinge's plane), the end hinge takes the rest (which must be a turn about z)."""
        kin, batch = self.kin, W.shape[0]
        diff = W[..., :3, 3] - self.o0[self.planar]
        ok = self._in_plane(W[..., :3, 2], diff, np.sqrt((v * v).sum(2)))
        W, v = W.reshape(-1, 4, 4), v.reshape(-1, 3)
        h0, h1 = self.hinge0[:, None], self.hinge1[:, None]
        yaw = np.arctan2(v[:, 1], v[:, 0])
        base, ok_base = _choose(yaw[None, :, None], x0, h0, kin, batch)
        M0R = np.tile(self.M0[self.planar, :3, :3], (batch, 1, 1))
        R_end = np.swapaxes(M0R @ axis_rotation(2, base.reshape(-1)), 1, 2) @ W[:, :3, :3]
        turn = np.arctan2(R_end[:, 1, 0], R_end[:, 0, 0])
        end, ok_end = _choose(turn[None, :, None], x0, h1, kin, batch)
        X[:, self.hinge0] = base[..., 0]
        X[:, self.hinge1] = end[..., 0]
        return ok & ok_base & ok_end

    def _in_plane(self, z: np.ndarray, diff: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Per pose, whether every R-P-R leg can reach it: its slide (world vector ``diff``
        (B, L, 3), length ``d``) lies in its hinges' plane, and the frame it must reach is
        turned from the base frame about z alone: its z axis ``z`` (B, L, 3, world) is the
        base frame's (the hinges turn about them)."""
        n = self.plane_normals
        flat = np.abs((diff * n).sum(-1)) <= 1e-9 * np.maximum(d, 1.0)
        return (flat & (np.abs((z * n).sum(-1) - 1.0) <= 1e-9)).all(1)

    # ---- forward: actuator values -> platform pose, Newton from the current pose
    def _reach(self, R: np.ndarray, p: np.ndarray):
        """Each leg's platform point relative to the platform origin (``R·g``), its vector
        from the leg's base point, and its length."""
        arm = self.g @ R.T
        diff = arm + (p - self.o0)
        return arm, diff, np.sqrt((diff * diff).sum(1))

    def forward(
        self, T0: np.ndarray, lengths: np.ndarray, tol: float, max_iter: int = 50
    ) -> PoseFit:
        """Platform pose with these leg lengths, by Newton from ``T0`` (the current pose, so
        the nearest assembly), halving steps that would not reduce the error."""
        R, p = T0[:3, :3], T0[:3, 3]
        arm, diff, d = self._reach(R, p)
        r = d - lengths
        cost = float(r @ r)
        for _ in range(max_iter):
            if max(map(abs, r.tolist())) < tol:
                break
            step_map = self._inverse_jacobian(arm, diff, d)
            if step_map is None:
                break
            step = -(step_map @ r)
            for _halving in range(12):
                R_new = axis_angle_matrix(step[3:]) @ R
                p_new = p + step[:3]
                arm_new, diff_new, d_new = self._reach(R_new, p_new)
                r_new = d_new - lengths
                cost_new = float(r_new @ r_new)
                if cost_new < cost:
                    R, p, arm, diff, d, r, cost = (
                        R_new,
                        p_new,
                        arm_new,
                        diff_new,
                        d_new,
                        r_new,
                        cost_new,
                    )
                    break
                step = step * 0.5
            else:
                break
        T = np.empty((4, 4))
        T[:3, :3], T[:3, 3], T[3] = R, p, (0.0, 0.0, 0.0, 1.0)
        err = max(map(abs, r.tolist()))
        return PoseFit(T, err, err < tol)

    def _lengths(self, T: np.ndarray):
        """For poses ``T`` (B, 4, 4): where each leg's end-rotation frame must be (B, L, 4,
        4), and ``_reach_from_base`` of its origin."""
        W = T[:, None] @ self.G
        return (W, *_reach_from_base(self, W[..., :3, 3]))

    def lengths(self, T: np.ndarray) -> np.ndarray | None:
        """The leg lengths ``solve`` gives platform pose ``T``, alone (in the order of
        ``actuators``); None where one is out of its limits.  Where ``values_suffice``,
        nothing else could make ``solve`` refuse the pose."""
        d, ok = self.lengths_many(T[None])
        return d[0] if ok[0] else None

    def beyond(self, p: np.ndarray) -> float:
        """``_beyond_reach``: each leg's end lies ``|g|`` from the end effector's origin."""
        return _beyond_reach(self, p, np.sqrt((self.g * self.g).sum(1)))

    def values_many(self, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``lengths_many``: the lengths alone answer a pose where ``values_suffice``."""
        return self.lengths_many(T)

    def lengths_many(self, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``lengths`` for poses ``T`` (B, 4, 4): the lengths (B, L) and a mask of the poses
        every leg reaches."""
        R = T[:, :3, :3]
        _, diff, d = self._reach_many(R, T[:, :3, 3])  # (fewer steps than ``_lengths``)
        lengths, ok = _stroke(self, d)
        if self.planar.size:
            z = self.plane_z @ np.swapaxes(R, 1, 2)
            ok &= self._in_plane(z, diff[:, self.planar], d[:, self.planar])
        return lengths, ok

    def actuator_values(self, T: np.ndarray, x0: np.ndarray) -> LegValues:
        """Where ``values_suffice``: the lengths ``solve`` gives platform pose ``T`` (None
        where it refuses the pose) and the pose's side (``side``) -- ``lengths_many`` for one
        pose, in plain floats (numpy's per-call cost is most of it on a few legs;
        ``tests/test_inverse_many.py`` holds the two to one answer)."""
        R, p = T[:3, :3].tolist(), T[:3, 3].tolist()
        lengths = []
        for g, o, low, high, lo, hi, n, z in self._floats:
            d = [R[i][0] * g[0] + R[i][1] * g[1] + R[i][2] * g[2] + p[i] - o[i] for i in range(3)]
            length = math.sqrt(_dot(d, d))
            if not low <= length <= high:
                return LegValues(None, None)
            if n is not None:  # a planar leg: its slide in the hinges' plane, z axes agreeing
                if abs(_dot(d, n)) > 1e-9 * max(length, 1.0):
                    return LegValues(None, None)
                if abs(sum(_dot(R[i], z) * n[i] for i in range(3)) - 1.0) > 1e-9:
                    return LegValues(None, None)
            lengths.append(min(max(length, lo), hi))
        return LegValues(np.array(lengths), self.side(T, None))

    def side(self, T: np.ndarray, lengths: np.ndarray) -> float | None:
        """``sides`` of one platform pose ``T`` (followed in every step of ``forward``'s
        continuation: written for one pose; ``tests/test_inverse_many.py`` holds it to
        ``sides``)."""
        if self.side_basis is None:
            return None
        diff = self.g @ T[:3, :3].T + (T[:3, 3] - self.o0)
        J = np.concatenate([diff, (self._o0_cross @ diff[..., None])[..., 0]], 1)  # as ``_sides``
        if self.planar.size:
            J = J @ self.side_basis
        det, scale = float(np.linalg.det(J)), math.prod(np.sqrt((diff * diff).sum(1)).tolist())
        return (1.0 if det > 0 else -1.0) if abs(det) > 1e-9 * scale else 0.0

    @staticmethod
    def _inverse_jacobian(arm, diff, d) -> np.ndarray | None:
        """The map from length errors to the pose step: ``J⁻¹`` for six legs, the
        least-squares ``(JᵀJ)⁻¹Jᵀ`` for more (a cable robot), the least change
        ``Jᵀ(JJᵀ)⁻¹`` for fewer (a planar platform's three); None at a singular pose."""
        u = diff / d[:, None]
        if arm[0, 0] == 0.0 and not arm.any():  # the legs meet in one point: its position alone
            if np.linalg.matrix_rank(u, tol=1e-10) < 3:
                return None
            step = np.zeros((6, u.shape[0]))
            step[:3] = np.linalg.pinv(u)
            return step
        J = np.empty((u.shape[0], 6))
        J[:, :3] = u  # ∂d/∂p
        J[:, 3:] = arm[:, _I1] * u[:, _I2] - arm[:, _I2] * u[:, _I1]  # ∂d/∂ω = (R·g) × u
        try:
            if J.shape[0] == 6:
                return np.linalg.inv(J)
            if J.shape[0] > 6:
                return np.linalg.solve(J.T @ J, J.T)
            return J.T @ np.linalg.inv(J @ J.T)
        except np.linalg.LinAlgError:
            return None

    def forward_many(
        self, T0: np.ndarray, lengths: np.ndarray, tol: np.ndarray, max_iter=50
    ) -> PoseFit:
        """``forward`` for many starts at once -- poses ``T0`` (B, 4, 4), leg lengths (B, L),
        tolerances (B,) -- step for step the same iteration.  Returns poses, errors and a
        mask of the converged ones."""

        def evaluate(state):
            R, p, target = state
            arm, diff, d = self._reach_many(R, p)
            return [arm, diff, d], d - target

        def move(state, step):
            R, p, target = state
            return [axis_angle_matrices(step[:, 3:]) @ R, p + step[:, :3], target]

        start = [T0[:, :3, :3].copy(), T0[:, :3, 3].copy(), np.array(lengths, dtype=float)]
        (R, p, _), err = _newton_many(
            start, evaluate, lambda aux, r: _pose_steps(*aux, r), move, tol, max_iter
        )
        T = np.zeros((len(T0), 4, 4))
        T[:, :3, :3], T[:, :3, 3], T[:, 3, 3] = R, p, 1.0
        return PoseFit(T, err, err < tol)

    def _reach_many(self, R: np.ndarray, p: np.ndarray):
        """``_reach`` for poses (B, 3, 3), (B, 3)."""
        arm = self.g @ np.swapaxes(R, 1, 2)  # (B, L, 3): R·g of every leg
        diff = arm + (p[:, None] - self.o0)
        return arm, diff, np.sqrt((diff * diff).sum(2))

    def sides(self, T: np.ndarray, lengths: np.ndarray) -> np.ndarray | None:
        """``_sides`` of platform poses ``T`` (B, 4, 4) (with their leg ``lengths``, which
        the poses fix); None where the legs' Jacobian is not square (``side_basis``)."""
        return self._sides(*self._reach_many(T[:, :3, :3], T[:, :3, 3])[1:])

    def _sides(self, diff: np.ndarray, d: np.ndarray) -> np.ndarray | None:
        """``sides`` from the legs' vectors ``diff`` (B, L, 3) and lengths ``d`` (B, L)."""
        if self.side_basis is None:
            return None
        # The Jacobian's rows [u, (R·g) × u] have the sign of the legs' lines in Plücker
        # coordinates [u, o0 × u] (they differ by p × u, a sum of the first three columns,
        # as R·g + p - o0 is along u), here each times its length (positive), the moments
        # divided by the base's size (``_moment_scale``: a positive factor on columns).
        J = np.concatenate([diff, (self._o0_cross @ diff[..., None])[..., 0]], axis=2)
        if self.planar.size:  # (six spatial legs: the identity)
            J = J @ self.side_basis
        return _sides(J, np.prod(d, axis=1))


def _pose_steps(arm: np.ndarray, diff: np.ndarray, d: np.ndarray, r: np.ndarray):
    """The Newton steps of ``DistanceLegs.forward`` for many poses (B, L, ...): ``J⁻¹·r``
    (``J``: ∂lengths/∂pose), least squares for more than six legs, the least change for
    fewer; and a mask of the singular poses (their steps are zero)."""
    u = diff / d[..., None]
    if not arm.any():  # the legs meet in one point: its position alone (``_inverse_jacobian``)
        return _pose_steps_one_by_one(arm, diff, d, r)
    cross = arm[..., _I1] * u[..., _I2] - arm[..., _I2] * u[..., _I1]
    J = np.concatenate([u, cross], axis=2)  # (B, L, 6): ∂d/∂p, ∂d/∂ω
    legs, rhs = J.shape[1], -r[..., None]
    Jt = np.swapaxes(J, 1, 2)
    try:
        if legs == 6:
            step = np.linalg.solve(J, rhs)
        elif legs > 6:
            step = np.linalg.solve(Jt @ J, Jt @ rhs)
        else:
            step = Jt @ np.linalg.solve(J @ Jt, rhs)
        return step[..., 0], np.zeros(len(J), dtype=bool)
    except np.linalg.LinAlgError:  # some pose is singular: one by one
        return _pose_steps_one_by_one(arm, diff, d, r)


def _pose_steps_one_by_one(arm: np.ndarray, diff: np.ndarray, d: np.ndarray, r: np.ndarray):
    """``_pose_steps`` pose by pose, by ``DistanceLegs._inverse_jacobian``."""
    steps = np.zeros((len(r), 6))
    singular = np.zeros(len(r), dtype=bool)
    for b in range(len(r)):
        m = DistanceLegs._inverse_jacobian(arm[b], diff[b], d[b])
        if m is None:
            singular[b] = True
        else:
            steps[b] = -(m @ r[b])
    return steps, singular
