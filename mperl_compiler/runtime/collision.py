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

    def hits(self, T: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The overlapping box pairs of a batch of poses (``T``: B x F x 4 x 4): pose
        index, box a, box b (pose by pose, in the model's pair order)."""
        none = np.zeros(0, dtype=int)
        if self.piece_a.size == 0:
            return none, none, none
        R, p = T[:, :, :3, :3], T[:, :, :3, 3]
        f = self.box_frame
        centres = np.einsum("bkij,kj->bki", R[:, f], self.centre) + p[:, f]  # B x boxes x 3
        gap = np.linalg.norm(centres[:, self.box_a] - centres[:, self.box_b], axis=2)
        pose, k = np.nonzero(gap < self.reach)  # box pairs whose bounding spheres meet
        if pose.size == 0:
            return none, none, none
        a, b = self.box_a[k], self.box_b[k]
        Ra, Rb = R[pose, f[a]], R[pose, f[b]]
        hit = _overlap(
            (centres[pose, a], Ra @ self.axes[a]),
            (centres[pose, b], Rb @ self.axes[b]),
            self.half[a],
            self.half[b],
        )
        return pose[hit], a[hit], b[hit]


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
