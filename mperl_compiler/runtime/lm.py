"""Bounded Levenberg–Marquardt: the one least-squares solver of the runtime, for one
problem (``solve_least_squares``) and for many at once (``solve_least_squares_many``, each
row its own problem: the workspace's grids).

Both hold the iterate inside the box: a variable at a bound whose descent direction points
outward is held there for the step, periodic angles wrap instead of stopping."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

MAX_STEP = 2.0  # largest change of one variable in one solver step (rad or m)


class Solution(NamedTuple):
    """A solver's answer: the configuration, its largest residual, and whether that is within
    the tolerance asked."""

    x: np.ndarray
    err: float
    ok: bool


# --------------------------------------------------------------------------- solver
def solve_least_squares(
    fun,
    x0: np.ndarray,
    unknowns: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    periodic: np.ndarray,
    tol: float = 1e-10,
    max_iter: int = 60,
):
    """Bounded Levenberg–Marquardt on ``fun(x) -> (r, J)`` over the ``unknowns`` of ``x``.

    Steps are bounded, not clamped after the fact: a variable at a bound whose descent
    direction points outward is held there and the step is re-solved for the others.
    Periodic angles (range ≥ 2π) wrap instead.  Returns ``(x, max |r|, converged)``.
    """
    x = x0.copy()
    idx = np.asarray(unknowns, dtype=int)
    lo_u, hi_u, per_u = lo[idx], hi[idx], periodic[idx]
    r, J = fun(x)
    J = J[:, idx]
    cost = float(r @ r)
    lam = 1e-6
    for _ in range(max_iter):
        err = float(np.max(np.abs(r))) if r.size else 0.0
        if err < tol:
            return Solution(x, err, True)
        g = J.T @ r
        xu = x[idx]
        # A variable at a bound whose descent direction points outward is held there.
        free = per_u | ~(((xu <= lo_u) & (g > 0)) | ((xu >= hi_u) & (g < 0)))
        A = J[:, free]
        H = A.T @ A
        d = np.diag(H).copy()
        rhs = A.T @ r
        accepted = False
        for _attempt in range(10):
            H[np.diag_indices(d.size)] = d + lam * (1.0 + d)
            try:
                step = np.linalg.solve(H, -rhs)
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            biggest = float(np.max(np.abs(step))) if step.size else 0.0
            if biggest > MAX_STEP:  # a trust region: linearisations do not hold further
                step = step * (MAX_STEP / biggest)
            new = xu.copy()
            new[free] += step
            # The step ends at the bounds: the iterate never leaves the box.
            # (a full turn, not the whole range: a range of two turns has a period of one)
            new = np.where(per_u, lo_u + np.mod(new - lo_u, 2 * math.pi), np.clip(new, lo_u, hi_u))
            trial = x.copy()
            trial[idx] = new
            r_new, J_new = fun(trial)
            cost_new = float(r_new @ r_new)
            if cost_new < cost:
                x, r, J, cost = trial, r_new, J_new[:, idx], cost_new
                lam = max(lam / 5.0, 1e-12)
                accepted = True
                break
            lam *= 6.0
            if lam > 1e8:
                break
        if not accepted:
            break
    err = float(np.max(np.abs(r))) if r.size else 0.0
    return x, err, err < tol


# inline: strip-begin (the compiler's workspace grids; a controller solves one at a time)
def solve_least_squares_many(
    fun,
    X0: np.ndarray,
    unknowns: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    periodic: np.ndarray,
    tol: float,
    max_iter: int = 40,
    damping: float = 1e-4,
) -> Solution:
    """``solve_least_squares`` for many problems at once: ``fun(X, rows) -> (r, J)`` gives the
    residuals ``(b, m)`` and Jacobians ``(b, m, len(unknowns))`` (columns of the unknowns
    only) of the configurations ``X`` ``(b, n)``, which are the problems ``rows`` of the
    batch.  Every unconverged row takes its damped step together; a row whose step does not
    lower its cost damps more, and stops where converged or where the damping would exceed
    1e8.  (A periodic variable wraps by its own range here.)  Returns
    ``(X, max |r| per row, converged per row)``."""
    X = X0.copy()
    B = X.shape[0]
    if B == 0:
        return Solution(X, np.zeros(0), np.zeros(0, bool))
    idx = np.asarray(unknowns, dtype=int)
    lo, hi, periodic = lo[idx], hi[idx], periodic[idx]
    width = np.where(periodic, hi - lo, 1.0)
    r, J = fun(X, np.arange(B))
    cost = np.einsum("bm,bm->b", r, r)
    err = np.abs(r).max(1) if r.shape[1] else np.zeros(B)
    lam = np.full(B, damping)
    active = err >= tol
    eye = np.eye(idx.size)
    for _ in range(max_iter):
        a = np.flatnonzero(active)
        if a.size == 0:
            break
        xa, ra, Ja = X[a][:, idx], r[a], J[a]
        g = (ra[:, None, :] @ Ja)[:, 0]
        held = ~periodic & (((xa <= lo) & (g > 0)) | ((xa >= hi) & (g < 0)))
        Jf = Ja * ~held[:, None, :]
        JfT = np.swapaxes(Jf, 1, 2)
        H = JfT @ Jf
        diag = np.diagonal(H, axis1=1, axis2=2)
        H = H + eye * (lam[a, None] * (1.0 + diag) + held)[:, None, :]
        step = -np.linalg.solve(H, JfT @ ra[..., None])[..., 0]
        new = xa + step
        new = np.where(periodic, lo + np.mod(new - lo, width), np.clip(new, lo, hi))
        trial = X[a].copy()
        trial[:, idx] = new
        r_new, J_new = fun(trial, a)
        cost_new = np.einsum("bm,bm->b", r_new, r_new)
        better = cost_new < cost[a]
        b = a[better]
        X[b], r[b], J[b], cost[b] = trial[better], r_new[better], J_new[better], cost_new[better]
        lam[b] = np.maximum(lam[b] / 5.0, 1e-12)
        lam[a[~better]] *= 6.0
        err[b] = np.abs(r_new[better]).max(1)
        # Converged, or stalled (the damping would have to exceed 1e8): stop that row.
        active[a] = (err[a] >= tol) & (lam[a] <= 1e8)
    return Solution(X, err, err < tol)


# inline: strip-end
