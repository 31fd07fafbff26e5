"""Closed-form kinematics of parallel robots whose legs have a known shape.

*Distance legs* (``DistanceLegs``: Stewart platforms, cable robots, planar R-P-R legs) and
*crank legs* (``CrankLegs``: a delta robot, a five-bar), below.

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

import itertools
import math

import numpy as np

# inline: strip-begin
from .core import axis_angle_matrix

# inline: strip-end


# A length or angle computed past its limit by no more than this is at the limit (and set
# there): a target computed at a limit carries the closures' tolerance (1e-10 m), which the
# closed forms can amplify several-fold.
LIMIT_SLACK = 1e-9
# A leg shorter than this has no direction (its angles are undefined): a slide or cable of
# length zero, within what Newton's tolerance leaves of it.
SHORTEST = 1e-9


def _nearest(options: np.ndarray, near: np.ndarray, lo: np.ndarray, hi: np.ndarray, periodic):
    """Per row (a leg of a pose), the option (rows of angles, each wrapped by 2π towards
    ``near``) closest to ``near`` with every angle inside its limits (a full-turn joint has
    none: its angle is wrapped into its range).  ``options``: (k, N, m), the rest (N, m).
    Returns the chosen (N, m) angles and a mask of the rows where some option fits."""
    wrapped = options + 2 * np.pi * np.round((near - options) / (2 * np.pi))
    fits = periodic | ((wrapped >= lo - LIMIT_SLACK) & (wrapped <= hi + LIMIT_SLACK))
    inside = np.all(fits, axis=2)  # (k, N)
    cost = np.where(inside, np.sum((wrapped - near) ** 2, axis=2), np.inf)
    pick = np.argmin(cost, axis=0)
    rows = np.arange(options.shape[1])
    chosen = wrapped[pick, rows]
    chosen = np.where(periodic, lo + np.mod(chosen - lo, 2 * np.pi), np.clip(chosen, lo, hi))
    return chosen, np.isfinite(cost[pick, rows])


def _choose(options: np.ndarray, x0: np.ndarray, rows: np.ndarray, kin, batch: int):
    """``_nearest`` over a batch of poses: ``options`` (k, batch·L, m) for the variables
    ``rows`` (L, m) of every pose.  Returns the chosen (batch, L, m) and a mask of the poses
    where every row fits."""
    tiled = rows if batch == 1 else np.tile(rows, (batch, 1))
    chosen, ok = _nearest(options, x0[tiled], kin.lo[tiled], kin.hi[tiled], kin.periodic[tiled])
    return chosen.reshape(batch, *rows.shape), ok.reshape(batch, -1).all(1)


def _pick(options, near, lo, hi, periodic) -> list[float] | None:
    """``_nearest`` for one leg in plain floats (``tests/test_inverse_many.py`` holds the
    two to one answer): of the ``options`` (tuples of angles, each
    wrapped by 2π towards ``near``), the one closest to ``near`` inside the limits ``lo``,
    ``hi`` (a ``periodic`` angle is wrapped into its range instead); None if none fits."""
    best, best_cost = None, math.inf
    for option in options:
        values, cost = [], 0.0
        for v, n, low, high, per in zip(option, near, lo, hi, periodic):
            w = v + 2 * math.pi * round((n - v) / (2 * math.pi))
            if not per and not (low - LIMIT_SLACK <= w <= high + LIMIT_SLACK):
                break
            cost += (w - n) ** 2
            values.append(low + (w - low) % (2 * math.pi) if per else min(max(w, low), high))
        else:
            if cost < best_cost:
                best, best_cost = values, cost
    return best


def _rot(axis: int, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices about one axis for a vector of angles: (L, 3, 3)."""
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros(angle.shape + (3, 3))
    a, b = (axis + 1) % 3, (axis + 2) % 3
    R[..., axis, axis] = 1.0
    R[..., a, a], R[..., a, b], R[..., b, a], R[..., b, b] = c, -s, s, c
    return R


def _aim(v: np.ndarray) -> np.ndarray:
    """Both (yaw, pitch) pairs with ``Rz(yaw)·Ry(pitch)·x̂`` along each ``v`` (N, 3): (2, N, 2)."""
    yaw = np.arctan2(v[:, 1], v[:, 0])
    pitch = np.arctan2(-v[:, 2], np.hypot(v[:, 0], v[:, 1]))
    return np.stack([np.stack([yaw, pitch], 1), np.stack([yaw + np.pi, np.pi - pitch], 1)])


def _rot_zyx(yaw: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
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


def _rot4(axis: int, angle: float) -> np.ndarray:
    """A 4x4 rotation about one axis."""
    return _rot4_many(axis, np.array(angle))


def _rot4_many(axis: int, angle: np.ndarray) -> np.ndarray:
    """4x4 rotations about one axis for a vector of angles: (B, 4, 4)."""
    M = np.zeros(angle.shape + (4, 4))
    M[..., :3, :3] = _rot(axis, angle)
    M[..., 3, 3] = 1.0
    return M


def _euler_zyx(R: np.ndarray) -> np.ndarray:
    """Both Z-Y-X triples (yaw, pitch, roll) with ``R = Rz·Ry·Rx``: (2, L, 3)."""
    yaw = np.arctan2(R[:, 1, 0], R[:, 0, 0])
    pitch = np.arctan2(-R[:, 2, 0], np.hypot(R[:, 0, 0], R[:, 1, 0]))
    roll = np.arctan2(R[:, 2, 1], R[:, 2, 2])
    first = np.stack([yaw, pitch, roll], axis=1)
    second = np.stack([yaw + np.pi, np.pi - pitch, roll + np.pi], axis=1)
    return np.stack([first, second])


def _beyond_reach(legs, p: np.ndarray) -> float:
    """How far point ``p`` is, at least, from every place the end effector's origin can be:
    a leg's end lies ``|g|`` from the origin (its platform point; 0 for legs meeting in the
    point) and between its length limits from its base point, so the origin lies in a shell
    about that base point whatever the orientation.  0 where ``p`` is in every shell (which
    does not make it reachable)."""
    g = np.sqrt((legs.g * legs.g).sum(1)) if hasattr(legs, "g") else 0.0
    r = np.sqrt(((p - legs.o0) ** 2).sum(1))
    lo, hi = legs.kin.lo[legs.actuators], legs.kin.hi[legs.actuators]
    return float(np.max(np.maximum(0.0, np.maximum(r - (hi + g), (lo - g) - r))))


def _sides(J: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """The sign of ``det J`` for the legs' Jacobians ``J`` (B, k, k), their rows scaled by
    ``scale`` (B,) in all (a positive product: unit rows' ``det`` is ``det J / scale``): the
    side of the legs' singularity surface (``det J = 0``, where the platform can move with
    every motor held) a configuration lies on; 0 within 1e-9 of it.  Any motion from one
    side to the other passes a singularity, so the motors cannot take the robot across."""
    det = np.linalg.det(J)
    return np.sign(det) * (np.abs(det) > 1e-9 * scale)


def _dot(a, b) -> float:
    """The dot product of two 3-vectors as plain floats."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _plane_basis(normals: np.ndarray) -> np.ndarray | None:
    """Two unit vectors (2, 3) spanning the plane square to ``normals`` (L, 3), if they are
    all parallel (else None)."""
    n = normals[0] / np.linalg.norm(normals[0])
    if np.abs(np.cross(normals, n)).max() > 1e-9 * np.abs(normals).max():
        return None
    e1 = np.cross(n, np.eye(3)[int(np.argmin(np.abs(n)))])
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(n, e1)])


class DistanceLegs:
    """Every leg of a platform robot, solved in closed form from the platform pose."""

    exact = True  # no other solver would find what this one does not
    posed = True  # a pose target fixes every leg variable
    beyond = _beyond_reach  # (below) a point target's distance from the legs' reach

    def __init__(self, data: dict, kin):
        self.kin = kin
        self.legs = data["legs"]
        self.M0 = np.array([leg["M0"] for leg in self.legs], dtype=float)  # (L, 4, 4)
        self.G = np.array([leg["G"] for leg in self.legs], dtype=float)
        self.g = self.G[:, :3, 3]  # platform-frame point each leg reaches
        self.o0 = self.M0[:, :3, 3]  # each leg's base point
        self.actuators = np.array([leg["length"] for leg in self.legs], dtype=int)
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
        angles = [v for leg in self.legs for v in (*leg["base"], *leg["end"])]
        # No angle can leave its limits, no slide can shrink to nothing (``solve_many``
        # refuses a zero length): every pose the legs' Newton reaches is assembled.
        self.free = bool(np.all(kin.periodic[angles]) and np.all(kin.lo[self.actuators] > 0))
        # The lengths alone answer a pose (``actuator_values``; ``lengths`` checks the planar
        # legs' planes).
        self.values_suffice = self.free
        # The platform motions on which the legs' Jacobian is square (``sides``): all six
        # for six spatial legs; for three planar ones their plane's two slides and the turn
        # about its normal.  None otherwise (more legs than freedoms: no sides to tell).
        self.side_basis = None
        if len(self.legs) == 6 and not self.planar.size and not kin.redundant:
            self.side_basis = np.eye(6)
        elif len(self.legs) == 3 and self.planar.size == 3:
            normals = self.M0[:, :3, 2]
            plane = _plane_basis(normals)
            if plane is not None:
                self.side_basis = np.zeros((6, 3))
                self.side_basis[:3, :2] = plane.T
                self.side_basis[3:, 2] = normals[0] / np.linalg.norm(normals[0])
        # Per leg, for ``actuator_values``: g, the base point, the length's limits with the
        # slack ``_stroke`` allows and without, and a planar leg's hinge axis and end z.
        lo, hi = kin.lo[self.actuators].tolist(), kin.hi[self.actuators].tolist()
        normal = dict(zip(self.planar.tolist(), self.plane_normals.tolist()))
        end_z = dict(zip(self.planar.tolist(), self.plane_z.tolist()))
        self._floats = [
            (g, o, max(lo[k] - LIMIT_SLACK, SHORTEST), hi[k] + LIMIT_SLACK, lo[k], hi[k])
            + (normal.get(k), end_z.get(k))
            for k, (g, o) in enumerate(zip(self.g.tolist(), self.o0.tolist()))
        ]
        # The legs' moments (``_sides``) in units of the base's size, so that the threshold
        # of a singularity does not depend on the robot's scale.
        size = float(np.max(np.sqrt(((self.o0 - self.o0.mean(0)) ** 2).sum(1))))
        self._moment_scale = 1.0 / max(size, 1e-3)
        o_scaled = self.o0 * self._moment_scale
        self._o0_cross = np.zeros((len(self.legs), 3, 3))  # o0 × v / size = _o0_cross @ v
        self._o0_cross[:, [2, 0, 1], [1, 2, 0]] = o_scaled
        self._o0_cross[:, [1, 2, 0], [2, 0, 1]] = -o_scaled

    # ---- inverse: one platform pose -> every variable
    batched = True  # ``solve_many`` / ``forward_many`` take many platform poses at once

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
        end, ok_end = _choose(_euler_zyx(R_end), x0, self.end, self.kin, batch)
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
        R1 = _rot_zyx(flat[:, 0], flat[:, 1], np.zeros(len(flat)) if roll is None else roll)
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
            R = np.swapaxes(_rot(0, roll), 1, 2) @ Q  # = Rz(a)·Ry(b)
            a = np.arctan2(-R[:, 0, 1], R[:, 1, 1])
            b = np.arctan2(-R[:, 2, 0], R[:, 2, 2])
            options.append(np.stack([roll, a, b], 1))
        rest, ok_rest = _choose(np.stack(options), x0, self.spu_rest, self.kin, batch)
        flat = rest.reshape(-1, 3)
        built = _rot(0, flat[:, 0]) @ _rot(2, flat[:, 1]) @ _rot(1, flat[:, 2])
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
        R_end = np.swapaxes(M0R @ _rot(2, base.reshape(-1)), 1, 2) @ W[:, :3, :3]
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

    def forward(self, T0: np.ndarray, lengths: np.ndarray, tol: float, max_iter: int = 50):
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
        return T, err, err < tol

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

    def actuator_values(self, T: np.ndarray, x0: np.ndarray):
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
                return None, None
            if n is not None:  # a planar leg: its slide in the hinges' plane, z axes agreeing
                if abs(_dot(d, n)) > 1e-9 * max(length, 1.0):
                    return None, None
                if abs(sum(_dot(R[i], z) * n[i] for i in range(3)) - 1.0) > 1e-9:
                    return None, None
            lengths.append(min(max(length, lo), hi))
        return np.array(lengths), self.side(T, None)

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

    def forward_many(self, T0: np.ndarray, lengths: np.ndarray, tol: np.ndarray, max_iter=50):
        """``forward`` for many starts at once -- poses ``T0`` (B, 4, 4), leg lengths (B, L),
        tolerances (B,) -- step for step the same iteration.  Returns poses, errors and a
        mask of the converged ones."""

        def evaluate(state):
            R, p, target = state
            arm, diff, d = self._reach_many(R, p)
            return [arm, diff, d], d - target

        def move(state, step):
            R, p, target = state
            return [_rotations(step[:, 3:]) @ R, p + step[:, :3], target]

        start = [T0[:, :3, :3].copy(), T0[:, :3, 3].copy(), np.array(lengths, dtype=float)]
        (R, p, _), err = _newton_many(
            start, evaluate, lambda aux, r: _pose_steps(*aux, r), move, tol, max_iter
        )
        T = np.zeros((len(T0), 4, 4))
        T[:, :3, :3], T[:, :3, 3], T[:, 3, 3] = R, p, 1.0
        return T, err, err < tol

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


def _newton_many(state: list, evaluate, step_of, move, tol: np.ndarray, max_iter: int = 50):
    """Newton's method on many problems at once, as the single solvers here run it: every
    unconverged problem takes its step together; a step that does not reduce a problem's
    squared error is halved (up to 12 times, then that problem is stuck).

    ``state``: arrays with a leading batch axis (updated in place); ``evaluate(state) ->
    (aux, r)`` (arrays, residuals (B, m)); ``step_of(aux, r) -> (steps, singular)``;
    ``move(state, steps) -> state``.  Returns the state and each problem's max |r|."""
    aux, r = evaluate(state)
    cost = (r * r).sum(1)
    live = np.ones(len(r), dtype=bool)  # neither converged nor stuck
    for _ in range(max_iter):
        live &= np.max(np.abs(r), axis=1) >= tol
        idx = np.flatnonzero(live)
        if idx.size == 0:
            break
        step, singular = step_of([a[idx] for a in aux], r[idx])
        live[idx[singular]] = False
        pending = ~singular
        for _halving in range(12):
            k = idx[pending]
            trial = move([a[k] for a in state], step[pending])
            aux_new, r_new = evaluate(trial)
            cost_new = (r_new * r_new).sum(1)
            better = cost_new < cost[k]
            kb = k[better]
            for old, new in zip(state + aux, trial + aux_new):
                old[kb] = new[better]
            r[kb], cost[kb] = r_new[better], cost_new[better]
            pending[np.flatnonzero(pending)[better]] = False
            if not pending.any():
                break
            step[pending] *= 0.5
        live[idx[pending]] = False  # no step reduced the error: stuck
    return state, np.max(np.abs(r), axis=1)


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


def _rotations(w: np.ndarray) -> np.ndarray:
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


_I1, _I2 = np.array([1, 2, 0]), np.array([2, 0, 1])  # row-wise a × b = a[I1]·b[I2] − a[I2]·b[I1]


class CrankLegs:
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
        # Where the crank angles alone answer a point target (``actuator_values``): every
        # leg's joints have a closed form here and turn freely, its elbow hinge is parallel
        # to its crank, and no end hinge's angle must fit the platform's orientation.  Then
        # what ``_joints`` checks does not depend on the crank angle: that the platform is
        # turned as a parallelogram allows (R·``_frame_axis`` along ``_turn``) and that a hinge
        # leg's rod end lies in its elbow's plane (``_turn``·(end − base) = ``_plane``).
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
        if self.values_suffice:  # the numbers ``actuator_values`` checks with, as floats
            turn = (along[:, None] * np.einsum("lij,lj->li", self.M0[:, :3, :3], a)).tolist()
            frame_axis = np.einsum("lij,lj->li", self.leg_frame, e_b).tolist()
            plane = (along * (a * c1).sum(1) + (self.rod_vector * e_b).sum(1)).tolist()
            kinds = [shape["kind"] for shape in self.shapes]
            self._hinge_floats = [
                (k, turn[k], plane[k], 1e-9 * max(1.0, float(self.rod[k])))
                for k in range(len(legs))
                if kinds[k] != "parallelogram"
            ]
            self._parallelogram_floats = [
                (turn[k], frame_axis[k]) for k in range(len(legs)) if kinds[k] == "parallelogram"
            ]
        # The platform position's motions on which the rods' Jacobian is square (``sides``):
        # all three for three legs, the plane square to the crank axes for two parallel ones.
        self.side_basis = np.eye(3) if len(legs) == 3 else None
        if len(legs) == 2:
            plane = _plane_basis(np.einsum("lij,lj->li", self.M0[:, :3, :3], a))
            self.side_basis = None if plane is None else plane.T
        self._basis_floats = [] if self.side_basis is None else self.side_basis.T.tolist()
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
            if not all(r in kin._steerable_set for r in rows):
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

    batched = True  # ``solve_many`` / ``forward_many`` take many platform poses at once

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
        x, _, ok = kin._solve_planned(x, target, fixed=i)  # shapes without a closed form
        return x if ok else None

    def actuator_values(self, T: np.ndarray, x0: np.ndarray):
        """Where ``values_suffice``: the crank angles ``solve`` gives a point target's
        platform pose ``T`` (None where it refuses the pose), and the pose's side (``sides``:
        a float, or None); the
        joints' angles are not solved (``tests/test_crank_legs.py`` holds the two to one
        answer).  Plain floats."""
        found = self._cranks(T, x0)
        if found is None:
            return None, None
        theta, ends = found
        for k, turn, plane, tol in self._hinge_floats:  # each rod's end in its hinge's plane
            o = self._floats[k][1]
            height = _dot([ends[k][0] - o[0], ends[k][1] - o[1], ends[k][2] - o[2]], turn)
            if abs(height - plane) > tol:
                return None, None
        R = T[:3, :3].tolist()
        for turn, f in self._parallelogram_floats:  # the platform turned as they let it
            w = [R[i][0] * f[0] + R[i][1] * f[1] + R[i][2] * f[2] for i in range(3)]
            off = [turn[1] * w[2] - turn[2] * w[1], turn[2] * w[0] - turn[0] * w[2]]
            off.append(turn[0] * w[1] - turn[1] * w[0])  # the sine between: at most 1e-9
            if max(map(abs, off)) > 1e-9 or _dot(turn, w) <= 0.0:
                return None, None
        return np.array(theta), self._float_side(theta, ends)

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
            E = self.M0[k] @ _rot4(self.axes[k], theta[k]) @ self.C1[k]  # the elbow frame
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
                w = _rot(b, np.array([-e]))[0] @ v / self.rod[k]  # = Rz(yaw)·Ry(pitch)·x̂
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
                    Q = (ER @ _rot(b, np.array([e]))[0]).T @ T[:3, :3] @ self.GR[k] @ self.Rk[k].T
                    ea = end["axis"]
                    if abs(Q[ea, ea] - 1.0) > 1e-9:
                        return False
                    a2, c2 = (ea + 1) % 3, (ea + 2) % 3
                    rows.append(end["var"])
                    options[0].append(math.atan2(Q[c2, a2], Q[a2, a2]))
            chosen = self._pick(options, x0, rows)
            if chosen is None or not all(r in kin._steerable_set for r in rows):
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
            E = self.M0[ks] @ _rot4_many(group["crank_axis"], theta[:, ks]) @ self.C1[ks]
            ER = E[..., :3, :3]  # (B, G, 3, 3): the elbow frames
            v = np.einsum("bgji,bgj->bgi", ER, ends[:, ks] - E[..., :3, 3])  # the rods in them
            frame = T[:, None, :3, :3] @ self.leg_frame[ks]  # each leg's last rotation
            if group["kind"] == "parallelogram":  # the elbow alone turns the rod's frame
                Q = np.swapaxes(ER, 2, 3) @ frame
                ok &= np.all(np.abs(Q[..., b, b] - 1.0) <= 1e-9, axis=1)  # else it turned
                e = np.arctan2(Q[..., c, a], Q[..., a, a])
                w = np.einsum("bgji,bgj->bgi", _rot(b, e), v) / self.rod[ks, None]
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
                    Q = np.swapaxes(ER @ _rot(b, e), 2, 3) @ frame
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

    def forward(self, T0: np.ndarray, theta: np.ndarray, tol: float, max_iter: int = 50):
        """Platform pose with these crank angles, by Newton on its position from ``T0``'s
        (its orientation kept; ``_trilaterate``)."""
        base = self.elbows(theta) - self.g @ T0[:3, :3].T  # the origin lies ``rod`` from these
        p, err = _trilaterate(T0[:3, 3], base, self.rod, tol, max_iter)
        T = T0.copy()
        T[:3, 3] = p
        return T, err, err < tol

    def forward_many(self, T0: np.ndarray, theta: np.ndarray, tol: np.ndarray, max_iter=50):
        """``forward`` for many starts at once -- poses ``T0`` (B, 4, 4), crank angles (B, L),
        tolerances (B,) -- step for step the same iteration."""
        base = self.elbows(theta) - np.einsum("bij,lj->bli", T0[:, :3, :3], self.g)
        rod = np.broadcast_to(self.rod, base.shape[:2])
        p, err = _trilaterate_many(T0[:, :3, 3], base, rod, tol, max_iter)
        T = T0.copy()
        T[:, :3, 3] = p
        return T, err, err < tol


class PointLegs:
    """Slides from fixed base points to one point, the end effector (``point_legs`` in
    ``model/closed_form.py``: a cable cam, a tripod of slides meeting in a ball joint).

    Inverse kinematics: each length is the point's distance from its base point, the base
    angles (Z-Y, a Z-Y-X base keeping its spin) point the slide at it, and whatever turns at
    the point is left as it is.  Forward kinematics: Newton on the point (``_trilaterate``).
    """

    exact = True  # the lengths are the distances: nothing else reaches the point
    values_suffice = False  # (``solve`` also points the base angles: theirs may refuse)
    batched = True
    beyond = _beyond_reach
    # Point targets only: a 4x4 target's orientation is for the idle turns at the point,
    # which the numeric solver sets (these legs leave them as they are).
    posed = False

    def __init__(self, data: dict, kin):
        self.kin = kin
        legs = data["legs"]
        self.M0 = np.array([leg["M0"] for leg in legs], dtype=float)
        self.o0 = self.M0[:, :3, 3]
        self.actuators = np.array([leg["length"] for leg in legs], dtype=int)
        self.base2 = np.array([leg["base"][:2] for leg in legs], dtype=int)

    def sides(self, T: np.ndarray, lengths: np.ndarray) -> np.ndarray | None:
        """``_sides`` of three legs' point (poses ``T`` (B, 4, 4), with their ``lengths``):
        which side of the plane through the base points it is on; None for other counts."""
        if len(self.o0) != 3:
            return None
        v = T[:, None, :3, 3] - self.o0
        return _sides(v, np.prod(np.sqrt((v * v).sum(2)), axis=1))

    def side(self, T: np.ndarray, lengths: np.ndarray) -> float | None:
        """``sides`` of one configuration."""
        sides = self.sides(T[None], None)
        return None if sides is None else float(sides[0])

    def solve(self, T: np.ndarray, x0: np.ndarray) -> np.ndarray | None:
        """All leg variables putting the point at ``T``'s position, angles nearest ``x0``'s;
        None where a leg cannot (a length or an angle outside its limits)."""
        X, ok = self.solve_many(T[None], x0)
        return X[0] if ok[0] else None

    def solve_many(self, T: np.ndarray, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``solve`` for poses ``T`` (B, 4, 4): configurations (B, n) and the reached mask."""
        batch = len(T)
        v, d, ok = _reach_from_base(self, T[:, None, :3, 3])
        X = np.repeat(x0[None], batch, axis=0)
        X[:, self.actuators] = d
        base, fits = _choose(_aim(v.reshape(-1, 3)), x0, self.base2, self.kin, batch)
        X[:, self.base2] = base
        return X, ok & fits

    def forward(self, T0: np.ndarray, lengths: np.ndarray, tol: float, max_iter: int = 50):
        """The point with these lengths, by Newton from ``T0``'s (its orientation kept)."""
        p, err = _trilaterate(T0[:3, 3], self.o0, lengths, tol, max_iter)
        T = T0.copy()
        T[:3, 3] = p
        return T, err, err < tol

    def forward_many(self, T0: np.ndarray, lengths: np.ndarray, tol: np.ndarray, max_iter=50):
        """``forward`` for many starts and lengths (B, L) at once, step for step."""
        base = np.broadcast_to(self.o0, (len(T0),) + self.o0.shape)
        p, err = _trilaterate_many(T0[:, :3, 3], base, lengths, tol, max_iter)
        T = T0.copy()
        T[:, :3, 3] = p
        return T, err, err < tol


def _reach_from_base(legs, points: np.ndarray):
    """For the points (B, L, 3) each leg must reach: their vectors from the legs' base
    points in the base frames (``legs.M0``, ``legs.o0``), the lengths (clipped into the
    slides' limits) and a mask of the rows whose every length is within them."""
    v = np.einsum("lji,blj->bli", legs.M0[:, :3, :3], points - legs.o0)
    return (v, *_stroke(legs, np.sqrt((v * v).sum(2))))


def _stroke(legs, d: np.ndarray):
    """Leg lengths ``d`` (B, L) clipped into the slides' limits, and a mask of the rows whose
    every length is within them (and not zero)."""
    lo, hi = legs.kin.lo[legs.actuators], legs.kin.hi[legs.actuators]
    ok = ((d >= np.maximum(lo - LIMIT_SLACK, SHORTEST)) & (d <= hi + LIMIT_SLACK)).all(1)
    return np.minimum(np.maximum(d, lo), hi), ok  # (np.clip costs more on small arrays)


def _trilaterate(p: np.ndarray, base: np.ndarray, rod: np.ndarray, tol: float, max_iter: int):
    """Newton from ``p`` for the point that lies ``rod[i]`` from each ``base[i]``, halving
    steps that would not reduce the error; where fewer than three distances fix it (a
    five-bar's point), the step is the least change.  Returns the point and the max error.

    Two or three distances are first intersected in closed form (``_intersect``): what
    Newton converges to where the answer is clear, without its iterations."""
    if len(rod) in (2, 3):
        found = _intersect(p.tolist(), base.tolist(), rod.tolist())
        if found is not None:
            return np.array(found[0]), found[1]
    diff = p - base
    d = np.sqrt((diff * diff).sum(1))
    r = d - rod
    cost = float(r @ r)
    for _ in range(max_iter):
        if max(map(abs, r.tolist())) < tol:
            break
        step = _position_step(diff / d[:, None], r)
        if step is None:
            break  # a singular configuration: no usable direction
        for _halving in range(12):
            p_new = p + step
            diff_new = p_new - base
            d_new = np.sqrt((diff_new * diff_new).sum(1))
            r_new = d_new - rod
            cost_new = float(r_new @ r_new)
            if cost_new < cost:
                p, diff, d, r, cost = p_new, diff_new, d_new, r_new, cost_new
                break
            step = step * 0.5
        else:
            break
    return p, max(map(abs, r.tolist()))


def _intersect(p: list, base: list, rod: list):
    """The point ``rod[i]`` from each of two or three ``base[i]`` on ``p``'s side: of the two
    such points (mirror images across the bases' plane; for two bases, in the plane through
    them and ``p``, across their line), the one nearer ``p``, if ``p`` is nearer to it than
    half their separation (else the answer is not clear: None, as also where none exists or
    the bases are degenerate).  Plain floats.  Returns ``(point, max distance error)``."""

    def sub(a, b):
        return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]

    def dot(a, b):
        return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]

    b0, b1 = base[0], base[1]
    e = sub(b1, b0)
    span = math.sqrt(dot(e, e))
    if span < 1e-12:
        return None
    ex = [c / span for c in e]
    far = sub(base[2], b0) if len(base) == 3 else sub(p, b0)  # fixes the second axis
    along = dot(ex, far)
    ey = [far[k] - along * ex[k] for k in range(3)]
    width = math.sqrt(dot(ey, ey))
    if width < 1e-12:
        return None
    ey = [c / width for c in ey]
    r0 = rod[0]
    x = (r0 * r0 - rod[1] * rod[1] + span * span) / (2.0 * span)
    if len(base) == 3:
        y = (r0 * r0 - rod[2] * rod[2] + along * along + width * width) / (2.0 * width)
        y -= along * x / width
        normal = [
            ex[1] * ey[2] - ex[2] * ey[1],
            ex[2] * ey[0] - ex[0] * ey[2],
            ex[0] * ey[1] - ex[1] * ey[0],
        ]
        h2 = r0 * r0 - x * x - y * y
    else:
        y, normal = 0.0, ey
        h2 = r0 * r0 - x * x
    if h2 <= 0.0:
        return None
    h = math.sqrt(h2)
    centre = [b0[k] + x * ex[k] + y * ey[k] for k in range(3)]
    side = 1.0 if dot(sub(p, centre), normal) >= 0.0 else -1.0
    point = [centre[k] + side * h * normal[k] for k in range(3)]
    off = sub(p, point)
    if dot(off, off) >= h2 * (1.0 - 1e-9):  # not clearly nearer to it than to its mirror
        return None
    err = 0.0
    for b, r in zip(base, rod):
        v = sub(point, b)
        err = max(err, abs(math.sqrt(dot(v, v)) - r))
    return point, err


def _trilaterate_many(p: np.ndarray, base: np.ndarray, rod: np.ndarray, tol, max_iter: int):
    """``_trilaterate`` for points (B, 3), base points (B, L, 3), distances (B, L) at once."""

    def evaluate(state):
        p, base, rod = state
        diff = p[:, None] - base
        d = np.sqrt((diff * diff).sum(2))
        return [diff, d], d - rod

    def step_of(aux, r):
        diff, d = aux
        return _position_steps(diff / d[..., None], r)

    def move(state, step):
        return [state[0] + step, state[1], state[2]]

    start = [np.array(p, dtype=float), np.array(base, dtype=float), np.array(rod, dtype=float)]
    (p, _, _), err = _newton_many(start, evaluate, step_of, move, tol, max_iter)
    return p, err


def _position_steps(J: np.ndarray, r: np.ndarray):
    """``_position_step`` for many positions: ``J`` (B, L, 3), ``r`` (B, L).  Returns the
    steps (B, 3) and a mask of the singular ones (their steps are zero)."""
    rhs = -r[..., None]
    Jt = np.swapaxes(J, 1, 2)
    try:
        if J.shape[1] == 3:
            step = np.linalg.solve(J, rhs)
        elif J.shape[1] == 2:
            step = Jt @ np.linalg.solve(J @ Jt, rhs)
        else:
            step = np.linalg.solve(Jt @ J, Jt @ rhs)
        return step[..., 0], np.zeros(len(J), dtype=bool)
    except np.linalg.LinAlgError:  # some position is singular: one by one
        steps = np.zeros((len(J), 3))
        singular = np.zeros(len(J), dtype=bool)
        for b in range(len(J)):
            one = _position_step(J[b], r[b])
            if one is None:
                singular[b] = True
            else:
                steps[b] = one
        return steps, singular


def _position_step(J: np.ndarray, r: np.ndarray) -> np.ndarray | None:
    """The Newton step ``s`` of a position (3 unknowns) with ``J·s = -r``: exact for three
    rows (by cross products), the least change for two, least squares for more; None where
    ``J`` is singular.  Plain floats for the small cases: numpy's solver costs more."""
    if len(r) == 3:
        (a, b, c), (r0, r1, r2) = J.tolist(), r.tolist()
        bc = (b[1] * c[2] - b[2] * c[1], b[2] * c[0] - b[0] * c[2], b[0] * c[1] - b[1] * c[0])
        ca = (c[1] * a[2] - c[2] * a[1], c[2] * a[0] - c[0] * a[2], c[0] * a[1] - c[1] * a[0])
        ab = (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
        det = a[0] * bc[0] + a[1] * bc[1] + a[2] * bc[2]
        if abs(det) < 1e-12:
            return None
        return np.array([-(r0 * bc[k] + r1 * ca[k] + r2 * ab[k]) / det for k in range(3)])
    if len(r) == 2:
        (a, b), (r0, r1) = J.tolist(), r.tolist()
        aa, ab, bb = sum(v * v for v in a), sum(u * v for u, v in zip(a, b)), sum(v * v for v in b)
        det = aa * bb - ab * ab
        if abs(det) < 1e-12:
            return None
        y0, y1 = (bb * r0 - ab * r1) / det, (aa * r1 - ab * r0) / det  # (J·Jᵀ)⁻¹·r
        return np.array([-(y0 * a[k] + y1 * b[k]) for k in range(3)])
    try:
        return np.linalg.solve(J.T @ J, -(J.T @ r))
    except np.linalg.LinAlgError:
        return None
