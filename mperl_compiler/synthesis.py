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

import numpy as np

from .diagnostics import SourceError
from .ir import Param, Program
from .model.build import KinematicModel, runtime_model
from .model.plan import ik_plan
from .runtime.core import Kinematics, solve_least_squares

STARTS = 24
HOME_CHECKS = 6  # distinct designs checked for reaching every target from home


def _targets(program: Program) -> list[tuple[np.ndarray, object]]:
    out = []
    for action in program.actions:
        if action.kind == "Move":
            out.extend((np.asarray(t, dtype=float), action.span) for t in action.targets)
    return out


def synthesise(
    program: Program, model: KinematicModel, unknown: list[str]
) -> tuple[dict[str, float], str]:
    targets = _targets(program)
    first = program.param(unknown[0])
    if not targets:
        names = f"{unknown[0]} has" if len(unknown) == 1 else f"{', '.join(unknown)} have"
        raise SourceError(
            f"{names} no value: give {'it one' if len(unknown) == 1 else 'them values'}, or"
            f" list target points with Move(..., (x, y, z)) so that mperlc can choose"
            f" {'it' if len(unknown) == 1 else 'them'}",
            first.span,
        )
    known = {n: v for n, v in model.statics.items() if v is not None}
    params = [program.param(n) for n in unknown]
    as_vars = [Param(p.name, p.local, "passive", p.lo, p.hi, None, p.unit, p.span) for p in params]
    synth = dataclasses.replace(model, variables=model.variables + as_vars)
    synth.plan = ik_plan(synth)
    kin = Kinematics(runtime_model(synth, known))
    n, K, m = kin.n, len(targets), len(params)
    u_idx = np.arange(n - m, n)
    q_idx = np.array([i for i in kin.solvable if i < n - m], dtype=int)
    # Unknown vector: [u, q_1, ..., q_K]
    size = m + K * q_idx.size
    lo = np.concatenate([kin.lo[u_idx]] + [kin.lo[q_idx]] * K)
    hi = np.concatenate([kin.hi[u_idx]] + [kin.hi[q_idx]] * K)
    periodic = np.concatenate([kin.periodic[u_idx]] + [kin.periodic[q_idx]] * K)

    def expand(z: np.ndarray, k: int) -> np.ndarray:
        x = np.zeros(n)
        x[u_idx] = z[:m]
        x[q_idx] = z[m + k * q_idx.size : m + (k + 1) * q_idx.size]
        return x

    def fun(z: np.ndarray):
        rows_r, rows_J = [], []
        for k, (target, _) in enumerate(targets):
            r, J = kin.residual(expand(z, k), kin.closures, target)
            big = np.zeros((r.size, size))
            big[:, :m] = J[:, u_idx]
            big[:, m + k * q_idx.size : m + (k + 1) * q_idx.size] = J[:, q_idx]
            rows_r.append(r)
            rows_J.append(big)
        return np.concatenate(rows_r), np.concatenate(rows_J)

    rng = np.random.default_rng(0)
    found: list[tuple[float, np.ndarray]] = []
    best_err, best_z = np.inf, None
    for _ in range(STARTS):
        z0 = rng.uniform(np.where(np.isfinite(lo), lo, -1.0), np.where(np.isfinite(hi), hi, 1.0))
        z, err, ok = solve_least_squares(fun, z0, np.arange(size), lo, hi, periodic, 1e-10, 200)
        if ok:
            found.append((_conditioning(model, known, unknown, z, expand, K), z))
        elif err < best_err:
            best_err, best_z = err, z
    if not found:
        worst = 0
        if best_z is not None:
            errs = [
                np.max(np.abs(kin.residual(expand(best_z, k), kin.closures, t)[0]))
                for k, (t, _) in enumerate(targets)
            ]
            worst = int(np.argmax(errs))
        t, span = targets[worst]
        raise SourceError(
            f"no values of {', '.join(unknown)} within their bounds reach every target; the"
            f" target ({', '.join(f'{v:g}' for v in t)}) stays out of reach (closest miss"
            f" {best_err:.3g})",
            span,
        )
    ranked = sorted(found, key=lambda s: -s[0])
    score, z = ranked[0]
    problem = ""
    if kin.closures:
        # A closed mechanism may reach a target only in another assembly mode than the one
        # it starts in, which its controller cannot get to: keep the best-conditioned design
        # whose every target is reachable from home, as the generated Robot() starts.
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
                score, z = candidate_score, candidate
                break
            if len(tried) >= HOME_CHECKS:
                break
        if problem:
            score, z = ranked[0]
    values = {name: float(z[i]) for i, name in enumerate(unknown)}
    note = (
        f"{len(found)} of {STARTS} starts found a design; kept the best conditioned"
        f" (worst σmin/σmax over the targets = {score:.3f})"
    )
    if kin.closures and not problem:
        note += "; every target is reachable from the home configuration"
    elif problem:
        note += f"; but in no design tried is every target reachable from home: {problem}"
    return values, note


def _unreachable_from_home(program: Program, model: KinematicModel, statics, targets) -> str:
    """Empty if, with these statics, the robot at its home configuration (solved as the
    compiler solves it) reaches every target in its own assembly mode; else what fails."""
    # The pipeline's own choice of home (imported late: the pipeline imports this module).
    from .pipeline import _home_candidates

    planned = dataclasses.replace(model)
    planned.plan = ik_plan(model)
    runtime = runtime_model(planned, statics)
    runtime["task_rows"] = [0, 1, 2]  # Move targets are points
    kin = Kinematics(runtime)
    try:
        home = max(_home_candidates(program, kin), key=kin.min_singular_value)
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
    kin = Kinematics(runtime_model(model, statics))
    worst = np.inf
    for k in range(K):
        x = expand(z, k)[: kin.n]
        J = kin.actuator_jacobian(x)[:3]
        s = np.linalg.svd(J, compute_uv=False)
        worst = min(worst, float(s[-1] / s[0]) if s[0] > 0 else 0.0)
    return worst
