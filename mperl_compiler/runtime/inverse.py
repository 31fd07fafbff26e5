"""Inverse kinematics: every solvable variable reaching a target, the solution nearest
the current configuration first.

The closed forms come first (a UR-type arm, the numeric serial solver, closed-form legs);
then the model's plan, block by block (the chain to the end effector, then each closure
block) by bounded Levenberg–Marquardt, restarted from random configurations; a solution in
another assembly mode is refused (the motors cannot take the mechanism there from here).
``ccd`` is the MPERL prototype's cyclic coordinate descent, offered as ``solver="ccd"``."""

from __future__ import annotations

import functools
import math

import numpy as np

from .assembly import SAME_POSE
from .lm import solve_least_squares
from .task_targets import solve_point_in_task

# Once a target is found reachable in another assembly mode only, this many more starts look
# for a solution in the current one (each is checked by following the motors: slow where
# the closures have no closed form), then ``Unreachable`` says so.
OTHER_MODE_TRIES = 8


# A serial arm's IK solution this far from the current configuration (joint-space norm,
# radians and metres) makes ``solve_target`` look for a nearer one.
NEAR = 0.5


class InverseKinematics:
    """``Kinematics``' inverse kinematics (a mixin: it uses the frames, closures, plan,
    variable sets and closed forms of ``Kinematics``)."""

    def solve_actuators(self, x0: np.ndarray, target: np.ndarray) -> np.ndarray | None:
        """The closed-form legs' answer for ``target`` (in ``x0``: the actuator values, and
        where those suffice (``values_suffice``) the other variables left as they are), in
        the working mode nearest ``x0``.  It does not follow the motors there from ``x0``
        (``solve_target`` does, for ``move``): a target fixes every leg, so there is no other
        assembly of it to be in, only the question of the way there.  None where the legs
        do not answer, or where ``target`` lies across a singularity from ``x0``
        (``_across``): then ``solve_target`` decides, and explains."""
        x, across = self._closed_form(x0, target)
        return None if across else x

    def lies_across(self, x0: np.ndarray, target: np.ndarray) -> bool:
        """Whether the closed-form legs reach ``target`` only on the other side of their
        singularities from ``x0`` (``solve_actuators`` refuses it for that)."""
        x, across = self._closed_form(x0, target)
        return x is not None and across

    def _closed_form(self, x0: np.ndarray, target: np.ndarray):
        """``solve_actuators``' answer before the side check, and whether it lies across."""
        legs = self.legs
        if legs is None or self.solver != "lm" or not (legs.posed or target.shape == (3,)):
            return None, False
        T = self._target_pose(x0, target)
        if legs.values_suffice and (legs.exact or target.shape == (3,)):
            values, side = legs.actuator_values(T, x0)
            if values is None:
                return None, False
            x = x0.copy()
            x[legs.actuators] = values
        else:
            x = legs.solve(T, x0)
            if not self._legs_reach(x, target):
                return None, False
            side = legs.side(T, x[legs.actuators])
        return x, bool(self._across(x0, side))

    def _across(self, x0: np.ndarray, sides):
        """Per configuration of the closed-form legs with these ``sides`` (theirs, of B
        configurations, or one's ``side``): whether it lies on another side of the legs'
        singularities than ``x0`` (or on one), so that no motion of the motors reaches it
        from ``x0`` without passing a singularity.  None (the legs cannot tell): False."""
        if sides is None:
            return np.array(False)
        here = self._here(x0)[1]
        return (sides != here) | (sides == 0.0)

    def solve_target(
        self, x0: np.ndarray, target: np.ndarray, rng, restarts: int = 30, same_mode: bool = True
    ):
        """All solvable variables reaching ``target``; the solution nearest ``x0`` first.

        For a closed mechanism a solution is preferred whose actuator values, assembled from
        ``x0`` (what ``forward``/``actuate`` do), give that same configuration back: one in
        the current assembly mode, reachable without passing a singularity."""
        answer = self._solve_serial(x0, target, restarts) if self.solver == "lm" else None
        if answer is None and self.legs is not None:
            answer = self._solve_with_legs(x0, target, same_mode)
        if answer is None and target.shape == (3,):  # (a z, roll, pitch platform's point)
            answer = solve_point_in_task(self, x0, target, rng, same_mode)
        if answer is not None:
            return answer
        return self._search(x0, target, rng, restarts, same_mode)

    def _solve_serial(self, x0: np.ndarray, target: np.ndarray, restarts: int):
        """``solve_target``'s answer by the UR-type closed form or the serial-arm solver,
        or None where neither applies (or the closed form finds no solution)."""
        if self.ur_arm is not None:  # closed form (no closures)
            x = self.ur_arm.solve(target, x0)
            if x is not None:
                return x, 0.0, True
        if self.serial is not None:
            return self.serial.solve(x0, target, restarts)
        return None

    def _solve_with_legs(self, x0: np.ndarray, target: np.ndarray, same_mode: bool):
        """``solve_target``'s answer by the closed-form legs, or None (then the search)."""
        legs = self.legs
        point = target.shape == (3,)
        if point and self.solver == "lm":
            gap = legs.beyond(target)
            if gap > 0.0:  # outside a leg's reach whatever the orientation: no search
                return x0, gap, False
        if not (legs.posed or point):
            return None
        x = self._solve_legs(x0, target, same_mode)
        if x is not None:
            return x, 0.0, True
        if legs.exact and not point:
            # A pose has one set of leg values: if they exist, they are in another mode
            # (and a search would find them again, slowly).
            other = legs.solve(target, x0)
            if other is not None:
                return other, 0.0, False
        return None

    def _search(self, x0: np.ndarray, target: np.ndarray, rng, restarts: int, same_mode: bool):
        """The plan's block solver from ``x0``, then from random starts (near the first
        solution found in another assembly mode, once there is one)."""
        best = (x0, math.inf)
        other_mode, seen = None, 0
        for attempt in range(restarts + 1):
            if other_mode is not None:
                seen += 1
                if seen > OTHER_MODE_TRIES:
                    break
            start = self._start(rng, x0, attempt, other_mode is not None, seen)
            x, err, ok = self.solve_planned(start, target)
            if not ok:
                x, err, ok = self._solve_joint(x if err < math.inf else start, target)
            if not ok:
                miss = self.miss(x, target, err)
                if miss < best[1]:
                    best = (x, miss)
            elif not same_mode or self.same_assembly(x0, x, rng):
                if not self.closures:
                    x = self._nearer(x0, x, target, rng)
                return x, err, True
            else:
                other_mode = x
        if other_mode is not None:
            # Reachable only in another assembly mode: the actuators cannot take the mechanism
            # there from here without passing a singularity, so it is not reachable from here.
            return other_mode, 0.0, False
        return best[0], best[1], False

    def _start(self, rng, x0: np.ndarray, attempt: int, other_mode: bool, seen: int):
        """The start of ``_search``'s attempt: ``x0``, then random configurations (near
        ``x0`` once a solution in another assembly mode is known: the current mode's lies
        nearer)."""
        if attempt == 0:
            return x0
        if other_mode:
            return self.random_near(rng, x0, 0.05 * seen)
        return self.random_configuration(rng, x0)

    def solve_targets(
        self,
        x0: np.ndarray,
        targets: np.ndarray,
        rng,
        one_by_one: bool = True,
        actuators_only: bool = False,
        follow: bool = True,
    ):
        """``solve_target`` from ``x0`` for every one of ``targets`` (B, 3) or (B, 4, 4): the
        configurations (B, n) and a mask of the reached ones.  A platform robot's
        closed-form legs, and the following of its motors that checks the assembly mode, run
        for all targets at once; whatever that does not settle is solved one by one (unless
        not ``one_by_one``: then it is left unreached).  With ``actuators_only``, where the
        legs' lengths suffice, the other variables of the reached ones may be left as in
        ``x0``.  Without ``follow``, the closed-form legs' answers are not followed from
        ``x0`` (as ``solve_actuators``: only those across a singularity from it are
        refused there, and left to ``solve_target``)."""
        X = np.repeat(x0[None], len(targets), axis=0)
        ok = np.zeros(len(targets), dtype=bool)
        legs = self.legs
        if (
            legs is not None
            and (legs.posed or targets.shape[1:] == (3,))
            and self.solver == "lm"
            and len(targets)
        ):
            T = targets
            if targets.shape[1:] == (3,):  # a point keeps the current orientation
                T = np.repeat(self.pose(x0)[None], len(targets), axis=0)
                T[:, :3, 3] = targets
            poses = None  # (the solutions' end-effector poses, where ``X`` lacks angles)
            many = legs.values_many(T) if actuators_only and legs.values_suffice else None
            if many is not None:
                X[:, legs.actuators], ok = many
                poses = T
            else:
                X, ok = legs.solve_many(T, x0)
                ok[ok] = self._legs_reach_many(X[ok], targets[ok])
            if not follow and ok.any():
                ok[ok] = ~self._across(x0, legs.sides(T[ok], X[ok][:, legs.actuators]))
            elif ok.any():
                ok[ok] = self.same_assembly_many(x0, X[ok], None if poses is None else poses[ok])
        for b in np.flatnonzero(~ok) if one_by_one else ():
            X[b], _, ok[b] = self.solve_target(x0, targets[b], rng)
        return X, ok

    def _solve_legs(self, x0: np.ndarray, target: np.ndarray, same_mode: bool) -> np.ndarray | None:
        """Closed form for ``_target_pose``."""
        T = self._target_pose(x0, target)
        x = self.legs.solve(T, x0)
        if self._legs_reach(x, target) and (not same_mode or self.same_assembly(x0, x, None)):
            return x
        if same_mode:  # another working mode
            for flip in self.legs.alternatives():
                x = self.legs.solve(T, x0, flip)
                if self._legs_reach(x, target) and self.same_assembly(x0, x, None):
                    return x
        return None

    def _legs_reach(self, x: np.ndarray | None, target: np.ndarray) -> bool:
        """Whether the legs' solution ``x`` (None: there is none) reaches ``target``."""
        return x is not None and bool(self._legs_reach_many(x[None], target[None])[0])

    def _legs_reach_many(self, X: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """``_legs_reach`` of solutions ``X`` (B, n): legs that are not exact (crank legs)
        solve a point robot's position, so a 4x4 target's orientation is checked here."""
        if self.legs.exact or targets.shape[1:] == (3,):
            return np.ones(len(X), dtype=bool)
        return self.mismatch_many(X, targets) < SAME_POSE

    def _target_pose(self, x0: np.ndarray, target: np.ndarray) -> np.ndarray:
        """The platform pose for ``target``: a point keeps the current orientation (the
        nearest pose), a 4x4 is one."""
        if target.shape != (3,):
            return target
        T = self._here(x0)[0]
        T[:3, 3] = target
        return T

    def solve_planned(self, x: np.ndarray, target: np.ndarray, fixed=()):
        """Block by block: the chain to the end effector, then each closure block (the
        variables in ``fixed`` kept as they are in ``x``)."""
        x = x.copy()
        keep = {int(i) for i in fixed}
        for block in self.plan:
            closures = [self.closures[k] for k in block["closures"]]
            t = target if block["task"] else None
            unknowns = [v for v in block["unknowns"] if v in self.steerable_set and v not in keep]
            if block["task"] and self.solver == "ccd":
                x = self._ccd(x, target, unknowns)
            fun = functools.partial(self.residual, closures=closures, target=t)
            x, err, ok = solve_least_squares(
                fun, x, unknowns, self.lo, self.hi, self.periodic, self.tol
            )
            if not ok:
                return x, err, False
        r, _ = self.residual(x, self.closures, target)
        err = float(np.max(np.abs(r)))
        return x, err, err < self.tol * 10

    def _ccd(self, x: np.ndarray, target: np.ndarray, unknowns, sweeps: int = 200) -> np.ndarray:
        """Cyclic coordinate descent (as in the MPERL prototype) on the chain to the end
        effector: joint by joint from the tip, the one motion that best turns the end effector
        towards the target (a rotation's angle in closed form: ``atan2(B, A)`` of the
        weighted position and axis alignments), each kept inside its limits.  The result
        is polished by the Levenberg–Marquardt step that follows, which it rarely needs."""
        frame = self.frames[self.ee]
        order = [op[2] for op in reversed(frame.ops) if op[2] in set(unknowns)]
        order = list(dict.fromkeys(order))
        pose = target.shape == (4, 4)
        pt = target[:3, 3] if pose else target
        x = x.copy()
        for _ in range(sweeps):
            for var in order:
                T, J = frame.evaluate(x[None])
                T, col = T[0], J[0][:, var]
                p = T[:3, 3]
                k = float(np.linalg.norm(col[3:]))
                if k > 1e-12:  # a rotation about the unit axis a, at k radians per unit
                    a = col[3:] / k
                    r = np.cross(col[:3] / k, a)  # lever from the axis, perpendicular to it
                    d = pt - p
                    v = r + d - a * (a @ d)
                    pairs = [(r, v, 1.0)]
                    if pose:
                        w = max(float(r @ r), 1e-2)  # orientation weighed like the lever
                        pairs += [(T[:3, i], target[:3, i], w) for i in range(3)]
                    A = sum(wt * (vv @ u - (vv @ a) * (u @ a)) for u, vv, wt in pairs)
                    B = sum(wt * (a @ np.cross(u, vv)) for u, vv, wt in pairs)
                    value = x[var] + math.atan2(B, A) / k
                else:  # a slide along the unit axis
                    k = float(np.linalg.norm(col[:3]))
                    if k < 1e-12:
                        continue
                    value = x[var] + (col[:3] / k) @ (pt - p) / k
                if self.periodic[var]:
                    value = self.lo[var] + (value - self.lo[var]) % (self.hi[var] - self.lo[var])
                x[var] = min(max(value, self.lo[var]), self.hi[var])
            r, _ = self.residual(x, [], target)
            if float(np.max(np.abs(r))) < self.tol:
                break
        return x

    def _solve_joint(self, x: np.ndarray, target: np.ndarray):
        fun = functools.partial(self.residual, closures=self.closures, target=target)
        return solve_least_squares(
            fun, x, self.steerable, self.lo, self.hi, self.periodic, self.tol, max_iter=150
        )

    def _nearer(self, x0: np.ndarray, x: np.ndarray, target: np.ndarray, rng) -> np.ndarray:
        """A serial arm's solution ``x`` from ``x0``, or a nearer one: Newton's method from
        ``x0`` reaches a solution, not always the nearest (a 2R arm started far from both of
        its elbow solutions can take the farther).  Where ``x`` is more than ``NEAR`` away,
        three more starts look for another: ``x0`` mirrored away from ``x`` (2·x0 − x, inside
        the limits) and two random ones."""
        gap = self._distance(x0, x)
        if gap <= NEAR:
            return x
        best = (gap, x)
        starts = [np.clip(2 * x0 - x, self.lo, self.hi)] + [
            self.random_configuration(rng, x0) for _ in range(2)
        ]
        for start in starts:
            y, _, ok = self.solve_planned(start, target)
            gap = self._distance(x0, y) if ok else math.inf
            if gap < best[0] - 1e-9:
                best = (gap, y)
        return best[1]
