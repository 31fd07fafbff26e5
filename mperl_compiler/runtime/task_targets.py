"""Targets solved in the end effector's task (issue 21, item 2; ``docs/design/task.md``).

* A point given to a robot whose task mixes position and turns (a 3-PRS or 3-RPS platform:
  z, roll, pitch) is solved in the task: the point's task coordinates (z), the task's turns
  kept where they are now (``solve_point_in_task``), the closures met.  The rows left out
  (the parasitic x, y) must then land on the point too; where they do not (a point off the
  axis needs a tilt), the search solves x, y, z as before.  In x, y, z the level platform is
  a degenerate solution (x, y are of second order in the tilt), found only to ~1e-5 of tilt.
* A point and a tool axis, ``robot.inverse(((x, y, z), (ax, ay, az)))``, puts a serial arm's
  end effector at the point with its z axis (the tool's approach, as a URDF tool frame has
  it) along the direction: five conditions, one fewer than a pose, the turn about the axis
  left to the arm -- what a five-joint arm can be asked for beyond a point.  Solved by the
  solvers' bounded Levenberg-Marquardt on those rows from the current configuration, then
  from random starts; the nearest of those found is returned.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import ArgumentError, Unreachable
from .lm import solve_least_squares
from .se3 import rotation_error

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
        miss = min(miss, err)
        if err > AXIS_TOLERANCE:
            continue
        best = _nearer(kin, x0, best, x)
        if attempt == 0 or kin._distance(x0, best) <= 0.5:
            break  # the descent from here, or one as near: no search for a nearer
    if best is None:
        raise _axis_unreachable(point, axis, miss)
    return best


def _nearer(kin, x0: np.ndarray, best: np.ndarray | None, x: np.ndarray) -> np.ndarray:
    """Whichever of ``best`` (None: none yet) and ``x`` lies nearer ``x0``."""
    return x if best is None or kin._distance(x0, x) < kin._distance(x0, best) else best


def _axis_unreachable(point, axis, miss: float) -> Unreachable:
    return Unreachable(
        f"the point ({point[0]:.4g}, {point[1]:.4g}, {point[2]:.4g}) with the tool's z axis"
        f" along ({axis[0]:.3g}, {axis[1]:.3g}, {axis[2]:.3g}) cannot be reached within the"
        f" joint limits (closest miss {miss:.3g})",
        miss,
    )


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


def solve_point_in_task(kin, x0: np.ndarray, point: np.ndarray, rng, same_mode: bool = True):
    """``solve_target``'s answer for ``point`` in a task of position rows and turns: the
    position rows at the point, the turns kept as in ``x0`` (rows of the rotation error from
    its orientation), every closure met, from ``x0``; ``(x, err, True)``, or None where the
    task is not such a mix, the answer misses the point in the rows left out, or (with
    ``same_mode``) lies in another assembly mode: then the search decides."""
    position, turns = _split(kin.task_rows)
    if not position or not turns:
        return None
    residual = _point_rows(kin, point, kin.pose(x0)[None, :3, :3], position, turns)
    x, err, ok = solve_least_squares(
        residual, x0, kin.steerable, kin.lo, kin.hi, kin.periodic, kin.tol
    )
    if not ok or float(np.abs(kin.pose(x)[:3, 3] - point).max()) > 10 * kin.tol:
        return None
    if same_mode and kin.closures and not kin.same_assembly(x0, x, rng):
        return None
    return x, err, True


def _split(rows) -> tuple[list[int], list[int]]:
    """The task's position rows (0-2) and its turns' rows (0-2 of the angular part)."""
    rows = [int(r) for r in rows]
    return [r for r in rows if r < 3], [r - 3 for r in rows if r >= 3]


def _point_rows(kin, point: np.ndarray, R0: np.ndarray, position: list, turns: list):
    """The residual of ``solve_point_in_task`` and its Jacobian, as a function of the
    configuration: the ``position`` rows' distance from the point, the ``turns`` rows of the
    rotation from ``R0`` (1, 3, 3), every closure's residual."""
    ee = kin.ee
    frames = sorted({c.a for c in kin.closures} | {c.b for c in kin.closures} | {ee})

    def residual(x: np.ndarray):
        poses, jacs = kin.evaluate(x[None, :], frames)
        T, J = poses[ee], jacs[ee]
        e, Je = rotation_error(T[:, :3, :3], R0, J[:, 3:])
        rs, Js = [T[0, position, 3] - point[position], e[0, turns]], [J[0, position], Je[0, turns]]
        for c in kin.closures:
            r, Jc = c.residual(poses, jacs)
            rs.append(r[0])
            Js.append(Jc[0])
        return np.concatenate(rs), np.concatenate(Js)

    return residual
