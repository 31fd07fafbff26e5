"""Self-collision in the controller: a conservative model of the printed parts (numpy only).

Every printed body is covered by a few oriented boxes in the frame it moves with (made at
compile time by ``analysis/collision.py`` from the exact meshes: each box holds a slab of
the body, so the boxes together hold all of it).  Two parts can only touch where two of
their boxes overlap, so "no box pair overlaps" proves the pose free; an overlap of boxes is
reported as a collision (a false alarm where the meshes themselves stay apart: the
benchmark ``benchmarks/bench_collision.py`` measures how often).

Per pose: one bounding sphere per piece (a part's boxes in one frame) culls the pairs, then
the separating-axis test (15 axes) runs on the box pairs of the pieces that remain, all in
one batch.  ``MODEL["collision"]`` holds the boxes (model metres) and the part pairs to
check: those not joined by a joint and whose relative pose changes somewhere.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import MperlError
from .frames import KinematicFrame

_I1 = np.array([1, 2, 0])  # the other two axes of each axis, for the cross-product axes
_I2 = np.array([2, 0, 1])


class CollisionError(MperlError):
    """A pose or a path on which two printed parts would touch (``parts``: their names;
    ``where``: a description of the place on the path)."""

    def __init__(self, message: str, parts: tuple[str, str] = ("", ""), where: str = ""):
        super().__init__(message)
        self.parts = parts
        self.where = where


class CollisionModel:
    """The boxes of ``MODEL["collision"]`` and the test of a pose (see the module text)."""

    def __init__(self, data: dict):
        self.parts: list[str] = list(data["parts"])
        self.frames: list[str] = list(data["frames"])
        boxes = np.asarray(data["boxes"], dtype=float).reshape(-1, 17)
        self.box_frame = boxes[:, 0].astype(int)
        self.box_part = boxes[:, 1].astype(int)
        self.centre = boxes[:, 2:5]
        self.axes = boxes[:, 5:14].reshape(-1, 3, 3)  # columns: the box's axes in its frame
        self.half = boxes[:, 14:17]
        self._pieces(data.get("pairs", []))

    def _pieces(self, pairs) -> None:
        """Pieces (a part's boxes in one frame), their bounding spheres, and the box pairs
        of every piece pair to test, each tagged with its piece pair."""
        keys = sorted({(int(p), int(f)) for p, f in zip(self.box_part, self.box_frame)})
        piece_of = {k: i for i, k in enumerate(keys)}
        self.piece_part = np.array([p for p, _ in keys], dtype=int)
        self.piece_frame = np.array([f for _, f in keys], dtype=int)
        box_piece = np.array(
            [piece_of[(int(p), int(f))] for p, f in zip(self.box_part, self.box_frame)], dtype=int
        )
        self.sphere = np.zeros((len(keys), 3))
        self.radius = np.zeros(len(keys))
        for i in range(len(keys)):
            mine = box_piece == i
            corners = self._corners(mine)
            centre = (corners.min(axis=0) + corners.max(axis=0)) / 2
            self.sphere[i] = centre
            self.radius[i] = float(np.linalg.norm(corners - centre, axis=1).max())
        wanted = {(min(a, b), max(a, b)) for a, b in pairs}
        piece_pairs = [
            (i, j)
            for i in range(len(keys))
            for j in range(i + 1, len(keys))
            if (
                min(self.piece_part[i], self.piece_part[j]),
                max(self.piece_part[i], self.piece_part[j]),
            )
            in wanted
        ]
        self.piece_a = np.array([i for i, _ in piece_pairs], dtype=int)
        self.piece_b = np.array([j for _, j in piece_pairs], dtype=int)
        ia, ib, tag = [], [], []
        for k, (i, j) in enumerate(piece_pairs):
            a, b = np.flatnonzero(box_piece == i), np.flatnonzero(box_piece == j)
            ia += np.repeat(a, len(b)).tolist()
            ib += np.tile(b, len(a)).tolist()
            tag += [k] * (len(a) * len(b))
        self.box_a, self.box_b = np.array(ia, dtype=int), np.array(ib, dtype=int)
        self.box_tag = np.array(tag, dtype=int)
        size = np.linalg.norm(self.half, axis=1)  # each box's bounding sphere
        # A path's samples are this close (the largest move of any part between two): a
        # twentieth of a typical box, so growing the boxes by it costs few false alarms.
        self.step = 0.1 * float(np.median(size)) if size.size else 1.0
        self.reach = size[self.box_a] + size[self.box_b]

    def _corners(self, mask: np.ndarray) -> np.ndarray:
        """The corners of the masked boxes in their frame (k*8 x 3)."""
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
        c, a, h = self.centre[mask], self.axes[mask], self.half[mask]
        return (c[:, None, :] + np.einsum("kij,sj,kj->ksi", a, signs, h)).reshape(-1, 3)

    def first_contact(self, frames: dict[str, np.ndarray]) -> tuple[str, str] | None:
        """The first pair of parts whose boxes overlap with the frames at ``frames`` (world
        4x4 by name, as ``Robot.frames`` gives them), or None: the pose is free."""
        if self.piece_a.size == 0:
            return None
        T = np.stack([frames[name] for name in self.frames])
        return self.first_contacts(T[None])[0]

    def first_contacts(self, T: np.ndarray) -> list[tuple[str, str] | None]:
        """``first_contact`` of each pose of a batch: ``T`` (B x F x 4 x 4) holds the
        model's frames (``self.frames``, in order) at each pose."""
        out: list[tuple[str, str] | None] = [None] * len(T)
        pose, a, b = self.hits(T)
        for k in range(len(pose) - 1, -1, -1):  # the first hit of each pose wins
            out[pose[k]] = (self.parts[self.box_part[a[k]]], self.parts[self.box_part[b[k]]])
        return out

    def contacts_in(self, T: np.ndarray) -> list[tuple[str, str]]:
        """Every part pair whose boxes overlap with the frames at ``T`` (F x 4 x 4)."""
        _, a, b = self.hits(T[None])
        pairs = dict.fromkeys(zip(self.box_part[a].tolist(), self.box_part[b].tolist()))
        return [(self.parts[i], self.parts[j]) for i, j in pairs]

    def centres(self, T: np.ndarray) -> np.ndarray:
        """The boxes' world centres at a batch of poses (B x F x 4 x 4): B x boxes x 3."""
        Tf = T[:, self.box_frame]  # (one index array: the batch axis stays first)
        return (Tf[:, :, :3, :3] @ self.centre[:, :, None])[..., 0] + Tf[:, :, :3, 3]

    def hits(self, T: np.ndarray, grow=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The overlapping box pairs of a batch of poses (``T``: B x F x 4 x 4): pose
        index, box a, box b (pose by pose, in the model's pair order).  ``grow`` (B x boxes
        x 3): each box at each pose made larger by that much along each world axis (a
        path's samples: the part's move to the next and from the last) -- a box that moves
        in a plane grows in that plane only."""
        none = np.zeros(0, dtype=int)
        if self.piece_a.size == 0:
            return none, none, none
        R, f = T[:, :, :3, :3], self.box_frame
        centres = self.centres(T)
        gap = np.linalg.norm(centres[:, self.box_a] - centres[:, self.box_b], axis=2)
        reach = self.reach
        if grow is not None:
            g = np.linalg.norm(grow, axis=2)
            reach = reach + g[:, self.box_a] + g[:, self.box_b]
        pose, k = np.nonzero(gap < reach)  # box pairs whose bounding spheres meet
        if pose.size == 0:
            return none, none, none
        a, b = self.box_a[k], self.box_b[k]
        Aa, Ab = R[pose, f[a]] @ self.axes[a], R[pose, f[b]] @ self.axes[b]
        ha, hb = self.half[a], self.half[b]
        if grow is not None:  # the world growth on each box's own axes
            ha = ha + (grow[pose, a, None, :] @ np.abs(Aa))[:, 0]
            hb = hb + (grow[pose, b, None, :] @ np.abs(Ab))[:, 0]
        hit = _overlap((centres[pose, a], Aa), (centres[pose, b], Ab), ha, hb)
        return pose[hit], a[hit], b[hit]

    def motion(self, T: np.ndarray) -> np.ndarray:
        """How far any point of each box moves along each world axis between consecutive
        poses of a batch (B x F x 4 x 4): (B-1) x boxes x 3 bounds (a corner's move is its
        centre's plus its frame's turn applied to the corner's offset, at most the turn's
        row norm times the box's half diagonal on each axis)."""
        dc = np.abs(np.diff(self.centres(T), axis=0))
        dR = np.linalg.norm(np.diff(T[:, self.box_frame][:, :, :3, :3], axis=0), axis=3)
        return dc + dR * np.linalg.norm(self.half, axis=1)[:, None]


def _overlap(a, b, ha: np.ndarray, hb: np.ndarray) -> np.ndarray:
    """Whether each pair of oriented boxes overlaps (the separating-axis test: no face
    normal of either and no cross product of two edges separates them).  The face normals
    settle most pairs; the nine edge axes are tried on the rest only."""
    (ca, Aa), (cb, Ab) = a, b
    R = np.einsum("kji,kjl->kil", Aa, Ab)  # R[i, j] = a_i . b_j
    t = np.einsum("kji,kj->ki", Aa, cb - ca)  # the centres' offset on a's axes
    absR = np.abs(R) + 1e-12
    sep = (np.abs(t) > ha + np.einsum("kij,kj->ki", absR, hb)).any(axis=1)
    sep |= (np.abs(np.einsum("ki,kij->kj", t, R)) > np.einsum("ki,kij->kj", ha, absR) + hb).any(
        axis=1
    )
    left = np.flatnonzero(~sep)
    if left.size:
        t, R, absR, ha, hb = t[left], R[left], absR[left], ha[left], hb[left]
        lhs = np.abs(t[:, _I2, None] * R[:, _I1, :] - t[:, _I1, None] * R[:, _I2, :])
        rhs = (
            ha[:, _I1, None] * absR[:, _I2, :]
            + ha[:, _I2, None] * absR[:, _I1, :]
            + hb[:, None, _I1] * absR[:, :, _I2]
            + hb[:, None, _I2] * absR[:, :, _I1]
        )
        sep[left] = (lhs > rhs).reshape(left.size, -1).any(axis=1)
    return ~sep


class CollisionGuard:
    """A robot's use of its collision model: the frames it needs at a configuration (or a
    batch of them), the test, and the error that names both parts and the place."""

    def __init__(self, model_data: dict, component_frames: list[dict], n: int):
        self.model = CollisionModel(model_data)
        # Only the frames the boxes ride on, and their parents, are evaluated.
        needed: set[int] = set()
        index = {d["name"]: i for i, d in enumerate(component_frames)}
        for name in self.model.frames:
            i = index[name]
            while i >= 0 and i not in needed:
                needed.add(i)
                i = component_frames[i]["parent"]
        self.order = sorted(needed)
        self.frames = {i: KinematicFrame(component_frames[i], n) for i in self.order}
        self.parent = {i: component_frames[i]["parent"] for i in self.order}
        self.slot = [index[name] for name in self.model.frames]
        self.single = FloatCheck(self, component_frames)  # one pose: plain floats

    def poses(self, X: np.ndarray) -> np.ndarray:
        """The model's frames at configurations ``X`` (B x n): B x F x 4 x 4."""
        world: dict[int, np.ndarray] = {}
        for i in self.order:
            T = self.frames[i].evaluate(X, jacobian=False)[0]
            p = self.parent[i]
            world[i] = T if p < 0 else world[p] @ T
        return np.stack([world[i] for i in self.slot], axis=1)

    def first_contacts(self, X: np.ndarray) -> list[tuple[str, str] | None]:
        """The first touching pair of parts at each configuration of ``X`` (or None)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if len(X) == 1:
            return [self.single.first_contact(X[0])]
        return self.model.first_contacts(self.poses(X))

    def check(self, x: np.ndarray, where: str) -> None:
        """``CollisionError`` if two parts touch at configuration ``x`` (``where``: the
        place, for the message)."""
        pair = self.first_contacts(x)[0]
        if pair is not None:
            raise CollisionError(
                f"parts '{pair[0]}' and '{pair[1]}' would touch {where}; nothing was moved"
                " (Robot(collisions=False) turns the check off)",
                pair,
                where,
            )

    def check_motion(self, x0: np.ndarray, x1: np.ndarray, at, pose) -> None:
        """``CollisionError`` if two parts touch anywhere on the motion from configuration
        ``x0`` to ``x1``, not only at its ends (the motors moved straight).  ``at(x, s)``:
        a closed loop's configuration a share ``s`` of the way, its passive joints followed
        from the sample ``x`` before it (None: a serial robot, whose joints move straight);
        ``pose(x)``: the end-effector pose, for the message (see ``sweep``)."""
        hit = self.sweep([0.0, 1.0], [x0, x1], at)
        if hit is not None:
            s, x, pair = hit
            p = pose(x)[:3, 3]
            place = (
                f"{100 * s:.0f} % of the way there from the current configuration, near"
                f" ({p[0]:.4g}, {p[1]:.4g}, {p[2]:.4g})"
            )
            raise CollisionError(
                f"parts '{pair[0]}' and '{pair[1]}' would touch on the way, {place}; nothing"
                " was moved (a trajectory through other waypoints may avoid it;"
                " Robot(collisions=False) turns the check off)",
                pair,
                place,
            )

    def sweep(self, S: list, X: list, at) -> tuple[float, np.ndarray, tuple[str, str]] | None:
        """The first place (share of the way, configuration, part pair) where two parts
        may touch on the motion through the configurations ``X`` at shares ``S`` of the
        way (the motors straight between consecutive ones; ``at`` as in
        ``check_motion``), or None: the whole motion is free.

        Samples are added until no part moves more than ``step`` between two (a closed
        loop's assembled until ``COARSE`` steps, straight between those), and each box at
        a sample is grown by ``GROW`` times its move to the next or from the last: a point
        between two samples is within half a move of one of them, so parts touching
        between samples have their grown boxes overlap at a sample (conservative; a
        closed loop's passive joints between its assembled samples are interpolated, a
        second-order error inside the margin).  The caps on samples grow with ``X``: a
        long path is as finely checked as a short motion."""
        S, X, step = list(S), list(X), self.model.step
        cap = max(MAX_PATH_SAMPLES, 2 * len(S))
        if at is not None:
            S, X = self._assembled(S, X, at, max(MAX_ASSEMBLED, 2 * len(S)))
        for _ in range(3):  # straight between them (a part's move is not linear in the share)
            T = self.poses(np.array(X))
            moved = self.model.motion(T)
            need = np.ceil(np.linalg.norm(moved, axis=2).max(axis=1) / step).astype(int) - 1
            if need.max() <= 0 or len(S) >= cap:
                break
            S, X = _refined(S, X, need, cap, None)
        else:
            T = self.poses(np.array(X))
            moved = self.model.motion(T)
        hit = self._first_hit(S, X, T, moved, cap)
        if hit is None:
            return None
        k, pair, S, X = hit
        return S[k], X[k], pair

    def _assembled(self, S: list, X: list, at, cap: int) -> tuple[list, list]:
        """A closed loop's samples, assembled by ``at``, until parts move at most ``COARSE``
        steps between two (at most ``cap``)."""
        for _ in range(6):
            moved = np.linalg.norm(self.model.motion(self.poses(np.array(X))), axis=2).max(1)
            need = np.ceil(moved / (COARSE * self.model.step)).astype(int) - 1
            if need.max() <= 0 or len(S) >= cap:
                break
            S, X = _refined(S, X, need, cap, at)
        return S, X

    def _first_hit(self, S: list, X: list, T: np.ndarray, moved: np.ndarray, cap: int):
        """The first sample (index, part pair, and the samples) where the grown boxes
        overlap, or None.
        Where only the growth makes them overlap (the boxes themselves are apart there),
        the intervals on either side are cut in four and checked again, up to
        ``REFINE`` times: the growth shrinks with them, and so do the false alarms."""
        model = self.model
        for round_ in range(REFINE + 1):
            # Each box at a sample grows by GROW times its larger move to a neighbour.
            pad = np.zeros((1, *moved.shape[1:]))
            grow = GROW * np.maximum(np.vstack([pad, moved]), np.vstack([moved, pad]))
            pose_i, a, b = model.hits(T, grow=grow)
            if not pose_i.size:
                return None
            k = int(pose_i[0])
            bare = model.hits(T[k : k + 1])[0].size > 0
            if bare or round_ == REFINE or len(S) >= cap:
                pair = (model.parts[model.box_part[a[0]]], model.parts[model.box_part[b[0]]])
                return k, pair, S, X
            need = np.zeros(len(S) - 1, dtype=int)
            need[max(k - 1, 0) : k + 1] = 3
            S, X = _refined(S, X, need, cap, None)
            T = self.poses(np.array(X))
            moved = model.motion(T)
        return None

    def check_path(self, X: np.ndarray, at, pose) -> None:
        """``CollisionError`` if two parts touch anywhere on a path through the
        configurations ``X`` (B x n, a trajectory's), between its steps as well as at them
        (the motors straight from each to the next, as ``actuate`` drives them): the
        ``sweep`` of the whole path at once.  ``at`` and ``pose`` as in ``check_motion``,
        ``s`` the share of the whole path."""
        count = len(X)
        hit = self.sweep(np.linspace(0.0, 1.0, count).tolist(), list(X), at)
        if hit is None:
            return
        s, x, pair = hit
        p, k = pose(x)[:3, 3], s * (count - 1)
        step = (
            f"at step {round(k)} of {count}"
            if abs(k - round(k)) < 1e-9
            else f"between steps {math.floor(k)} and {math.floor(k) + 1} of {count}"
        )
        place = f"{step} of the path, near ({p[0]:.4g}, {p[1]:.4g}, {p[2]:.4g})"
        raise CollisionError(
            f"parts '{pair[0]}' and '{pair[1]}' would touch {place}; nothing was returned"
            " (Robot(collisions=False) turns the check off)",
            pair,
            place,
        )


REFINE = 6  # times the samples around a sample flagged only by the growth are cut in four
GROW = 0.6  # half a move, and a fifth more for the arc a point takes between two samples
COARSE = 4  # a closed loop's assembled samples: parts move at most this many steps between
MAX_ASSEMBLED = 24  # (each costs a ``follow``)
MAX_PATH_SAMPLES = 400  # beyond, the boxes grow by the larger move between samples instead


def _refined(S: list, X: list, need: np.ndarray, cap: int, at) -> tuple[list, list]:
    """The samples ``S`` (shares of the way) and configurations ``X`` with ``need[i]`` more
    in interval ``i`` (fewer where that would pass ``cap`` in all): from ``at`` (see
    ``check_motion``), or straight between the interval's ends."""
    need = np.maximum(need, 0)
    room, total = max(cap - len(S), 0), int(need.sum())
    if total > room:
        need = need * room // total
    if at is None:  # straight: every new sample at once
        S0, X0 = np.asarray(S), np.asarray(X)
        i = np.repeat(np.arange(len(need)), need + 1)
        j = np.arange(len(i)) - np.repeat(np.cumsum(need + 1) - (need + 1), need + 1)
        w = (j / (need + 1)[i])[:, None]
        S2 = np.append(S0[i] + (S0[i + 1] - S0[i]) * w[:, 0], S0[-1])
        return S2.tolist(), list(np.vstack([X0[i] + w * (X0[i + 1] - X0[i]), X0[-1:]]))
    S2, X2 = [S[0]], [X[0]]
    for i, extra in enumerate(need.tolist()):
        for j in range(1, extra + 1):
            S2.append(S[i] + (S[i + 1] - S[i]) * j / (extra + 1))
            X2.append(at(X2[-1], S2[-1]))
        S2.append(S[i + 1])
        X2.append(X[i + 1])
    return S2, X2


ALTERNATIVES = 12  # random starts tried for a collision-free solution of a colliding target


def nearest_free(robot, guard: CollisionGuard, x: np.ndarray, t: np.ndarray, accept) -> np.ndarray:
    """``x`` if it is collision-free, else the solution of target ``t`` nearest the robot's
    configuration among those found from ``ALTERNATIVES`` random starts that are free and
    that ``accept(x)`` (the caller's own check of an answer); where there is none,
    ``CollisionError`` naming the pair at ``x``."""
    pair = guard.first_contacts(x)[0]
    if pair is None:
        return x
    kin = robot.kinematics
    lo, hi = np.maximum(kin.lo, -np.pi), np.minimum(kin.hi, np.pi)
    found = []
    for _ in range(ALTERNATIVES):
        start = robot._rng.uniform(lo, hi)
        y, _, ok = kin.solve_target(start, t, robot._rng)
        if ok and accept(y):
            found.append(y)
    free = [
        y
        for y, p in zip(found, guard.first_contacts(np.array(found)) if found else [])
        if p is None
    ]
    if free:
        act = kin.actuated
        here = robot.joint_values[act]
        return min(free, key=lambda y: float(np.linalg.norm(y[act] - here)))
    p = t[:3, 3] if t.shape == (4, 4) else t
    where = f"at the target ({p[0]:.4g}, {p[1]:.4g}, {p[2]:.4g})"
    raise CollisionError(
        f"parts '{pair[0]}' and '{pair[1]}' would touch {where}, and no collision-free"
        f" solution was found ({len(found)} other solutions tried); nothing was moved"
        " (Robot(collisions=False) turns the check off)",
        pair,
        where,
    )


def check_motion(robot, guard: CollisionGuard, x1: np.ndarray) -> None:
    """``guard.check_motion`` of the robot's motors moving straight from its configuration
    to ``x1`` (``move``, ``actuate``): a serial robot's joints turn together; a closed
    loop's passive joints follow from each sample to the next (``follow``; where that
    fails, the straight line between the configurations stands in)."""
    kin, x0 = robot.kinematics, np.array(robot.joint_values, dtype=float)
    if np.array_equal(x0, x1):
        return
    at = None
    if kin.closures:
        act = kin.actuated

        def at(x, s):
            target = np.array(x, dtype=float)
            target[act] = x0[act] + s * (x1[act] - x0[act])
            y, _, ok = kin.follow(x, target, robot._rng)
            return y if ok else x0 + s * (x1 - x0)

    guard.check_motion(x0, x1, at, kin.pose)


def check_trajectory(robot, guard: CollisionGuard, X: np.ndarray) -> None:
    """``guard.check_path`` of a trajectory's configurations ``X`` (``Robot.trajectory``):
    between two steps the motors move straight, a serial robot's joints with them; a
    closed loop's passive joints follow from each sample (``follow``; where that fails,
    the straight line between the path's configurations stands in)."""
    kin, X = robot.kinematics, np.asarray(X, dtype=float)
    at = None
    if kin.closures and len(X) > 1:
        act, last = kin.actuated, len(X) - 1

        def at(x, s):
            i = min(int(s * last), last - 1)  # the path's step the share falls in
            w = s * last - i
            target = np.array(x, dtype=float)
            target[act] = X[i, act] + w * (X[i + 1, act] - X[i, act])
            y, _, ok = kin.follow(x, target, robot._rng)
            return y if ok else X[i] + w * (X[i + 1] - X[i])

    guard.check_path(X, at, kin.pose)


# --------------------------------------------------------------------------- one pose
# ``move`` and ``actuate`` test one configuration at a time, where numpy's per-call cost
# (a few µs an operation, dozens of operations) outweighs the arithmetic: the same test in
# plain floats.  A pose is a 3x4 matrix as a flat list of 12 floats, row by row.


def _mul(a: list, b: list) -> list:
    """The product of two 3x4 poses (flat lists)."""
    out = [0.0] * 12
    for r in range(0, 12, 4):
        a0, a1, a2, a3 = a[r], a[r + 1], a[r + 2], a[r + 3]
        out[r] = a0 * b[0] + a1 * b[4] + a2 * b[8]
        out[r + 1] = a0 * b[1] + a1 * b[5] + a2 * b[9]
        out[r + 2] = a0 * b[2] + a1 * b[6] + a2 * b[10]
        out[r + 3] = a0 * b[3] + a1 * b[7] + a2 * b[11] + a3
    return out


class _FloatFrame:
    """``KinematicFrame.evaluate`` of one configuration in plain floats (no Jacobian)."""

    def __init__(self, data: dict):
        eye = np.eye(4)
        consts = [np.asarray(m, dtype=float) for m in data["consts"]]
        self.first = [float(v) for v in consts[0][:3].ravel()]
        self.steps = []
        for k, (kind, axis, var, coeff, offset) in enumerate(data["ops"]):
            m = consts[k + 1]
            after = None if np.all(np.abs(m - eye) <= 1e-5 * eye) else m[:3].ravel().tolist()
            self.steps.append((int(kind), int(axis), int(var), float(coeff), float(offset), after))

    def is_identity(self) -> bool:
        """No op and no offset: the frame is its parent's."""
        return not self.steps and self.first == [1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0, 0]

    def pose(self, q: list) -> list:
        m = list(self.first)
        for kind, axis, var, coeff, offset, after in self.steps:
            value = coeff * q[var] + offset
            if kind == 0:  # ROT about local ``axis``: its two other columns turn
                a, b = (axis + 1) % 3, (axis + 2) % 3
                c, s = math.cos(value), math.sin(value)
                for r in (0, 4, 8):
                    ca, cb = m[r + a], m[r + b]
                    m[r + a], m[r + b] = c * ca + s * cb, c * cb - s * ca
            else:  # TRANS along local ``axis``
                for r in (0, 4, 8):
                    m[r + 3] += value * m[r + axis]
            if after is not None:
                m = _mul(m, after)
        return m


def _apart(ca, A, ha, cb, B, hb) -> bool:  # noqa: C901 (the 15 axes, written out)
    """The separating-axis test of two boxes in plain floats (centres, axes as three
    3-vectors, half sizes): True where some axis separates them (``_overlap``'s test,
    written out: loops and lists cost more than the arithmetic here)."""
    (a0, a1, a2), (b0, b1, b2) = A, B
    dx, dy, dz = cb[0] - ca[0], cb[1] - ca[1], cb[2] - ca[2]
    e0, e1, e2 = ha
    f0, f1, f2 = hb
    t0 = a0[0] * dx + a0[1] * dy + a0[2] * dz
    t1 = a1[0] * dx + a1[1] * dy + a1[2] * dz
    t2 = a2[0] * dx + a2[1] * dy + a2[2] * dz
    r00 = a0[0] * b0[0] + a0[1] * b0[1] + a0[2] * b0[2]
    r01 = a0[0] * b1[0] + a0[1] * b1[1] + a0[2] * b1[2]
    r02 = a0[0] * b2[0] + a0[1] * b2[1] + a0[2] * b2[2]
    q00, q01, q02 = abs(r00) + 1e-12, abs(r01) + 1e-12, abs(r02) + 1e-12
    if abs(t0) > e0 + f0 * q00 + f1 * q01 + f2 * q02:
        return True
    r10 = a1[0] * b0[0] + a1[1] * b0[1] + a1[2] * b0[2]
    r11 = a1[0] * b1[0] + a1[1] * b1[1] + a1[2] * b1[2]
    r12 = a1[0] * b2[0] + a1[1] * b2[1] + a1[2] * b2[2]
    q10, q11, q12 = abs(r10) + 1e-12, abs(r11) + 1e-12, abs(r12) + 1e-12
    if abs(t1) > e1 + f0 * q10 + f1 * q11 + f2 * q12:
        return True
    r20 = a2[0] * b0[0] + a2[1] * b0[1] + a2[2] * b0[2]
    r21 = a2[0] * b1[0] + a2[1] * b1[1] + a2[2] * b1[2]
    r22 = a2[0] * b2[0] + a2[1] * b2[1] + a2[2] * b2[2]
    q20, q21, q22 = abs(r20) + 1e-12, abs(r21) + 1e-12, abs(r22) + 1e-12
    if abs(t2) > e2 + f0 * q20 + f1 * q21 + f2 * q22:
        return True
    if abs(t0 * r00 + t1 * r10 + t2 * r20) > e0 * q00 + e1 * q10 + e2 * q20 + f0:
        return True
    if abs(t0 * r01 + t1 * r11 + t2 * r21) > e0 * q01 + e1 * q11 + e2 * q21 + f1:
        return True
    if abs(t0 * r02 + t1 * r12 + t2 * r22) > e0 * q02 + e1 * q12 + e2 * q22 + f2:
        return True
    # The nine edge-edge axes a_i x b_j (Gottschalk's table).
    R = ((r00, r01, r02), (r10, r11, r12), (r20, r21, r22))
    Q = ((q00, q01, q02), (q10, q11, q12), (q20, q21, q22))
    t, e, f = (t0, t1, t2), ha, hb
    for i in range(3):
        i1, i2 = _NEXT[i]
        Ri1, Ri2, Qi, Qi1, Qi2 = R[i1], R[i2], Q[i], Q[i1], Q[i2]
        for j in range(3):
            j1, j2 = _NEXT[j]
            if abs(t[i2] * Ri1[j] - t[i1] * Ri2[j]) > (
                e[i1] * Qi2[j] + e[i2] * Qi1[j] + f[j1] * Qi[j2] + f[j2] * Qi[j1]
            ):
                return True
    return False


_NEXT = ((1, 2), (2, 0), (0, 1))


def _rotate(T: list, v: list) -> tuple:
    """The rotation of 3x4 pose ``T`` applied to ``v``."""
    x, y, z = v
    return (
        T[0] * x + T[1] * y + T[2] * z,
        T[4] * x + T[5] * y + T[6] * z,
        T[8] * x + T[9] * y + T[10] * z,
    )


def _place(T: list, v: list) -> tuple:
    """Point ``v`` moved by 3x4 pose ``T``."""
    x, y, z = _rotate(T, v)
    return x + T[3], y + T[7], z + T[11]


def _near(p: tuple, q: tuple, reach: float) -> bool:
    dx, dy, dz = p[0] - q[0], p[1] - q[1], p[2] - q[2]
    return dx * dx + dy * dy + dz * dz < reach * reach


def _box_table(m: CollisionModel) -> list[tuple]:
    """Per box: its frame, centre and axes (three vectors) in that frame, half sizes, the
    radius of its bounding sphere, its part (plain Python numbers)."""
    return [
        (
            int(m.box_frame[k]),
            m.centre[k].tolist(),
            m.axes[k].T.tolist(),
            m.half[k].tolist(),
            float(np.linalg.norm(m.half[k])),
            int(m.box_part[k]),
        )
        for k in range(len(m.half))
    ]


def _piece_pairs(m: CollisionModel) -> list[tuple]:
    """Per piece pair to test (in the model's order): both pieces and their box pairs."""
    boxes_of: dict[int, list] = {}
    for k, (a, b) in enumerate(zip(m.box_a.tolist(), m.box_b.tolist())):
        boxes_of.setdefault(int(m.box_tag[k]), []).append((a, b))
    return [
        (int(i), int(j), boxes_of.get(k, []))
        for k, (i, j) in enumerate(zip(m.piece_a.tolist(), m.piece_b.tolist()))
    ]


class FloatCheck:
    """``CollisionGuard.first_contacts`` of one configuration in plain floats: the frames
    the boxes ride on, a bounding sphere per piece (a part's boxes in one frame) and per
    box culling the pairs, the separating-axis test on the rest; the first touching pair
    in the model's order, as the batched test gives it."""

    def __init__(self, guard: CollisionGuard, component_frames: list[dict]):
        m = guard.model
        # Frames that no joint moves (no op on them or above) are placed once, here; a
        # frame with no op and no offset of its own is its parent's.
        self.fixed: dict[int, list] = {}
        self.order = []
        for i in guard.order:
            frame, parent = _FloatFrame(component_frames[i]), guard.parent[i]
            if frame.steps or (parent >= 0 and parent not in self.fixed):
                self.order.append((i, None if frame.is_identity() else frame, parent))
            else:
                T = frame.pose([])
                self.fixed[i] = T if parent < 0 else _mul(self.fixed[parent], T)
        self.slot = guard.slot
        self.parts = m.parts
        self.box = _box_table(m)
        self.pieces = [
            (int(f), c.tolist(), float(r)) for f, c, r in zip(m.piece_frame, m.sphere, m.radius)
        ]
        self.pairs = _piece_pairs(m)

    def frames(self, x) -> list:
        """The model's frames (flat 3x4 lists, in ``model.frames`` order) at ``x``."""
        q = [float(v) for v in x]
        world = dict(self.fixed)
        for i, frame, parent in self.order:
            if frame is None:
                world[i] = world[parent]
                continue
            T = frame.pose(q)
            world[i] = T if parent < 0 else _mul(world[parent], T)
        return [world[i] for i in self.slot]

    def first_contact(self, x) -> tuple[str, str] | None:
        """The first pair of parts whose boxes overlap at configuration ``x``, or None."""
        F = self.frames(x)
        spheres = [_place(F[f], c) for f, c, _ in self.pieces]
        world: dict[int, tuple] = {}
        for i, j, boxes in self.pairs:
            if not _near(spheres[i], spheres[j], self.pieces[i][2] + self.pieces[j][2]):
                continue
            for a, b in boxes:
                wa, wb = self._world(F, a, world), self._world(F, b, world)
                if not _near(wa[0], wb[0], self.box[a][4] + self.box[b][4]):
                    continue
                if not _apart(wa[0], wa[1], self.box[a][3], wb[0], wb[1], self.box[b][3]):
                    return self.parts[self.box[a][5]], self.parts[self.box[b][5]]
        return None

    def _world(self, F: list, k: int, memo: dict) -> tuple:
        """Box ``k``'s world centre and axes (kept in ``memo`` for the pose)."""
        if k not in memo:
            f, c, axes, _, _, _ = self.box[k]
            T = F[f]
            memo[k] = (_place(T, c), [_rotate(T, a) for a in axes])
        return memo[k]
