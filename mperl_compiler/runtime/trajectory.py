"""Trajectories: the actuator values along straight lines between waypoints (``Robot.
trajectory``), continued step by step on one branch of the inverse kinematics.

Each configuration is solved from the one before.  A step whose actuator change is out of
proportion to its length (a jump to another branch) is bisected until it is not, and
refused with ``SingularityError`` if it stays a jump; ``SingularityError`` also where the
distance to a singularity (``min_singular_value``) drops below the compiled threshold.
Where the stored singularity map has a near-singular point close to the line, the step is
checked at finer sub-steps (``SingularityMap``); the live value decides.  ``Unreachable``
where the line leaves the workspace, saying where (``PathFollower.edge``)."""

from __future__ import annotations

import math
import operator
from collections.abc import Iterable

import numpy as np

from .errors import ArgumentError, SingularityError, Unreachable, shown
from .se3 import axis_angle_matrix, rotvec

MAX_DEPTH = 6  # bisections of one step: 64 times finer before a jump is refused
GROWTH = 4.0  # how much the joint rate may grow from one step to the next
MAP_SUBSTEPS = 4  # live checks per step near a singular region of the map


def trajectory_arguments(waypoints, steps, max_steps: int, max_path: int, target_array):
    """The waypoints as target arrays (``target_array`` of each) and ``steps`` as an int,
    checked: ``ArgumentError`` for anything but two or more targets of one kind and a whole
    ``steps`` of at least 2 within the caps."""
    points = _waypoints(waypoints, max_path, target_array)
    count = _steps(steps)
    if count > max_steps or (count - 1) * (len(points) - 1) + 1 > max_path:
        raise ArgumentError(
            f"steps={count} over {len(points) - 1} segments is too long a path: at most"
            f" {max_steps} steps per segment and {max_path} configurations in"
            " all (split the motion into several trajectories)"
        )
    return points, count


def _waypoints(waypoints, max_path: int, target_array) -> list[np.ndarray]:
    """Two or more targets of one kind (at most ``max_path``), as target arrays."""
    if isinstance(waypoints, (str, bytes)) or not isinstance(waypoints, Iterable):
        raise ArgumentError(f"waypoints are a sequence of targets, not {shown(waypoints)}")
    points = []
    for w in waypoints:
        points.append(target_array(w))
        if len(points) > max_path:
            raise ArgumentError(f"a trajectory has at most {max_path} waypoints")
    if len(points) < 2:
        raise ArgumentError("a trajectory needs at least two waypoints")
    if len({p.shape for p in points}) > 1:
        raise ArgumentError(
            "the waypoints of a trajectory are all points (x, y, z) or all 4x4 poses, not a mix"
        )
    return points


def _steps(steps) -> int:
    """``steps`` as an int: a whole number (of any integer type, not a bool), at least 2."""
    try:
        count = operator.index(steps)
    except TypeError:
        count = None
    if isinstance(steps, bool) or count is None or count < 2:
        raise ArgumentError(
            f"steps is a whole number, at least 2 (both ends of each segment), not {steps!r}"
        )
    return count


def interpolate(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    """The target ``s`` of the way from ``a`` to ``b``: a point on the line; a pose with its
    origin on the line and its rotation along the geodesic."""
    if a.shape == (3,):
        return (1 - s) * a + s * b
    out = np.eye(4)
    out[:3, 3] = (1 - s) * a[:3, 3] + s * b[:3, 3]
    relative = rotvec((a[:3, :3].T @ b[:3, :3])[None])[0]
    out[:3, :3] = a[:3, :3] @ axis_angle_matrix(relative * s)
    return out


def position(t: np.ndarray) -> np.ndarray:
    """A target's point (a 4x4's origin)."""
    return t if t.shape == (3,) else t[:3, 3]


def describe(t: np.ndarray) -> str:
    """A target's point, for messages."""
    p = position(t)
    return f"({p[0]:.4g}, {p[1]:.4g}, {p[2]:.4g})"


def travel(ta: np.ndarray, tb: np.ndarray) -> float:
    """Metres from ``ta`` to ``tb``, plus radians of turn for poses."""
    d = float(np.linalg.norm(position(tb) - position(ta)))
    if ta.shape == (4, 4):
        d += float(np.linalg.norm(rotvec((tb[:3, :3] @ ta[:3, :3].T)[None])[0]))
    return d


class SingularityMap:
    """The compiled singularity map's near-singular points (``MODEL["singularity_map"]``:
    below ``threshold``), in grid cells from the map's centre (the spacing differs by axis
    and by side of the centre)."""

    def __init__(self, smap: dict, threshold: float):
        self.empty = not smap
        if self.empty:
            return
        self.centre = np.asarray(smap["centre"], dtype=float)
        self.axes = np.asarray(smap["axes"], dtype=float)
        self.spacing = np.asarray(smap["spacing"], dtype=float)  # (side, axis)
        near = [p for p, s in zip(smap["points"], smap["msv"]) if s is not None and s < threshold]
        self.flagged = self.cells(np.array(near, dtype=float).reshape(-1, 3))
        self.empty = self.flagged.shape[0] == 0

    def cells(self, p: np.ndarray) -> np.ndarray:
        """Positions ``p`` in grid cells from the map's centre."""
        u = (p - self.centre) @ self.axes.T
        return u / np.where(u < 0, self.spacing[0], self.spacing[1])

    def near(self, ta: np.ndarray, tb: np.ndarray) -> bool:
        """Whether a near-singular point lies within one grid cell of the line ``ta``-``tb``."""
        if self.empty:
            return False
        a, b = self.cells(position(ta)), self.cells(position(tb))
        ab = b - a
        s = np.clip((self.flagged - a) @ ab / max(float(ab @ ab), 1e-300), 0.0, 1.0)
        gap = np.linalg.norm(self.flagged - (a + s[:, None] * ab), axis=1)
        return bool(np.any(gap <= 1.0))


class PathFollower:
    """One trajectory of one robot: ``follow`` continues the inverse kinematics along the
    lines between the waypoints."""

    def __init__(self, robot):
        self.robot = robot
        self.kin = kin = robot.kinematics
        act = kin.actuated
        # The short way only across the ends of a range of one turn (3π is not π).
        span = (kin.hi - kin.lo)[act]
        self.period = np.where(kin.periodic[act] & (span <= 2 * math.pi + 1e-9), 2 * math.pi, 0.0)
        self.threshold = float(robot.MODEL.get("singularity_threshold", 1e-3))
        self.map = SingularityMap(robot.MODEL.get("singularity_map") or {}, self.threshold)
        self.blocked: list[str] = []  # joints at a limit where the last local solve failed
        self.configurations: list[np.ndarray] = []  # every variable at each path point

    def follow(self, points: list[np.ndarray], steps: int) -> list[dict[str, float]]:
        """``steps`` configurations per segment between the waypoints ``points``, both ends
        included, as actuator dicts."""
        kin, names = self.kin, self.robot.actuators
        x = self.robot._solve(points[0])  # the start is reached from wherever the robot is
        self.live_check(x, points[0])
        path: list[dict[str, float]] = []
        for a, b in zip(points, points[1:]):
            path.append({n: float(x[kin.index[n]]) for n in names})
            self.configurations.append(x.copy())
            rate = None  # a corner may change the joint rates at once
            previous = a
            for k in range(1, steps):
                target = interpolate(a, b, k / (steps - 1))
                pieces = MAP_SUBSTEPS if self.map.near(previous, target) else 1
                for j in range(1, pieces + 1):
                    start = interpolate(previous, target, (j - 1) / pieces)
                    sub = interpolate(previous, target, j / pieces)
                    x, rate = self.advance(x, start, sub, rate, 0)
                previous = target
                path.append({n: float(x[kin.index[n]]) for n in names})
                self.configurations.append(x.copy())
        return path

    def joint_step(self, x0: np.ndarray, x1: np.ndarray) -> float:
        """The actuators' change from ``x0`` to ``x1`` (norm; the short way round a turn)."""
        act, period = self.kin.actuated, self.period
        d = x1[act] - x0[act]
        d = np.where(
            period > 0, (d + 0.5 * period) % np.where(period > 0, period, 1.0) - 0.5 * period, d
        )
        return float(np.linalg.norm(d))

    def live_check(self, x: np.ndarray, t: np.ndarray) -> None:
        """``SingularityError`` where ``x`` (at target ``t``) is nearer a singularity than the
        threshold."""
        sigma = self.kin.min_singular_value(x)
        if sigma < self.threshold:
            raise SingularityError(
                f"the path passes a singularity near {describe(t)}: distance to it"
                f" (minimum singular value) {sigma:.3g} < threshold {self.threshold:.3g}"
            )

    def edge(self, x: np.ndarray, ta: np.ndarray, tb: np.ndarray) -> np.ndarray:
        """Where the line from ``ta`` (reached, at ``x``) to ``tb`` (not) leaves the
        workspace, to 1/1024 of the step: continued solves, bisected."""
        lo, hi = 0.0, 1.0
        for _ in range(10):
            mid = 0.5 * (lo + hi)
            t = interpolate(ta, tb, mid)
            xm, _, ok = self.kin.solve_target(x, t, self.robot._rng, restarts=0)
            lo, hi, x = (mid, hi, xm) if ok else (lo, mid, x)
        return interpolate(ta, tb, lo)

    def solve_near(self, x: np.ndarray, t: np.ndarray, ta: np.ndarray) -> np.ndarray | None:
        """The solution continued from ``x`` (at ``ta``); None when ``t`` is reachable only
        from elsewhere (another branch); ``Unreachable`` when it is not reachable at all
        (naming where the line from ``ta`` leaves the workspace)."""
        kin = self.kin
        x1, _, ok = kin.solve_target(x, t, self.robot._rng, restarts=0)
        if ok:
            return x1
        self.blocked[:] = self._at_limits(x1, 1e-9)
        try:
            self.robot._solve(t, start=x)
        except Unreachable as e:
            raise Unreachable(
                f"the path leaves the workspace near {describe(self.edge(x, ta, t))}, before"
                f" {describe(t)}: {e}",
                e.residual,
            ) from e
        return None

    def _at_limits(self, x: np.ndarray, margin: float) -> list[str]:
        """The bounded solvable joints of ``x`` within ``margin`` of a limit."""
        kin = self.kin
        bounded = ~kin.periodic[kin.solvable]
        xs, lo, hi = x[kin.solvable], kin.lo[kin.solvable], kin.hi[kin.solvable]
        near = bounded & ((xs <= lo + margin) | (xs >= hi - margin))
        return [kin.names[i] for i in kin.solvable[near]]

    def smooth(self, x, x1, ta, tb, rate, h) -> bool:
        """Whether the step ``x`` → ``x1`` (``ta`` → ``tb``, ``h`` long) stays on one branch:
        its joint change within ``GROWTH`` of the last rate; without a rate yet (a segment's
        first step), each half about half of the whole (across a jump one half carries all
        of it), the midpoint checked for singularity too."""
        d = self.joint_step(x, x1)
        if rate is not None:
            return d <= GROWTH * rate * h + 1e-9
        mid = interpolate(ta, tb, 0.5)
        xm = self.solve_near(x, mid, ta)
        if xm is None or max(self.joint_step(x, xm), self.joint_step(xm, x1)) > 0.75 * d + 1e-9:
            return False
        self.live_check(xm, mid)
        return True

    def advance(self, x, ta, tb, rate, depth):
        """Configuration at ``tb`` continued from ``x`` at ``ta``, and the joint rate
        (joint change per unit of travel); the step bisected where it is not smooth."""
        h = travel(ta, tb)
        x1 = self.solve_near(x, tb, ta)
        if x1 is not None and self.smooth(x, x1, ta, tb, rate, h):
            self.live_check(x1, tb)
            return x1, (self.joint_step(x, x1) / h if h > 0 else rate)
        if depth >= MAX_DEPTH:
            self.refuse(x, x1, tb, rate, h)
        mid = interpolate(ta, tb, 0.5)
        xm, rate = self.advance(x, ta, mid, rate, depth + 1)
        return self.advance(xm, mid, tb, rate, depth + 1)

    def refuse(self, x, x1, tb, rate, h) -> None:
        """A step still a jump after ``MAX_DEPTH`` bisections: ``Unreachable`` where a joint
        is at its limit (the solver took the other branch, within limits, instead of
        stopping there), else ``SingularityError``."""
        if x1 is not None:
            self.blocked[:] = self._at_limits(x, max(1e-6, GROWTH * (rate or 0.0) * h))
        if self.blocked:
            limit = "reaches its limit" if len(self.blocked) == 1 else "reach their limits"
            raise Unreachable(
                f"the path leaves the workspace at {describe(tb)}: {', '.join(self.blocked)}"
                f" {limit}; beyond, the line is reachable only on another branch of the"
                " inverse kinematics, which the robot cannot switch to on the way"
            )
        raise SingularityError(
            f"the path cannot be followed continuously near {describe(tb)}: the"
            " joints would jump to another branch of the inverse kinematics (a"
            " singularity lies on or beside the line)"
        )
