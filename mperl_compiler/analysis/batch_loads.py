"""The motor loads at many configurations at once (the workspace map's points): the batched
twin of ``runtime.statics.MotorLoads.loads``, for the compiler only.

``MotorLoads`` is inlined into every generated controller, so it stays as it is (one
configuration at a time); here its expensive part — every part's frame, pose and Jacobian —
is evaluated for the whole batch in one call per frame instead of one call per frame and
point, and only the small null-space algebra is left per point (the same calls as
``MotorLoads.loads``, so the same numbers).
"""

from __future__ import annotations

import numpy as np

from ..runtime.singularity import null_space


def _skews(v: np.ndarray) -> np.ndarray:
    """``[v]×`` of each row of ``v`` (B, 3): (B, 3, 3)."""
    zero = np.zeros(len(v))
    x, y, z = v[:, 0], v[:, 1], v[:, 2]
    return np.stack(
        [np.stack([zero, -z, y], 1), np.stack([z, zero, -x], 1), np.stack([-y, x, zero], 1)], 1
    )


def gradients(statics, X: np.ndarray, payload: float) -> np.ndarray:
    """``MotorLoads.gradient`` at every row of ``X`` (B, n): ``∇V`` (B, n)."""
    kin = statics.kin
    poses, jacs = {}, {}
    for k, frame in enumerate(statics.frames):
        poses[k], jacs[k] = frame.evaluate(X)
    jacs[-1] = kin.frames[kin.ee].evaluate(X)[1]
    jacs = kin.angular_rates(jacs)
    grad = np.zeros((X.shape[0], kin.n))
    for k, px, py, pz, mass in statics.masses:
        T, J = poses[int(k)], jacs[int(k)]
        arm = T[:, :3, :3] @ np.array([px, py, pz])  # from the frame's origin, world axes
        Jp = J[:, :3] - _skews(arm) @ J[:, 3:]  # a point's velocity: v + ω × r
        grad -= mass * (statics.gravity @ Jp)
    if payload:
        grad -= payload * (statics.gravity @ jacs[-1][:, :3])
    return grad


def _motions(kin, X: np.ndarray) -> list[np.ndarray]:
    """The null space ``N`` of the closures' Jacobian at each row (its rank may differ)."""
    if not kin.closures:
        return [np.eye(kin.solvable.size)] * X.shape[0]
    poses, jacs = kin.evaluate(X)
    jacs = kin.angular_rates(jacs)
    G = np.concatenate([c.residual(poses, jacs)[1] for c in kin.closures], axis=1)
    return [null_space(g[:, kin.solvable]) for g in G]


def loads_many(statics, X: np.ndarray) -> np.ndarray:
    """``MotorLoads.loads(x)`` (default payload) for every row of ``X`` (B, n): (B, actuators)."""
    kin = statics.kin
    if X.shape[0] == 0:
        return np.zeros((0, kin.actuated.size))
    grad = gradients(statics, X, statics.payload)
    where = {int(v): i for i, v in enumerate(kin.solvable)}
    rows = [where[int(a)] for a in kin.actuated]
    out = []
    for g, N in zip(grad, _motions(kin, X)):
        # N_aᵀ τ = Nᵀ ∇V, least squares (the least τ where more motors than motions).
        tau = np.linalg.pinv(N[rows].T, rcond=1e-10) @ (N.T @ g[kin.solvable])
        out.append(statics.factor * tau)
    return np.array(out)
