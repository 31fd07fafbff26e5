"""The motor loads at many configurations at once (the workspace map's points): the batched
twin of ``runtime.statics.MotorLoads.loads``, for the compiler only.

``MotorLoads.gradients`` already takes a batch (the frames' tree, one pass for all points);
only the small null-space algebra is left per point here (the same calls as
``MotorLoads.loads``, so the same numbers).
"""

from __future__ import annotations

import numpy as np

from ..runtime.singularity import null_space


def gradients(statics, X: np.ndarray, payload: float) -> np.ndarray:
    """``MotorLoads.gradient`` at every row of ``X`` (B, n): ``∇V`` (B, n)."""
    return statics.gradients(X, payload)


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
