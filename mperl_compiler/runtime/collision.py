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
        ``pose(x)``: the end-effector pose, for the message.

        Samples are added until no part moves more than ``step`` between two (a closed
        loop's assembled until ``COARSE`` steps, straight between those), and each box at
        a sample is grown by ``GROW`` times its move to the next or from the last: a point
        between two samples is within half a move of one of them, so parts touching
        between samples have their grown boxes overlap at a sample (conservative; a
        closed loop's passive joints between its assembled samples are interpolated, a
        second-order error inside the margin)."""
        S, X, step = [0.0, 1.0], [x0, x1], self.model.step
        for _ in range(6 if at is not None else 0):
            moved = np.linalg.norm(self.model.motion(self.poses(np.array(X))), axis=2).max(1)
            need = np.ceil(moved / (COARSE * step)).astype(int) - 1
            if need.max() <= 0 or len(S) >= MAX_ASSEMBLED:
                break
            S, X = _refined(S, X, need, MAX_ASSEMBLED, at)
        for _ in range(3):  # straight between them (a part's move is not linear in the share)
            T = self.poses(np.array(X))
            moved = self.model.motion(T)
            need = np.ceil(np.linalg.norm(moved, axis=2).max(axis=1) / step).astype(int) - 1
            if need.max() <= 0 or len(S) >= MAX_PATH_SAMPLES:
                break
            S, X = _refined(S, X, need, MAX_PATH_SAMPLES, None)
        else:
            T = self.poses(np.array(X))
            moved = self.model.motion(T)
        # Each box at a sample grows by GROW times its larger move to a neighbour sample.
        pad = np.zeros((1, *moved.shape[1:]))
        grow = GROW * np.maximum(np.vstack([pad, moved]), np.vstack([moved, pad]))
        pose_i, a, b = self.model.hits(T, grow=grow)
        if pose_i.size:
            parts = self.model.parts
            pair = (parts[self.model.box_part[a[0]]], parts[self.model.box_part[b[0]]])
            k = int(pose_i[0])
            p = pose(X[k])[:3, 3]
            place = (
                f"{100 * S[k]:.0f} % of the way there from the current configuration, near"
                f" ({p[0]:.4g}, {p[1]:.4g}, {p[2]:.4g})"
            )
            raise CollisionError(
                f"parts '{pair[0]}' and '{pair[1]}' would touch on the way, {place}; nothing"
                " was moved (a trajectory through other waypoints may avoid it;"
                " Robot(collisions=False) turns the check off)",
                pair,
                place,
            )

    def check_path(self, X: np.ndarray, where) -> None:
        """``check`` of every configuration of a path (B x n) at once; ``where(k)``
        describes the k-th."""
        for k, pair in enumerate(self.first_contacts(X)):
            if pair is not None:
                place = where(k)
                raise CollisionError(
                    f"parts '{pair[0]}' and '{pair[1]}' would touch {place}; nothing was"
                    " returned (Robot(collisions=False) turns the check off)",
                    pair,
                    place,
                )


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
