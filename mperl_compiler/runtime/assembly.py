"""Forward kinematics of a closed mechanism: the passive parameters from the actuators.

``assemble`` solves the closures with the actuators fixed; ``follow`` moves the actuators in
small steps with the passive joints following, as the real mechanism does, so that the
assembly mode is the one the robot actually ends up in; ``same_assembly`` asks whether a
solution of inverse kinematics is the one the motors reach from here.  Closed-form legs
follow the platform pose alone (``follow_pose``), refusing steps that cross the legs'
singularities."""

from __future__ import annotations

import functools
import math

import numpy as np

from .lm import solve_least_squares

# Precision of the intermediate steps when the passive joints follow the motors: they only
# have to stay on the mechanism's branch (the last step is solved to the model's tolerance).
FOLLOW_TOL = 1e-6


# Two end-effector poses are the same where no entry of their matrices differs by this much
# (solutions of the same target, a followed pose against a solved one).
SAME_POSE = 1e-7


def continuation(state, a0: np.ndarray, a1: np.ndarray, span: np.ndarray, step, max_steps=12):
    """Move actuator values from ``a0`` to ``a1`` in steps of at most 15 % of their ``span``,
    ``step(state, values, last) -> (state, ok)`` carrying the mechanism along (``last``: the
    final step, which must be solved to full precision; the ones before only have to stay on
    the branch); a step that fails is halved (and grows back after a success).  Returns
    ``(state, ok)``: ``ok`` False when the steps become 64 times finer than planned, i.e. the
    motors cannot take it there."""
    n = int(min(max_steps, max(1, math.ceil(float((np.abs(a1 - a0) / (0.15 * span)).max())))))
    done, h = 0.0, 1.0 / n
    while done < 1.0 - 1e-12:
        h = min(h, 1.0 - done)
        last = done + h >= 1.0 - 1e-12
        trial, ok = step(state, a1 if last else a0 + (a1 - a0) * (done + h), last)
        if ok:
            state, done, h = trial, done + h, min(2.0 * h, 1.0 / n)
        else:
            h *= 0.5
            if h < 1.0 / (64 * n):
                return state, False
    return state, True


class Assembly:
    """``Kinematics``' forward kinematics (a mixin: it uses the frames, closures, variable
    sets and legs of ``Kinematics``)."""

    def assemble(
        self,
        x0: np.ndarray,
        rng: np.random.Generator,
        restarts: int = 8,
        tol: float | None = None,
        platform: np.ndarray | None = None,
        closed_form: bool = True,
    ):
        """Solve the passive parameters of ``x0`` (actuators fixed), nearest ``x0`` first, to
        ``tol`` (the model's tolerance by default); closed-form legs (unless not
        ``closed_form``) start their Newton from ``platform`` (a pose; by default ``x0``'s
        end-effector pose), the closure solver where they do not settle it."""
        tol = self.tol if tol is None else tol
        if not self.closures or self.passive.size == 0:
            err = self.closure_error(x0)
            return x0, err, err < 1e-7
        if self.legs is not None and closed_form:
            start = self.pose(x0) if platform is None else platform
            T, err, ok = self.legs.forward(start, x0[self.legs.actuators], tol)
            x = self._legs_at(T, x0) if ok else None
            if x is not None:
                return x, err, True
        fun = functools.partial(self.residual, closures=self.closures)
        best = (x0, math.inf, False)
        for attempt in range(restarts + 1):
            start = x0.copy()
            if attempt:
                start[self.passive] = self.random_configuration(rng)[self.passive]
            x, err, ok = solve_least_squares(
                fun, start, self.passive, self.lo, self.hi, self.periodic, tol
            )
            if ok:
                return x, err, True
            if err < best[1]:
                best = (x, err, False)
        return best

    def follow(self, x: np.ndarray, target: np.ndarray, rng, max_steps: int = 12):
        """Assemble ``target``'s actuator values by moving there from ``x`` in small steps,
        the passive joints following (as the real mechanism does when its motors turn), so
        the assembly mode is the one the robot actually ends up in.  A step that cannot be
        assembled is halved; never a random restart, which could land in another mode."""
        if not self.closures or self.passive.size == 0 or self.redundant:
            # Redundant actuation (8 cables, 6 freedoms): values between two assemblies do
            # not assemble, so there is no path to follow; solve from here at once (closed-
            # form legs from the current platform pose: ``target``'s own end-effector pose
            # mixes its new lengths with the old angles).
            platform = self.pose(x) if self.legs is not None else None
            return self.assemble(target, rng, restarts=0, platform=platform)
        if self.legs is not None:  # closed-form legs: follow the platform pose, then solve once
            act = self.legs.actuators
            T = self._follow_pose(*self._here(x), x[act], target[act])
            start = x.copy()
            start[act] = target[act]
            solved = self._legs_at(T, start) if T is not None else None
            if solved is not None:
                return solved, 0.0, True
            if self.legs.exact:
                return x, math.inf, False
        act = self.actuated
        span = np.where(np.isfinite(self.hi - self.lo), self.hi - self.lo, 1.0)[act]

        legs = self.legs

        def step(current, values, last):
            start = current.copy()
            start[act] = values
            trial, _, ok = self.assemble(start, rng, 0, self.tol if last else FOLLOW_TOL)
            if ok and legs is not None:  # not across the legs' singularities (``_follow_pose``)
                before = legs.side(self.pose(current), current[legs.actuators])
                ok = not before or legs.side(self.pose(trial), trial[legs.actuators]) == before
            return trial, ok

        current, ok = continuation(x, x[act], target[act], span, step, max_steps)
        return current, (0.0 if ok else math.inf), ok

    def forward_pose(self, x: np.ndarray, target: np.ndarray, rng):
        """``follow``'s end-effector pose alone, ``(T, err, ok)``: where closed-form legs
        fix the whole pose and their angles all turn freely (none can leave its limits,
        no slide can shrink to nothing), the platform pose followed is the answer, without
        solving every angle of every leg.  (Point legs do not: the end effector's turn
        comes from the angles.)"""
        legs = self.legs
        if legs is not None and legs.exact and legs.posed and legs.free:
            act = legs.actuators
            T = self._follow_pose(*self._here(x), x[act], target[act])
            if T is not None:
                return T, 0.0, True
            if not self.redundant:  # (a redundant one's ``follow`` goes on to the closures)
                return self.pose(x), math.inf, False
        y, err, ok = self.follow(x, target, rng)
        return self.pose(y), err, ok

    def _here(self, x0: np.ndarray):
        """``x0``'s end-effector pose and (with closed-form legs) their ``sides`` there, kept
        while ``x0`` is the configuration asked about (a robot's current state); copies."""
        key, memo = x0.tobytes(), self._memo  # (read once: another thread may replace it)
        if memo is None or memo[0] != key:
            T = self.pose(x0)
            side = None if self.legs is None else self.legs.side(T, x0[self.legs.actuators])
            memo = self._memo = (key, T, side)
        return memo[1].copy(), memo[2]

    def same_assembly(self, x0: np.ndarray, x: np.ndarray, rng) -> bool:
        if not self.closures or self.passive.size == 0:
            return True
        start = x0.copy()
        start[self.actuated] = x[self.actuated]
        if self.legs is not None:
            # Closed-form legs: follow the platform pose alone (no angles needed to compare).
            act = self.legs.actuators
            T = self._follow_pose(*self._here(x0), x0[act], x[act])
            same = T is not None and self.same_task_pose(T, self.pose(x))
            if not self.redundant:
                if T is not None or self.legs.exact:
                    return same
            elif same or (T is not None and self._legs_at(T, start) is not None):
                return same  # what ``follow`` gives, without solving every leg angle
        rng = rng if rng is not None else np.random.default_rng(0)
        if self.legs is not None and self.redundant:  # the rest of ``follow``
            assembled, _, ok = self.assemble(start, rng, restarts=0, closed_form=False)
        else:
            assembled, _, ok = self.follow(x0, start, rng)
        return ok and self.same_task_pose(self.pose(assembled), self.pose(x))

    def same_assembly_many(self, x0: np.ndarray, X: np.ndarray, poses=None) -> np.ndarray:
        """``_same_assembly`` of closed-form legs for many solutions ``X`` at once (a False
        is only "not shown here": the caller then asks ``_same_assembly`` itself); ``poses``:
        their end-effector poses, where known (else from ``X``)."""
        legs, act, B = self.legs, self.legs.actuators, len(X)
        if B == 0:
            return np.zeros(0, dtype=bool)
        if poses is None:
            poses = self.frames[self.ee].evaluate(X, jacobian=False)[0]
        if self.redundant:  # no path to follow: the pose at once, as ``_same_assembly``
            T0 = np.repeat(self.pose(x0)[None], B, axis=0)
            T, _, ok = legs.forward_many(T0, X[:, act], np.full(B, self.tol))
        else:  # the steps of ``continuation``, taken by every solution together
            a0, a1 = x0[act], X[:, act]
            span = (self.hi - self.lo)[act]
            n = np.ceil(np.max(np.abs(a1 - a0) / (0.15 * span), axis=1))
            n = np.clip(n, 1, 12).astype(int)
            start, side = self._here(x0)  # each step must stay on that side (``_follow_pose``)
            T = np.repeat(start[None], B, axis=0)
            ok = np.ones(B, dtype=bool)
            for k in range(1, int(n.max()) + 1):
                idx = np.flatnonzero(ok & (k <= n))
                last = k == n[idx]
                frac = np.where(last, 1.0, k / n[idx])[:, None]
                lengths = a0 + (a1[idx] - a0) * frac
                tol = np.where(last, self.tol, FOLLOW_TOL)
                T[idx], _, good = legs.forward_many(T[idx], lengths, tol)
                if side:
                    good &= legs.sides(T[idx], lengths) == side
                ok[idx[~good]] = False
        same = np.abs(T[:, :3, 3] - poses[:, :3, 3]).max(1) < SAME_POSE
        if self.task_rows.size != 3:
            same &= np.abs(T[:, :3, :3] - poses[:, :3, :3]).max((1, 2)) < SAME_POSE
        return ok & same

    def _legs_at(self, T: np.ndarray, start: np.ndarray) -> np.ndarray | None:
        """The closed-form legs' configuration at platform pose ``T`` with ``start``'s
        actuator values (angles nearest ``start``'s), or None if it has other ones."""
        act = self.legs.actuators
        x = self.legs.solve(T, start)
        if x is None or float(np.max(np.abs(x[act] - start[act]))) >= 1e-9:
            return None
        return x

    def _follow_pose(self, T: np.ndarray, side, a0: np.ndarray, a1: np.ndarray):
        """The platform pose reached by changing the leg lengths from ``a0`` to ``a1`` in small
        steps (halved where Newton fails or a step leaves ``side``, the legs' ``sides`` at
        pose ``T``), from pose ``T``; None if it cannot get there.  A redundant robot has no
        path in between (the lengths between two poses fit none): Newton from ``T`` at
        once."""
        if self.redundant:
            pose, _, ok = self.legs.forward(T, a1, self.tol)
            return pose if ok else None

        legs = self.legs

        def step(state, lengths, last):
            # A step that ends on the other side of the legs' singularities (``sides``) has
            # jumped across one: refused, so it is halved (and fails where one is on the way).
            pose, side = state
            trial, _, ok = legs.forward(pose, lengths, self.tol if last else FOLLOW_TOL)
            after = legs.side(trial, lengths) if ok and side else None
            return (trial, after), ok and (not side or after == side)

        span = (self.hi - self.lo)[legs.actuators]
        (T, _), ok = continuation((T, side), a0, a1, span, step)
        return T if ok else None

    def same_task_pose(self, T0: np.ndarray, T1: np.ndarray, tol: float = SAME_POSE) -> bool:
        """Equal where the task looks: the position, and the orientation for pose tasks."""
        if np.max(np.abs(T0[:3, 3] - T1[:3, 3])) >= tol:
            return False
        return self.task_rows.size == 3 or bool(np.max(np.abs(T0[:3, :3] - T1[:3, :3])) < tol)
