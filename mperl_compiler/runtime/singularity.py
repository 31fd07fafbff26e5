"""Velocities and the distance to a singularity: the actuator Jacobian of a closed
mechanism and ``min_singular_value``, for one configuration and for many at once (the
workspace's map), one definition.

The mechanism's motions are the null space of the constraint Jacobian; the task Jacobian's
least (``dof``-th) singular value measures boundary/inverse singularities, the passive
constraint Jacobian's least non-idle one direct singularities."""

from __future__ import annotations

import numpy as np


def null_space(A: np.ndarray, rcond: float = 1e-10) -> np.ndarray:
    """An orthonormal basis (columns) of ``A``'s null space, from its SVD; a singular value
    counts where it exceeds ``rcond`` times the largest or 1, whichever is more."""
    _, s, Vt = np.linalg.svd(A)
    rank = int(np.sum(s > rcond * max(float(s[0]), 1.0))) if s.size else 0
    return Vt[rank:].T


def _constraint_sigma(sigma, s: np.ndarray, columns: int, idle: int):
    """``sigma`` lowered to the passive constraint Jacobian's least non-idle singular value
    (``s``: its singular values, last axis; ``columns``: its passive columns): 0 where it
    has fewer rows than motions to lock."""
    k = columns - idle  # singular values that are not idle motions
    if 0 < k <= s.shape[-1]:
        return np.minimum(sigma, s[..., k - 1])
    if k > s.shape[-1]:
        return np.zeros_like(sigma)
    return sigma


class Velocities:
    """``Kinematics``' velocities and singularities (a mixin: it uses the frames, closures
    and variable sets of ``Kinematics``)."""

    # ---- velocities and singularities
    def split_jacobians(self, x: np.ndarray, angular: bool = True):
        """EE Jacobian columns (actuated, passive) and constraint Jacobian (actuated, passive);
        a passive ball joint's columns are for its angular velocity (``angular_rates``), or
        with ``angular`` False for its angles' rates."""
        poses, jacs = self.evaluate(x[None, :])
        if angular:
            jacs = self.angular_rates(jacs)
        E = jacs[self.ee][0]
        if self.closures:
            G = np.concatenate([c.residual(poses, jacs)[1][0] for c in self.closures])
        else:
            G = np.zeros((0, self.n))
        return E[:, self.actuated], E[:, self.passive], G[:, self.actuated], G[:, self.passive]

    def angular_rates(self, jacs: dict) -> dict:
        """The frames' Jacobians (B, 6, n) with the three columns of each passive ball joint
        (three turns about one point: ``Spherical``, a cable's ends) for its angular velocity
        about the world axes instead of its angles' rates.  The angles are a chart with a
        fold: at pitch ±π/2 the first and last turn share an axis and the columns lose a
        rank the joint does not lose.  Velocities, singular values and the distance to a
        singularity are the mechanism's, not the chart's, in these columns.

        A frame moved by the ball has columns ``[w_k × s; w_k]`` (axes ``w_k``, ``s`` from
        the ball's centre to the frame): ``s`` is fitted to them (two axes are never
        parallel), and the angular velocity's columns are ``[e_j × s; e_j]``."""
        balls = self.balls  # (m, 3)
        if balls.size == 0:
            return jacs
        out = {}
        for k, J in jacs.items():
            moved = np.flatnonzero(np.any(J[:, 3:, balls], axis=(0, 1, 3)))  # balls moving it
            if moved.size == 0:
                out[k] = J
                continue
            J, cols = J.copy(), balls[moved]
            W = np.moveaxis(J[:, 3:, cols], 2, 1)  # (B, m, 3, 3): each ball's axes, as columns
            top = np.moveaxis(J[:, :3, cols], 2, 1)
            # Least squares for s: Σ_k [w_k]×ᵀ[w_k]× = tr(WᵀW)·I − W·Wᵀ, and
            # Σ_k [w_k]×ᵀ·top_k = Σ_k top_k × w_k.
            normal = (W * W).sum((2, 3))[..., None, None] * np.eye(3) - W @ np.swapaxes(W, 2, 3)
            tx, ty, tz = top[:, :, 0], top[:, :, 1], top[:, :, 2]  # (B, m, 3): one per axis k
            wx, wy, wz = W[:, :, 0], W[:, :, 1], W[:, :, 2]
            rhs = np.stack(
                [
                    (ty * wz - tz * wy).sum(2),
                    (tz * wx - tx * wz).sum(2),
                    (tx * wy - ty * wx).sum(2),
                ],
                2,
            )
            s = np.linalg.solve(normal, rhs[..., None])[..., 0]  # (B, m, 3)
            sx, sy, sz = s[..., 0], s[..., 1], s[..., 2]
            zero = np.zeros_like(sx)
            # e_j × s for j = x, y, z, as columns: −[s]×
            skew = np.stack(
                [
                    np.stack([zero, -sz, sy], 2),
                    np.stack([sz, zero, -sx], 2),
                    np.stack([-sy, sx, zero], 2),
                ],
                2,
            )  # (B, m, 3, 3)
            J[:, :3, cols] = -np.moveaxis(skew, 1, 2)
            J[:, 3:, cols] = np.eye(3)[None, :, None, :]
            out[k] = J
        return out

    def actuator_jacobian(self, x: np.ndarray) -> np.ndarray:
        """Actuator rates → EE twist, the passive rates eliminated through the constraints.

        The mechanism's motions are the null space ``N`` of the constraint Jacobian (rates of
        every variable, ``q̇ = N·z``).  The motion is the one whose actuator rates ``N_a·z``
        come nearest those given (least squares: exact where the actuators fix the motion,
        the best fit where more motors than freedoms are given rates that do not fit), and
        of those the least (what the actuators leave free, such as a leg's idle spin or a
        passive tip joint, does not move: as ``forward`` keeps it).

        The task's rows come from the mechanism's motions with ball joints' angular velocity
        (``angular_rates``: right where a ball's angles fold, too); rows outside the task (a
        point robot's turn, which the actuators leave free) as ``forward`` turns it, whose
        steps are least changes of the angles."""
        V = self.velocity_map(*self.split_jacobians(x))
        if self.balls.size and self.task_rows.size < 6:
            free = np.setdiff1d(np.arange(6), self.task_rows)
            V[free] = self.velocity_map(*self.split_jacobians(x, angular=False))[free]
        return V

    def velocity_map(self, Ea, Ep, Ga, Gp) -> np.ndarray:
        """``actuator_jacobian`` from ``split_jacobians``' four blocks."""
        if Gp.shape[0] == 0 or Gp.shape[1] == 0:
            return Ea
        E = np.hstack([Ea, Ep])
        N = null_space(np.hstack([Ga, Gp]))
        Na = N[: len(self.actuated)]
        return E @ N @ np.linalg.pinv(Na, rcond=1e-10)

    def min_singular_value(self, x: np.ndarray) -> float:
        """Distance to a singularity (0 at one): the smaller of the task Jacobian's least
        singular value (the end effector loses a direction: boundary/inverse singularity)
        and the constraint Jacobian's least non-idle singular value over the passive
        parameters (the locked mechanism gains a motion: direct singularity)."""
        return self.singular_distance(*self.split_jacobians(x))

    def singular_distance(self, Ea, Ep, Ga, Gp) -> float:
        """``min_singular_value`` from ``split_jacobians``' four blocks."""
        J = self.velocity_map(Ea, Ep, Ga, Gp)[np.ix_(self.task_rows, self.task_actuators)]
        s = np.linalg.svd(J, compute_uv=False) if J.size else np.zeros(0)
        # The end effector moves in ``dof`` directions: the dof-th singular value is its
        # distance to a singularity; the rest are 0 by construction (a planar platform's
        # rows out of its plane, the fourth of four cables pulling three freedoms).
        k = s.size if self.dof is None else min(int(self.dof), s.size)
        sigma = float(s[k - 1]) if k > 0 else 0.0
        if Gp.size:
            s = np.linalg.svd(Gp, compute_uv=False)
            sigma = float(_constraint_sigma(sigma, s, Gp.shape[1], self.idle))
        return sigma

    # inline: strip-begin (the compiler's workspace map)
    def min_singular_values(self, X: np.ndarray) -> np.ndarray:
        """``min_singular_value`` of every row of ``X`` at once (the same definition: the
        task Jacobian's least singular value, and the passive constraint Jacobian's least
        non-idle one)."""
        B = X.shape[0]
        if B == 0:
            return np.zeros(0)
        poses, jacs = self.evaluate(X)
        jacs = self.angular_rates(jacs)
        E = jacs[self.ee]
        if self.closures:
            G = np.concatenate([c.residual(poses, jacs)[1] for c in self.closures], 1)
        else:
            G = np.zeros((B, 0, self.n))
        act, pas = self.actuated, self.passive
        Ea, Ep, Ga, Gp = E[:, :, act], E[:, :, pas], G[:, :, act], G[:, :, pas]
        if self.redundant:  # the least-squares velocity map (``actuator_jacobian``): point by point
            return np.array([self.singular_distance(Ea[b], Ep[b], Ga[b], Gp[b]) for b in range(B)])
        closed = bool(Gp.shape[1] and Gp.shape[2])
        if closed:
            s = np.linalg.svd(Gp, compute_uv=False)
            # Gp⁺·Ga by regularised normal equations, not np.linalg.pinv: a stacked SVD with
            # singular vectors runs ~100x slower than this under a threaded OpenBLAS on a busy
            # machine.  The damping (1e-12 of the largest σ²) changes directions with
            # σ > 1e-3·σmax by < 1e-6; idle directions (σ = 0) move neither the actuators nor
            # the task, so what the damping leaves there does not reach ``J``.
            GpT = np.swapaxes(Gp, 1, 2)
            damping = 1e-12 * s[:, 0] ** 2 + 1e-300
            H = GpT @ Gp + np.eye(Gp.shape[2]) * damping[:, None, None]
            J = Ea - Ep @ np.linalg.solve(H, GpT @ Ga)
        else:
            J = Ea
        J = J[:, self.task_rows][:, :, self.task_actuators]
        sigma = np.linalg.svd(J, compute_uv=False).min(1) if J[0].size else np.zeros(B)
        if closed:
            sigma = _constraint_sigma(sigma, s, Gp.shape[2], self.idle)
        return sigma

    # inline: strip-end
