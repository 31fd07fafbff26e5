"""Parameter synthesis: unknown static dimensions chosen so the robot reaches every target.

The unknown statics ``u`` (``Beam(length=?)``, ``Beam(length in (lo, hi))``) and one
configuration ``q_k`` per target point are solved together, all inside their bounds:
``task(q_k, u) = target_k`` and every closure holds at each ``q_k``.  Usually many designs
work; from several solutions we keep the best-conditioned one: the largest worst case over
the targets of ``σ_min / σ_max`` of the end-effector Jacobian (the ratio, not ``σ_min``
itself, so a design does not win merely by having longer beams).  For a closed mechanism the
design must also reach every target from its home configuration without changing assembly
mode (what its controller can do): the best-conditioned design that does is kept.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..diagnostics import SourceError
from ..ir import Param, Program
from ..model.build import KinematicModel, kinematic_core
from ..model.plan import ik_plan
from ..runtime.kinematics import Kinematics
from ..runtime.lm import solve_least_squares
from .home import home_candidates

STARTS = 24
HOME_CHECKS = 6  # distinct designs checked for reaching every target from home


@dataclass(frozen=True)
class Synthesis:
    """The synthesised statics (empty: nothing was unknown) and how they were chosen."""

    values: dict[str, float]
    note: str = ""


def resolve_statics(program: Program, model: KinematicModel) -> tuple[dict[str, float], Synthesis]:
    """Every static parameter's value: the source's, or synthesised where it has none."""
    unknown = [name for name, value in model.statics.items() if value is None]
    synthesis = Synthesis({}) if not unknown else Synthesis(*synthesise(program, model, unknown))
    values = synthesis.values
    statics = {name: (values[name] if v is None else v) for name, v in model.statics.items()}
    return statics, synthesis


def _targets(program: Program) -> list[tuple[np.ndarray, object]]:
    out = []
    for action in program.actions:
        if action.kind == "Move":
            out.extend((np.asarray(t, dtype=float), action.span) for t in action.targets)
    return out


@dataclass(frozen=True)
class _Problem:
    """The joint problem: unknown statics ``u`` and a configuration per target,
    ``z = [u, q_1, ..., q_K]``."""

    kin: Kinematics
    targets: list
    m: int  # unknown statics
    q_idx: np.ndarray

    @property
    def size(self) -> int:
        return self.m + len(self.targets) * self.q_idx.size

    def expand(self, z: np.ndarray, k: int) -> np.ndarray:
        n, m, w = self.kin.n, self.m, self.q_idx.size
        x = np.zeros(n)
        x[np.arange(n - m, n)] = z[:m]
        x[self.q_idx] = z[m + k * w : m + (k + 1) * w]
        return x

    def bounds(self, values: np.ndarray) -> np.ndarray:
        n, m = self.kin.n, self.m
        return np.concatenate(
            [values[np.arange(n - m, n)]] + [values[self.q_idx]] * len(self.targets)
        )

    def fun(self, z: np.ndarray):
        kin, m, w = self.kin, self.m, self.q_idx.size
        u_idx = np.arange(kin.n - m, kin.n)
        rows_r, rows_J = [], []
        for k, (target, _) in enumerate(self.targets):
            r, J = kin.residual(self.expand(z, k), kin.closures, target)
            big = np.zeros((r.size, self.size))
            big[:, :m] = J[:, u_idx]
            big[:, m + k * w : m + (k + 1) * w] = J[:, self.q_idx]
            rows_r.append(r)
            rows_J.append(big)
        return np.concatenate(rows_r), np.concatenate(rows_J)

    def worst_target(self, z: np.ndarray | None) -> int:
        if z is None:
            return 0
        kin = self.kin
        errs = [
            np.max(np.abs(kin.residual(self.expand(z, k), kin.closures, t)[0]))
            for k, (t, _) in enumerate(self.targets)
        ]
        return int(np.argmax(errs))


def _no_targets(unknown: list[str], first: Param) -> SourceError:
    names = f"{unknown[0]} has" if len(unknown) == 1 else f"{', '.join(unknown)} have"
    return SourceError(
        f"{names} no value: give {'it one' if len(unknown) == 1 else 'them values'}, or"
        f" list target points with Move(..., (x, y, z)) so that mperlc can choose"
        f" {'it' if len(unknown) == 1 else 'them'}",
        first.span,
    )


def _problem(program: Program, model: KinematicModel, unknown: list[str], targets) -> _Problem:
    known = {n: v for n, v in model.statics.items() if v is not None}
    params = [program.param(n) for n in unknown]
    as_vars = [Param(p.name, p.local, "passive", p.lo, p.hi, None, p.unit, p.span) for p in params]
    synth = dataclasses.replace(model, variables=model.variables + as_vars)
    kin = Kinematics(kinematic_core(synth, known, ik_plan(synth)).to_dict())
    m = len(params)
    q_idx = np.array([i for i in kin.solvable if i < kin.n - m], dtype=int)
    return _Problem(kin, targets, m, q_idx)


def synthesise(
    program: Program, model: KinematicModel, unknown: list[str]
) -> tuple[dict[str, float], str]:
    """The unknown statics' values and a note on how they were chosen (module doc)."""
    targets = _targets(program)
    if not targets:
        raise _no_targets(unknown, program.param(unknown[0]))
    known = {n: v for n, v in model.statics.items() if v is not None}
    problem = _problem(program, model, unknown, targets)
    found = _designs(problem, program, model, known, unknown)
    ranked = sorted(found, key=lambda s: -s[0])
    score, z = ranked[0]
    issue = ""
    if problem.kin.closures:
        score, z, issue = _reachable_design(program, model, known, unknown, targets, ranked)
    values = {name: float(z[i]) for i, name in enumerate(unknown)}
    note = (
        f"{len(found)} of {STARTS} starts found a design; kept the best conditioned"
        f" (worst σmin/σmax over the targets = {score:.3f})"
    )
    if problem.kin.closures and not issue:
        note += "; every target is reachable from the home configuration"
    elif issue:
        note += f"; but in no design tried is every target reachable from home: {issue}"
    return values, note


def _designs(problem: _Problem, program, model, known, unknown) -> list[tuple[float, np.ndarray]]:
    """Designs from ``STARTS`` random starts, each with its conditioning; SourceError if none."""
    kin = problem.kin
    lo, hi = problem.bounds(kin.lo), problem.bounds(kin.hi)
    periodic = problem.bounds(kin.periodic)
    size = problem.size
    rng = np.random.default_rng(0)
    found: list[tuple[float, np.ndarray]] = []
    best_err, best_z = np.inf, None
    for _ in range(STARTS):
        z0 = rng.uniform(np.where(np.isfinite(lo), lo, -1.0), np.where(np.isfinite(hi), hi, 1.0))
        z, err, ok = solve_least_squares(
            problem.fun, z0, np.arange(size), lo, hi, periodic, 1e-10, 200
        )
        if ok:
            score = _conditioning(model, known, unknown, z, problem.expand, len(problem.targets))
            found.append((score, z))
        elif err < best_err:
            best_err, best_z = err, z
    if not found:
        t, span = problem.targets[problem.worst_target(best_z)]
        raise SourceError(
            f"no values of {', '.join(unknown)} within their bounds reach every target; the"
            f" target ({', '.join(f'{v:g}' for v in t)}) stays out of reach (closest miss"
            f" {best_err:.3g})",
            span,
        )
    return found


def _reachable_design(program, model, known, unknown, targets, ranked):
    """A closed mechanism may reach a target only in another assembly mode than the one it
    starts in, which its controller cannot get to: the best-conditioned design whose every
    target is reachable from home, as the generated Robot() starts (``(score, z, "")``), or
    the best-conditioned one with what fails."""
    m = len(unknown)
    problem = "?"
    tried: list[np.ndarray] = []
    for candidate_score, candidate in ranked:
        u = candidate[:m]
        if any(np.allclose(u, v, rtol=1e-6, atol=1e-9) for v in tried):
            continue
        tried.append(u)
        statics = dict(known)
        statics.update({name: float(u[i]) for i, name in enumerate(unknown)})
        problem = _unreachable_from_home(program, model, statics, targets)
        if not problem:
            return candidate_score, candidate, ""
        if len(tried) >= HOME_CHECKS:
            break
    return ranked[0][0], ranked[0][1], problem


def _unreachable_from_home(program: Program, model: KinematicModel, statics, targets) -> str:
    """Empty if, with these statics, the robot at its home configuration (solved as the
    compiler solves it) reaches every target in its own assembly mode; else what fails."""
    # Move targets are points: task rows x, y, z.
    kin = Kinematics(kinematic_core(model, statics, ik_plan(model)).to_dict(task_rows=[0, 1, 2]))
    try:
        home = max(home_candidates(program, kin), key=kin.min_singular_value)
    except SourceError as e:
        return e.message
    rng = np.random.default_rng(0)
    for target, _ in targets:
        _, _, ok = kin.solve_target(home, target, rng, restarts=5)
        if not ok:
            where = ", ".join(f"{v:g}" for v in target)
            return f"({where}) is reachable only in another assembly mode"
    return ""


def _conditioning(model, known, unknown, z, expand, K) -> float:
    statics = dict(known)
    statics.update({name: float(z[i]) for i, name in enumerate(unknown)})
    kin = Kinematics(kinematic_core(model, statics).to_dict())  # (no plan: not solved)
    worst = np.inf
    for k in range(K):
        x = expand(z, k)[: kin.n]
        J = kin.actuator_jacobian(x)[:3]
        s = np.linalg.svd(J, compute_uv=False)
        worst = min(worst, float(s[-1] / s[0]) if s[0] > 0 else 0.0)
    return worst
