"""The workspace and singularity map: a grid around home, each point solved and measured.

The grid (the MPERL paper's "starting from the centre, the work space is evenly divided in
each direction": 81 cells for the planar SCARAs, 541 for the spatial robots):

* **shape** — the points of a square (planar robots, in the motion plane) or cubic
  (spatial robots) lattice within ``GRID_RADIUS`` = 5 spacings of the home end-effector
  position.  In the plane that is exactly 81 points (the Gauss circle count for r = 5).
  In space a lattice ball holds 515 points (r² ≤ 25) or 587 (r² ≤ 26), never 541, so the
  spatial grid adds the 26 points at half a spacing around home (a 3x3x3 block without its
  centre): 515 + 26 = 541, and the neighbourhood the robot starts in is mapped twice as
  finely.
* **extent** — "starting from the centre, the work space is evenly divided in each
  direction": the spacing along each axis, on each side of home, is a fifth of the robot's
  reach from home that way (plus 10 %), so the ball becomes a (piecewise) ellipsoid whose
  semi-axes are those reaches, and a home near one edge of the workspace does not waste
  half the cells outside it.  The reach is estimated by sampling: 160 actuator settings
  (half uniform over their ranges, half near home), each assembled from home's passive
  joints by a batched least squares, or closed-form legs' Newton on the platform pose (what
  ``Robot.forward`` does); the largest distance of
  their end effector from home each way along each axis is the reach.  A planar robot's
  motion plane is the plane of those samples (the world's xy/yz/zx plane when it is one of
  them, so the picture's axes are world axes).
* **measure** — each point is solved by inverse kinematics (a position target; a "pose" task
  robot keeps its home orientation) and its distance to a singularity is
  ``Kinematics.min_singular_value`` (computed here for the whole batch at once, by the same
  definition).  Points that cannot be solved are unreachable (``msv`` None).
* **the controller's verdict** — a point counts as reachable exactly where ``Robot()``'s
  ``move`` from home reaches it, and is measured at the configuration that gives: a
  closed-form arm's solution nearest home; where the robot has closed-form legs, their
  solution in home's assembly mode (the continuation can cross a singular curve into
  another mode, which the controller refuses); a solution found by continuation is kept
  only in home's assembly mode (a grid point: where batched ``follow`` steps from the
  neighbour it was continued from, itself in that mode, give it back; the rest, and the
  refined points, by ``solve_target`` from home); a point neither reached gets ``RESTARTS`` random starts in
  one batch (the controller's restarts reach branches that continuation from home misses,
  such as an elbow flipped at a joint limit).
* **threshold** — "near singular" is ``THRESHOLD_FRACTION`` (a tenth) of the median msv over
  the reachable grid points: the measure has units (m/rad for a SCARA, mixed for a pose
  task), so only a value relative to the robot's own typical conditioning means anything.
* **refinement** — ``levels`` times, every lattice edge with an endpoint below
  ``REFINE_FACTOR`` (3) times the threshold (a thin singular curve between two grid points
  leaves both well above the threshold itself: the five-bar's direct singularity), or with one endpoint reachable and the other not, gets its midpoint solved (started from
  the reachable endpoint); the edges around refined points are considered on the next level
  at half the spacing.

Everything is batched: one damped least-squares over a whole wave of points at once (stacks
of ``np.linalg.solve``), the waves growing outward from home so every point starts from its
nearest solved neighbour (continuation keeps the solutions on home's branch and assembly
mode); the controller's verdict then solves per point only where its answer may differ
(closed-form legs in batches; a continued solution in a closed loop, checked for home's
assembly mode; the random restarts for unreached points in one batch).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.controller_model import WorkspaceData
from ..runtime.assembly import SAME_POSE
from ..runtime.kinematics import Kinematics
from ..runtime.lm import solve_least_squares_many
from ..runtime.se3 import rotvec

GRID_RADIUS = 5
THRESHOLD_FRACTION = 0.1
# Cells are refined around points below REFINE_FACTOR x the threshold: a thin singular
# curve between two grid points leaves both of them well above the threshold itself.
REFINE_FACTOR = 3.0
SAMPLES = 160
TOLERANCE = 1e-9  # max |residual| for a point to count as reached
NEIGHBOUR = 1.8  # a solved point this near (in spacings; > √3) may start a continuation
# From a neighbour's solution Newton-like steps converge in 3-10 iterations; a point still
# unsolved after 15 is almost always outside the workspace (and gets a second try from
# another neighbour), so more iterations would only be spent on unreachable points.
WAVE_ITERATIONS = 15
# The sampled reach falls a little short of the true one; a margin puts the workspace's
# edge inside the grid, where refinement can follow it.
REACH_MARGIN = 1.1
# Random starts per point that neither continuation nor closed-form legs reached (in one
# batch): the controller's restarts find branches the continuation from home does not.
RESTARTS = 4
# A continued point is in its neighbour's assembly mode where ``follow``'s steps (the
# controller's: at most 0.15 of each actuator's range each) assemble it from the neighbour.
FOLLOW_STEP = 0.15
FOLLOW_STEPS = 4  # more than this many steps from the neighbour: solved from home instead


# --------------------------------------------------------------------------- batched solver
class BatchSolver:
    """Damped least squares on many configurations at once (each row its own problem)."""

    def __init__(
        self, kin: Kinematics, orientation: np.ndarray | None, unknowns: np.ndarray | None = None
    ):
        self.kin = kin
        self.orientation = orientation  # fixed end-effector rotation for "pose" tasks
        self.idx = kin.solvable if unknowns is None else np.asarray(unknowns, dtype=int)

    def residual(self, X: np.ndarray, targets: np.ndarray | None):
        """Residuals ``(B, m)`` and Jacobians ``(B, m, solvable)``: the task (if ``targets``,
        positions ``(B, 3)``) then every closure."""
        kin = self.kin
        frames = {c.a for c in kin.closures} | {c.b for c in kin.closures}
        if targets is not None:
            frames.add(kin.ee)
        poses, jacs = kin.evaluate(X, sorted(frames))
        rs, Js = [], []
        if targets is not None:
            T, J = poses[kin.ee], jacs[kin.ee]
            rs.append(T[:, :3, 3] - targets)
            if self.orientation is not None:
                rs.append(rotvec(T[:, :3, :3] @ self.orientation.T))
                Js.append(J)
            else:
                Js.append(J[:, :3])
        for c in kin.closures:
            r, J = c.residual(poses, jacs)
            rs.append(r)
            Js.append(J)
        if not rs:
            return np.zeros((X.shape[0], 0)), np.zeros((X.shape[0], 0, self.idx.size))
        return np.concatenate(rs, 1), np.concatenate(Js, 1)[:, :, self.idx]

    def solve(
        self,
        X0: np.ndarray,
        targets: np.ndarray | None,
        max_iter: int = 40,
        tol: float = TOLERANCE,
    ):
        """Bounded Levenberg–Marquardt per row (``runtime.lm.solve_least_squares_many``).
        Returns ``(X, max |r| per row, converged per row)``."""
        kin = self.kin

        def fun(X: np.ndarray, rows: np.ndarray):
            return self.residual(X, None if targets is None else targets[rows])

        return solve_least_squares_many(
            fun, X0, self.idx, kin.lo, kin.hi, kin.periodic, tol, max_iter
        )


# --------------------------------------------------------------------------- the grid
@dataclass
class Grid:
    """Lattice points ``centre + Σ key_i / 2 · spacing_i · axis_i`` (keys in half spacings);
    the spacing along an axis may differ on its two sides of home (row 0: the negative side,
    row 1: the positive side), so a home near the workspace's edge still gets its cells."""

    centre: np.ndarray  # (3,)
    axes: np.ndarray  # (d, 3) orthonormal directions
    spacing: np.ndarray  # (2, d) metres: towards -axis, towards +axis

    def points(self, keys: np.ndarray) -> np.ndarray:
        step = np.where(keys < 0, self.spacing[0], self.spacing[1])
        return self.centre + (0.5 * keys * step) @ self.axes

    def initial_keys(self) -> np.ndarray:
        d = self.axes.shape[0]
        r = np.arange(-GRID_RADIUS, GRID_RADIUS + 1)
        lattice = np.stack(np.meshgrid(*[r] * d, indexing="ij"), -1).reshape(-1, d)
        keys = 2 * lattice[(lattice**2).sum(1) <= GRID_RADIUS**2]
        if d == 3:  # the 26 half-spacing points around home: 515 + 26 = 541
            core = np.stack(np.meshgrid(*[np.arange(-1, 2)] * 3, indexing="ij"), -1)
            core = core.reshape(-1, 3)
            keys = np.concatenate([keys, core[np.abs(core).sum(1) > 0]])
        # Sorted by distance from home, so continuation waves grow outward.
        return keys[np.argsort((keys**2).sum(1), kind="stable")]


def _sample_reach(kin: Kinematics, home: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """End-effector positions the robot's forward kinematics reaches from home: actuator
    values spread over their ranges (half uniform, half near home), every other joint
    assembled from its home value (as ``Robot.forward`` does: the assembly nearest home).
    Serial joints that are not actuated are spread over their ranges too."""
    lo = np.where(np.isfinite(kin.lo), kin.lo, home - 1.0)
    hi = np.where(np.isfinite(kin.hi), kin.hi, home + 1.0)
    X = np.tile(home, (SAMPLES, 1))
    free = kin.actuated if kin.closures else kin.solvable
    half = SAMPLES // 2
    X[:half, free] = rng.uniform(lo[free], hi[free], (half, free.size))
    X[half:, free] += rng.uniform(-0.25, 0.25, (SAMPLES - half, free.size)) * (hi - lo)[free]
    X = np.clip(X, lo, hi)
    ok = np.ones(SAMPLES, bool)
    legs = kin.legs
    if legs is not None and legs.exact and legs.posed:
        # Closed-form legs: ``forward``'s Newton on the platform pose, for all at once.
        T0 = np.repeat(kin.pose(home)[None], SAMPLES, axis=0)
        T, _, ok = legs.forward_many(T0, X[:, legs.actuators], np.full(SAMPLES, 1e-6))
        return T[ok][:, :3, 3]
    if kin.closures and kin.passive.size:
        # The reach needs no more than millimetres: a loose tolerance, few iterations.
        solver = BatchSolver(kin, None, kin.passive)
        X, _, ok = solver.solve(X, None, max_iter=30, tol=1e-6)
    poses, _ = kin.evaluate(X[ok], [kin.ee], jacobian=False)
    return poses[kin.ee][:, :3, 3]


def make_grid(kin: Kinematics, home: np.ndarray, planar: bool, seed: int = 0) -> Grid:
    """The grid's centre (home), axes (world axes; the motion plane for planar robots) and
    spacing (a fifth of the sampled reach, plus a margin, along each axis on each side)."""
    centre = kin.pose(home)[:3, 3]
    delta = _sample_reach(kin, home, np.random.default_rng(seed)) - centre
    if planar:
        axes = _plane_axes(delta)
    else:
        axes = np.eye(3)
    along = delta @ axes.T
    if along.shape[0]:
        reach = np.stack([np.maximum(-along.min(0), 0.0), np.maximum(along.max(0), 0.0)])
    else:
        reach = np.zeros((2, axes.shape[0]))
    if not np.any(reach > 1e-9):
        reach = np.ones_like(reach)  # nothing moved: map a metre around home
    # A side the samples barely reach still gets cells (home may sit on the workspace's
    # edge, or a direction be nearly flat): at least a tenth of the largest reach.
    reach = np.maximum(reach, 0.1 * reach.max()) * REACH_MARGIN
    return Grid(centre, axes, reach / GRID_RADIUS)


def _plane_axes(delta: np.ndarray) -> np.ndarray:
    if delta.shape[0] < 3:
        return np.eye(3)[:2]
    _, _, vt = np.linalg.svd(delta - delta.mean(0))
    normal = vt[2]
    k = int(np.argmax(np.abs(normal)))
    if abs(normal[k]) > 1 - 1e-6:  # a world plane: keep its world axes (x,y / y,z / z,x)
        return np.eye(3)[[(k + 1) % 3, (k + 2) % 3]] if k != 2 else np.eye(3)[:2]
    return vt[:2]


# --------------------------------------------------------------------------- the map
def _solve_waves(
    solver: BatchSolver, grid: Grid, keys: np.ndarray, home: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuation outward from home: each wave is every untried point with a solved point
    within ``NEIGHBOUR`` spacings, started from its nearest; one batched solve per wave.
    Returns the configurations, which were solved and each point's parent (the index of the
    point its last solve started from; -1: from home)."""
    N = keys.shape[0]
    points = grid.points(keys)
    X = np.tile(home, (N, 1))
    ok = np.zeros(N, bool)
    tried = np.zeros(N, int)
    unit = 0.5 * keys  # positions in spacings
    dist = np.sqrt(((unit[:, None, :] - unit[None, :, :]) ** 2).sum(-1))
    start_from = np.full(N, -1)
    wave = np.array([int(np.argmin((keys**2).sum(1)))])
    while wave.size:
        starts = np.where(start_from[wave, None] >= 0, X[np.maximum(start_from[wave], 0)], home)
        Xw, _, okw = solver.solve(starts, points[wave], max_iter=WAVE_ITERATIONS)
        X[wave[okw]] = Xw[okw]
        ok[wave] = okw
        tried[wave] += 1
        # Next wave: untried points (or ones tried once, now with a nearer solved point).
        near = np.where(ok[None, :], dist, np.inf)
        nearest = np.argmin(near, 1)
        reach = near[np.arange(N), nearest] <= NEIGHBOUR
        fresh = reach & ~ok & (tried == 0)
        again = reach & ~ok & (tried == 1) & (nearest != start_from) & ~np.isin(np.arange(N), wave)
        wave = np.flatnonzero(fresh | again)
        start_from[wave] = nearest[wave]
    return X, ok, start_from


def _as_the_controller(
    kin: Kinematics, home: np.ndarray, targets, X, ok, solver, rng, anchors: "_Anchors"
) -> None:
    """Each point's verdict made the controller's (``Robot().move`` from home), in place:
    where closed-form legs answer, their solution in home's assembly mode (exact legs that
    do not answer: unreachable); a solution the continuation found elsewhere only where it
    is in home's assembly mode (it may have crossed a singular curve); and, where a point
    was reached by neither, a batched multi-start (the controller's restarts reach branches
    the continuation from home does not: an elbow flipped at a joint limit)."""
    pose_task = solver.orientation is not None
    if kin.ur_arm is not None:  # a closed-form arm: its solution nearest home, as ``inverse``
        _closed_form_arm(kin, home, targets, X, ok)
    settled = _closed_form_legs(kin, home, targets, X, ok, pose_task, rng)
    closed = bool(kin.closures) and kin.passive.size > 0
    if closed:
        _in_home_mode(kin, home, targets, X, ok, settled, rng, anchors)
    left = np.flatnonzero(~ok & ~settled)
    if left.size:
        _restarts(kin, home, targets, X, ok, solver, rng, left, closed)


def _closed_form_arm(kin: Kinematics, home, targets, X, ok) -> None:
    for i in np.flatnonzero(ok):
        x = kin.ur_arm.solve(targets[i], home)
        if x is not None:
            X[i] = x


def _closed_form_legs(kin: Kinematics, home, targets, X, ok, pose_task: bool, rng) -> np.ndarray:
    """Closed-form legs' answers (in place); the points whose verdict they settle."""
    legs = kin.legs
    settled = np.zeros(len(targets), bool)
    if not (legs is not None and (legs.posed or not pose_task)):
        return settled
    Xl, okl = kin.solve_targets(home, targets, rng, one_by_one=False)
    X[okl] = Xl[okl]
    if legs.exact and (pose_task or not legs.posed):  # the legs' answer is the whole one
        ok[:] = okl
        return np.ones(len(targets), bool)
    ok[okl] = True
    return okl


@dataclass(frozen=True)
class _Anchors:
    """Where each point of a batch was continued from: ``configurations`` (B, n) and
    ``parent`` (B,), the index in the same batch of the point it was continued from, or -1
    where that configuration is home itself."""

    configurations: np.ndarray
    parent: np.ndarray


def _in_home_mode(kin: Kinematics, home, targets, X, ok, settled, rng, anchors) -> None:
    """A continued solution counts where it is in home's assembly mode.  Continuation along
    the grid: a point whose neighbour (the one it was continued from) is in home's mode, and
    whose actuators, moved from the neighbour's in ``follow``'s steps, assemble into it again,
    is in that mode too (``_follows``: batched over all such points).  Every
    other point gets the controller's own verdict, ``solve_target`` from home."""
    todo = np.flatnonzero(ok & ~settled)
    follows = np.zeros(len(X), bool)
    if anchors is None:  # no continuation to follow: every point from home
        anchors = _Anchors(X, np.full(len(X), -1))
    else:
        follows[todo] = _follows(kin, anchors.configurations[todo], X[todo])
    for i in todo[np.argsort(_depths(anchors.parent)[todo], kind="stable")]:
        # (by depth: a parent is decided before the points continued from it)
        parent = anchors.parent[i]
        if follows[i] and (parent < 0 or (ok[parent] and follows[parent])):
            continue
        follows[i] = False
        _from_home(kin, home, targets, X, ok, settled, rng, i)


def _depths(parent: np.ndarray) -> np.ndarray:
    """How many continuations from a known configuration led to each point."""
    depth = np.zeros(len(parent), int)
    for _ in range(len(parent)):
        deeper = np.where(parent >= 0, depth[np.maximum(parent, 0)] + 1, 0)
        if np.array_equal(deeper, depth):
            break
        depth = deeper
    return depth


def _follows(kin: Kinematics, anchors: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Whether each row of ``X`` is what ``follow`` reaches from its anchor's configuration:
    the actuators moved to ``X``'s in at most ``FOLLOW_STEPS`` equal steps of at most
    ``FOLLOW_STEP`` of their ranges, the passive joints assembled after each (all rows in one
    batch per step); then it is in the anchor's assembly mode."""
    if len(X) == 0:
        return np.zeros(0, bool)
    act = kin.actuated
    span = np.where(np.isfinite(kin.hi - kin.lo), kin.hi - kin.lo, 1.0)[act]
    a0, a1 = anchors[:, act], X[:, act]
    steps = np.ceil(np.max(np.abs(a1 - a0) / (FOLLOW_STEP * span), axis=1, initial=0.0))
    steps = np.maximum(steps, 1).astype(int)
    ok = steps <= FOLLOW_STEPS
    Y = anchors.copy()
    solver = BatchSolver(kin, None, kin.passive)
    for k in range(1, int(steps[ok].max(initial=1)) + 1):
        rows = np.flatnonzero(ok & (k <= steps))
        Y[rows[:, None], act] = a0[rows] + (a1[rows] - a0[rows]) * (k / steps[rows])[:, None]
        Y[rows], _, done = solver.solve(Y[rows], None)
        ok[rows[~done]] = False
    return ok & _same_poses(kin, Y, X)


def _same_poses(kin: Kinematics, Y: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Whether rows of ``Y`` and ``X`` put the end effector in the same place (as
    ``same_task_pose``: the position, and the orientation for pose tasks)."""
    poses = kin.evaluate(np.concatenate([Y, X]), [kin.ee], jacobian=False)[0][kin.ee]
    there, here = poses[: len(X)], poses[len(X) :]
    same = np.max(np.abs(there[:, :3, 3] - here[:, :3, 3]), axis=1, initial=0.0) < SAME_POSE
    if kin.task_rows.size != 3:
        same &= np.abs(there[:, :3, :3] - here[:, :3, :3]).max((1, 2)) < SAME_POSE
    return same


def _from_home(kin: Kinematics, home, targets, X, ok, settled, rng, i: int) -> None:
    """The controller's verdict on point ``i`` (``Robot().move`` from home), in place."""
    x, err, found = kin.solve_target(home, targets[i], rng, restarts=0)
    if found:  # the controller's own solution (its working mode: ``alternatives``)
        X[i] = x
    else:
        ok[i] = err > 0.0 and kin.same_assembly(home, X[i], rng)  # 0: other mode
        settled[i] = err == 0.0


def _restarts(kin: Kinematics, home, targets, X, ok, solver, rng, left, closed: bool) -> None:
    pose_task = solver.orientation is not None
    starts = np.array([kin.random_configuration(rng, home) for _ in range(RESTARTS) for _ in left])
    points = (targets[:, :3, 3] if pose_task else targets)[np.tile(left, RESTARTS)]
    Xs, _, found = solver.solve(starts, points, max_iter=WAVE_ITERATIONS)
    for r in range(RESTARTS):
        for j, i in enumerate(left):
            row = r * left.size + j
            if found[row] and not ok[i] and (not closed or kin.same_assembly(home, Xs[row], rng)):
                X[i], ok[i] = Xs[row], True


def _refine(keys: np.ndarray, ok: np.ndarray, msv: np.ndarray, threshold: float):
    """Midpoints of lattice edges (two keys apart along one axis) with an endpoint below
    ``threshold``, or with one endpoint reached and the other not; each with the index of the
    endpoint to start its solve from (a reached one where there is one)."""
    index = {tuple(k): i for i, k in enumerate(keys)}
    d = keys.shape[1]
    new: dict[tuple, int] = {}
    for i, key in enumerate(keys):
        for axis in range(d):
            other = key.copy()
            other[axis] += 2  # each edge once: towards +axis
            j = index.get(tuple(other))
            if j is None:
                continue
            low = (ok[i] and msv[i] < threshold) or (ok[j] and msv[j] < threshold)
            if not (low or ok[i] != ok[j]):
                continue
            mid = tuple((key + other) // 2)
            if mid not in index and mid not in new:
                new[mid] = i if ok[i] else j
    if not new:
        return np.zeros((0, d), int), np.zeros(0, int)
    return np.array(list(new.keys()), dtype=int), np.array(list(new.values()), dtype=int)


class _Mapper:
    """Solving and measuring points of the map as the controller would (one generator of
    random numbers for the whole map, so the same source always maps the same way)."""

    def __init__(self, kin: Kinematics, home: np.ndarray, orientation: np.ndarray | None):
        self.kin, self.home, self.orientation = kin, home, orientation
        self.solver = BatchSolver(kin, orientation)
        self.rng = np.random.default_rng(0)

    def targets(self, points: np.ndarray) -> np.ndarray:
        if self.orientation is None:
            return np.array(list(points))
        out = np.repeat(np.eye(4)[None], len(points), axis=0)
        out[:, :3, :3], out[:, :3, 3] = self.orientation, points
        return out

    def verdict(self, points: np.ndarray, X: np.ndarray, ok: np.ndarray, anchors) -> np.ndarray:
        """The controller's verdict on solved ``X`` (in place; ``anchors``: where each was
        continued from, None: check each from home), and each point's distance to a
        singularity (NaN where unreached)."""
        kin = self.kin
        targets = self.targets(points)
        _as_the_controller(kin, self.home, targets, X, ok, self.solver, self.rng, anchors)
        msv = np.full(X.shape[0], np.nan)
        msv[ok] = kin.min_singular_values(X[ok])
        return msv


def singularity_map(analysis, levels: int = 1, configurations: list | None = None) -> dict:
    """The workspace grid of ``analysis`` solved and measured (see the module docstring):
    ``{"points", "msv", "threshold", "cells", "refined"}`` plus the grid's geometry.  A list
    given as ``configurations`` receives each point's configuration (None where unreached)."""
    kin = analysis.kinematics()
    home = np.asarray(analysis.home, dtype=float)
    orientation = kin.pose(home)[:3, :3] if analysis.mobility.task == "pose" else None
    grid = make_grid(kin, home, bool(analysis.mobility.planar))
    mapper = _Mapper(kin, home, orientation)
    keys = grid.initial_keys()
    X, ok, parent = _solve_waves(mapper.solver, grid, keys, home)
    anchors = _Anchors(np.where(parent[:, None] >= 0, X[np.maximum(parent, 0)], home), parent)
    msv = mapper.verdict(grid.points(keys), X, ok, anchors)
    cells = keys.shape[0]
    threshold = _threshold(msv[ok])
    spacing = grid.spacing.copy()
    keys, grid, X, ok, msv = _refine_levels(mapper, grid, levels, threshold, keys, X, ok, msv)
    if configurations is not None:
        configurations.extend(x if reached else None for x, reached in zip(X, ok))
    return {
        "points": [[float(v) for v in p] for p in grid.points(keys)],
        "msv": [float(s) if math.isfinite(s) else None for s in msv],
        "threshold": threshold,
        "cells": int(cells),
        "refined": int(keys.shape[0] - cells),
        **_geometry(grid, spacing),
        "task": analysis.mobility.task,
        "planar": bool(analysis.mobility.planar),
    }


def _geometry(grid: Grid, spacing: np.ndarray) -> dict:
    """The grid's centre, axes and (coarsest) spacing, as plain lists."""
    return {
        "centre": [float(v) for v in grid.centre],
        "axes": [[float(v) for v in a] for a in grid.axes],
        "spacing": [[float(v) for v in side] for side in spacing],
    }


def _refine_levels(mapper: _Mapper, grid: Grid, levels: int, threshold: float, keys, X, ok, msv):
    """``levels`` rounds of refinement (``_refine``): the keys, grid, configurations, reached
    flags and distances to a singularity with the refined points appended."""
    home = mapper.home
    for level in range(levels):
        if level:  # finer lattice: double the keys, halve the unit
            keys, grid = 2 * keys, Grid(grid.centre, grid.axes, grid.spacing / 2)
        mids, parents = _refine(keys, ok, msv, REFINE_FACTOR * threshold)
        if mids.size == 0:
            break
        starts = np.where(ok[parents, None], X[parents], home)
        Xm, _, okm = mapper.solver.solve(starts, grid.points(mids), max_iter=WAVE_ITERATIONS)
        # Refined points lie at singular curves and the workspace's edge, where a continued
        # solution may have changed working mode: the controller's verdict from home for them.
        msvm = mapper.verdict(grid.points(mids), Xm, okm, None)
        keys = np.concatenate([keys, mids])
        X, ok, msv = np.concatenate([X, Xm]), np.concatenate([ok, okm]), np.concatenate([msv, msvm])
    return keys, grid, X, ok, msv


def _threshold(reached: np.ndarray) -> float:
    """A tenth of the median distance to a singularity over the reached points."""
    threshold = float(THRESHOLD_FRACTION * np.median(reached)) if reached.size else 1e-3
    if not threshold > 0:
        threshold = 1e-3  # every reached point singular: fall back to an absolute value
    return threshold


@dataclass(frozen=True)
class WorkspaceMap:
    """The map (the report's ``singularity_map``), each point's configuration (None where
    unreached) and what the controller keeps of it."""

    map: dict
    configurations: list
    data: WorkspaceData


def map_workspace(analysis, levels: int = 1) -> WorkspaceMap:
    """The map of ``analysis``, with the threshold and a compact copy for the controller's
    ``MODEL`` (so that ``Robot.trajectory`` can look up singular regions)."""
    configurations: list = []
    smap = singularity_map(analysis, levels, configurations)
    compact = {
        "points": [[round(v, 6) for v in p] for p in smap["points"]],
        "msv": [None if s is None else float(f"{s:.4g}") for s in smap["msv"]],
        # The grid's geometry, so a path point can be measured in cells (the spacing differs
        # by axis and side): a near-singular map point within one cell of the path counts.
        "centre": smap["centre"],
        "axes": smap["axes"],
        "spacing": smap["spacing"],
    }
    return WorkspaceMap(smap, configurations, WorkspaceData(smap["threshold"], compact))
