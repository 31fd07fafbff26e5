"""A point and a tool axis as a target (issue 21, item 2): what a five-joint arm can be
asked for beyond a point.  ``robot.inverse(((x, y, z), (ax, ay, az)))`` puts the end
effector's origin at the point and its z axis (the tool's approach, as a URDF tool frame has
it) along the direction: five conditions, one fewer than a pose, the turn about the axis left
to the arm.  Solved by damped least squares on those rows from the current configuration,
then from a few random starts; the solution nearest the current configuration of those
found is returned (``docs/design/task.md``)."""

from __future__ import annotations

import math

import numpy as np

from .errors import ArgumentError, Unreachable
from .lm import solve_least_squares

AXIS_STARTS = 20  # random starts after the current configuration
AXIS_ITERATIONS = 60  # damped steps per start
AXIS_TOLERANCE = 1e-10  # largest residual entry (metres; the unit axis' components)


def axis_target(target) -> tuple[np.ndarray, np.ndarray] | None:
    """``(point, unit axis)`` of a target written ``((x, y, z), (ax, ay, az))``, or None for
    any other target (a point, a 4x4); ``ArgumentError`` for a bad axis."""
    if not isinstance(target, (tuple, list)) or len(target) != 2:
        return None
    try:
        point = np.array(target[0], dtype=float)
        axis = np.array(target[1], dtype=float)
    except (TypeError, ValueError):
        return None
    if point.shape != (3,) or axis.shape != (3,):
        return None
    norm = float(np.linalg.norm(axis))
    if not (math.isfinite(float(point.sum())) and math.isfinite(norm)):
        raise ArgumentError("a target must be finite")
    if norm < 1e-9:
        raise ArgumentError("a tool axis is a direction: (0, 0, 0) is none")
    return point, axis / norm


def solve_axis_target(kin, x0: np.ndarray, point, axis, rng) -> np.ndarray:
    """The configuration nearest ``x0`` (of those found) putting the end effector at
    ``point`` with its z axis along ``axis``; ``Unreachable`` where no start gets there."""
    if kin.closures:
        raise ArgumentError(
            "a point and a tool axis is a target of a serial arm; give this robot a point or a 4x4"
        )
    best, miss = None, math.inf
    for attempt in range(AXIS_STARTS + 1):
        start = x0 if attempt == 0 else kin.random_configuration(rng, x0)
        x, err = _descend(kin, start.copy(), point, axis)
        if err <= AXIS_TOLERANCE:
            if best is None or kin._distance(x0, x) < kin._distance(x0, best):
                best = x
            if attempt == 0 or kin._distance(x0, best) <= 0.5:
                break  # the descent from here, or one as near: no search for a nearer
        miss = min(miss, err)
    if best is None:
        raise Unreachable(
            f"the point ({point[0]:.4g}, {point[1]:.4g}, {point[2]:.4g}) with the tool's z axis"
            f" along ({axis[0]:.3g}, {axis[1]:.3g}, {axis[2]:.3g}) cannot be reached within the"
            f" joint limits (closest miss {miss:.3g})",
            miss,
        )
    return best


def _descend(kin, x: np.ndarray, point: np.ndarray, axis: np.ndarray):
    """The bounded Levenberg-Marquardt of the solvers (``lm.py``) on the rows (origin -
    point, z axis - axis) over the steerable variables; the configuration and its largest
    residual entry."""
    frame = kin.frames[kin.ee]

    def rows(y: np.ndarray):
        # d(origin) = v, and the z axis turns with the angular velocity w: dz = w x z
        T, J = frame.evaluate(y[None, :], True)
        T, J = T[0], J[0]
        z = T[:3, 2]
        skew = np.array([[0.0, -z[2], z[1]], [z[2], 0.0, -z[0]], [-z[1], z[0], 0.0]])
        return np.concatenate([T[:3, 3] - point, z - axis]), np.vstack([J[:3], -skew @ J[3:]])

    x, err, _ = solve_least_squares(
        rows, x, kin.steerable, kin.lo, kin.hi, kin.periodic, AXIS_TOLERANCE, AXIS_ITERATIONS
    )
    return x, err
