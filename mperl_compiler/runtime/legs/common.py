"""What the closed-form legs share: picking the solution nearest the current state
inside the limits, the sides of the legs' singularities, reach shells, and Newton's method
on a point from its distances to known points (trilateration), one problem or many.

The legs themselves: ``distance.py`` (Stewart platforms, cable robots, planar R-P-R legs),
``crank.py`` (a delta, a five-bar), ``point.py`` (slides meeting in one point)."""

from __future__ import annotations

import math

import numpy as np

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


def _aim(v: np.ndarray) -> np.ndarray:
    """Both (yaw, pitch) pairs with ``Rz(yaw)·Ry(pitch)·x̂`` along each ``v`` (N, 3): (2, N, 2)."""
    yaw = np.arctan2(v[:, 1], v[:, 0])
    pitch = np.arctan2(-v[:, 2], np.hypot(v[:, 0], v[:, 1]))
    return np.stack([np.stack([yaw, pitch], 1), np.stack([yaw + np.pi, np.pi - pitch], 1)])


def _beyond_reach(legs, p: np.ndarray, g) -> float:
    """How far point ``p`` is, at least, from every place the end effector's origin can be:
    a leg's end lies ``g`` from the origin (its platform point's distance; 0 for legs
    meeting in the point) and between its length limits from its base point, so the origin
    lies in a shell about that base point whatever the orientation.  0 where ``p`` is in
    every shell (which does not make it reachable)."""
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


_I1, _I2 = np.array([1, 2, 0]), np.array([2, 0, 1])  # row-wise a × b = a[I1]·b[I2] − a[I2]·b[I1]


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

        def attempt(factor, step=step, p=p):
            p_new = p + factor * step
            diff_new = p_new - base
            d_new = np.sqrt((diff_new * diff_new).sum(1))
            r_new = d_new - rod
            return (p_new, diff_new, d_new, r_new), float(r_new @ r_new)

        accepted = _backtrack(attempt, cost)
        if accepted is None:
            break
        (p, diff, d, r), cost = accepted
    return p, max(map(abs, r.tolist()))


def _backtrack(attempt, cost: float, halvings: int = 12):
    """The backtracking line search of the Newton solvers here: ``attempt(factor) ->
    (state, cost)`` of the step scaled by ``factor`` (1, then halved up to ``halvings``
    times) until the cost falls below ``cost``.  Returns that ``(state, cost)``, or None
    where no step reduced it (stuck)."""
    factor = 1.0
    for _halving in range(halvings):
        state, new_cost = attempt(factor)
        if new_cost < cost:
            return state, new_cost
        factor *= 0.5
    return None


def _solve_small(J: list, r: list):
    """``(s, det J)`` with ``J·s = -r`` for a square ``J`` (lists of rows); ``s`` None where
    ``J`` is singular.  A 3x3 by cross products in plain floats; larger ones by numpy (on
    a 6x6 its solver costs less than the arithmetic written out in Python)."""
    if len(r) == 3:
        (a, b, c), (r0, r1, r2) = J, r
        bc = (b[1] * c[2] - b[2] * c[1], b[2] * c[0] - b[0] * c[2], b[0] * c[1] - b[1] * c[0])
        ca = (c[1] * a[2] - c[2] * a[1], c[2] * a[0] - c[0] * a[2], c[0] * a[1] - c[1] * a[0])
        ab = (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
        det = a[0] * bc[0] + a[1] * bc[1] + a[2] * bc[2]
        if det == 0.0:
            return None, det
        return [-(r0 * bc[k] + r1 * ca[k] + r2 * ab[k]) / det for k in range(3)], det
    try:
        return np.linalg.solve(J, r).__neg__().tolist(), None
    except np.linalg.LinAlgError:
        return None, 0.0


def _det_small(J: list) -> float:
    """``det J`` of a square ``J`` (lists of rows): plain floats for a 3x3 (``_solve_small``),
    numpy for larger ones."""
    if len(J) == 3:
        return _solve_small(J, [0.0, 0.0, 0.0])[1]
    return float(np.linalg.det(J))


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
