"""Where the robot starts: every assembly found for the source's ``Home(...)`` (or its
actuators mid-range), and the best-conditioned of them."""

from __future__ import annotations

import numpy as np

from ..diagnostics import SourceError
from ..ir import Program
from ..runtime.kinematics import Kinematics
from ..runtime.se3 import pose_matrix


def home_target(program: Program) -> np.ndarray | None:
    """The Home pose (4x4), position (3,) or None."""
    home = program.home
    if home is None:
        return None
    if home.rpy is None:
        return np.asarray(home.position, dtype=float)
    return pose_matrix(home.position, home.rpy)


def start_state(kin: Kinematics) -> np.ndarray:
    """Actuators at the middle of their ranges; other joints at zero where allowed."""
    mid = 0.5 * (kin.lo + kin.hi)
    x = np.where((kin.lo <= 0) & (kin.hi >= 0), 0.0, mid)
    x[kin.actuated] = mid[kin.actuated]
    return x


def assembled_near(
    kin: Kinematics, home: np.ndarray, count: int, spread: float, seed: int
) -> list[np.ndarray]:
    """Of ``count`` tries, the configurations assembled from ``home`` with every solvable
    variable moved by up to ``spread`` of its range (then projected onto the closures)."""
    rng = np.random.default_rng(seed)
    span = np.where(np.isfinite(kin.hi - kin.lo), kin.hi - kin.lo, 1.0)
    out = []
    for _ in range(count):
        x = home.copy()
        x[kin.solvable] += rng.uniform(-spread, spread, kin.solvable.size) * span[kin.solvable]
        x, ok = kin.project(np.clip(x, kin.lo, kin.hi))
        if ok:
            out.append(x)
    return out


def home_candidates(program: Program, kin: Kinematics) -> list[np.ndarray]:
    """Configurations at start-up: every assembly found for the Home pose (or the one with
    the actuators mid-range)."""
    x0 = start_state(kin)
    rng = np.random.default_rng(0)
    target = home_target(program)
    if target is None:
        return [_assembled_mid_range(program, kin, x0, rng)]
    if target.shape == (3,) and kin.legs is not None and kin.legs.posed:
        # A platform whose orientation the legs fix, given a position alone: level (the
        # world's axes), where it can be -- not whatever orientation a search lands on.
        level = np.eye(4)
        level[:3, 3] = target
        x, _, ok = kin.solve_target(x0, level, rng, restarts=0, same_mode=False)
        if ok:
            return [x]
    found, err = _assemblies(kin, x0, target, rng)
    if not found:
        raise _unreachable_home(program, err)
    return found


def _assembled_mid_range(program: Program, kin: Kinematics, x0, rng) -> np.ndarray:
    x, err, ok = kin.assemble(x0, rng, restarts=20)
    if not ok:
        raise SourceError(
            "the mechanism cannot be assembled with its actuators at the middle of their"
            f" ranges (closure error {err:.3g}); give Home(...) to say where it starts",
            program.end_effector_span,
        )
    return x


def _assemblies(kin: Kinematics, x0, target, rng) -> tuple[list[np.ndarray], float]:
    """Several starts find the assemblies (a closed-form robot reaching a full pose has one)."""
    attempts = 1 if kin.legs is not None and target.shape == (4, 4) else 8
    found = []
    err = float("inf")
    for attempt in range(attempts):
        start = x0 if attempt == 0 else kin.random_configuration(rng, x0)
        x, e, ok = kin.solve_target(
            start, target, rng, restarts=10 if attempt == 0 else 0, same_mode=False
        )
        err = min(err, e)
        if ok:
            found.append(x)
    return found, err


def _unreachable_home(program: Program, err: float) -> SourceError:
    where = ", ".join(f"{v:g}" for v in program.home.position)
    if program.home.rpy is not None:
        where += "), rpy=(" + ", ".join(f"{v:g}" for v in program.home.rpy)
    return SourceError(
        f"the home pose ({where}) cannot be reached within the joint limits"
        f" (closest miss {err:.3g})",
        program.home.span,
    )


def best_home(kin: Kinematics, candidates: list[np.ndarray]) -> np.ndarray:
    """Where the home pose has several assemblies (elbow up/down, a five-bar's modes), the
    best-conditioned one: farthest from a singularity."""
    if len(candidates) == 1:  # no ranking: its distance to a singularity costs a frame
        return candidates[0]
    mid = start_state(kin)[kin.actuated]

    def preference(x: np.ndarray):
        # Best conditioned; among equals (mirror-image modes), motors nearest mid-range, then
        # a fixed order of their values, so the same source always starts the same way.
        a = x[kin.actuated]
        return (
            round(kin.min_singular_value(x), 6),
            -round(float(np.sum((a - mid) ** 2)), 6),
            tuple(np.round(a, 6)),
        )

    return max(candidates, key=preference)
