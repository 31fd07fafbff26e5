"""Whether a cable robot's cables can hold a load: the statics of one configuration.

A cable only pulls.  With the velocity map ``J`` (actuator rates → end-effector twist, the
controller's ``jacobian``; least squares where redundantly actuated), ``A = J⁺`` gives each
actuator's rate per twist: for a cable its unit direction and moment, ``∂length/∂pose``.
A tension ``t_i`` pulls the platform along ``-A_i``, so a wrench ``w`` applied to the end
effector is held where ``Aᵀ t = w`` has a solution with every cable's ``t_i ≥ 0`` (the other
actuators push or pull).  Two questions, each one linear program (scipy's ``linprog``):

* **weight**: the end effector's own weight, ``w = (0, 0, -1)`` (a unit load at its origin,
  no moment): held or not, and the largest tension per unit of weight among the cables
  (the distribution that makes it least);
* **force closure**: tensions of at least 1 (per unit of the largest) that cancel, ``Aᵀ t =
  0``: then the cables can be pulled taut against any load, in any direction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..diagnostics import SourceError
from ..ir import Program
from ..runtime.kinematics import Kinematics


@dataclass(frozen=True)
class CableStatics:
    cables: list[str]  # the cable actuators
    holds_weight: bool
    peak_tension: float | None  # largest cable tension per unit of weight, where held
    force_closure: bool


def owner(p) -> str:
    """The component a parameter belongs to (``C1`` of ``C1.length``)."""
    return p.name[: -len(p.local) - 1]


def cable_actuators(variables, components) -> list:
    """The actuated parameters (Params) that are cable lengths (``variables``: the model's,
    ``components``: the program's, by name)."""
    return [p for p in variables if p.role == "actuated" and _pulls_only(components.get(owner(p)))]


def _pulls_only(component) -> bool:
    """Whether ``component``'s actuator can only pull (its kind's ``pulls_only``: a cable)."""
    from ..kinds import kind_of

    kind = kind_of(getattr(component, "kind", ""))
    return kind is not None and kind.pulls_only


def statics_at(kin: Kinematics, x: np.ndarray, cables: list[str]) -> CableStatics:
    """The statics of configuration ``x`` (see the module docstring)."""
    return _statics(kin, kin.actuator_jacobian(x), cables)


def _statics(kin: Kinematics, V: np.ndarray, cables: list[str]) -> CableStatics:
    """The statics where the actuator Jacobian (``actuator_jacobian``) is ``V``."""
    from scipy.optimize import linprog

    J = V[kin.task_rows]
    A = np.linalg.pinv(J, rcond=1e-10)  # actuators x task: rates per twist
    m, n = A.shape
    names = [kin.names[i] for i in kin.actuated]
    pulls = np.array([name in cables for name in names])
    weight = np.zeros(n)
    weight[2] = -1.0
    # Weight: minimise the largest cable tension tau, with A^T t = w, 0 <= t_i <= tau.
    c = np.zeros(m + 1)
    c[-1] = 1.0
    rows = np.hstack([np.eye(m)[pulls], -np.ones((int(pulls.sum()), 1))])  # t_i - tau <= 0
    bounds = [(0.0, None) if p else (None, None) for p in pulls] + [(0.0, None)]
    held = linprog(
        c,
        A_ub=rows,
        b_ub=np.zeros(len(rows)),
        A_eq=np.hstack([A.T, np.zeros((n, 1))]),
        b_eq=weight,
        bounds=bounds,
        method="highs",
    )
    # Positive tensions that cancel, and cables that span every load (else some direction
    # is not held at all: a singular pose, or too few cables).
    closure = linprog(
        np.zeros(m),
        A_eq=A.T,
        b_eq=np.zeros(n),
        bounds=[(1.0, None) if p else (None, None) for p in pulls],
        method="highs",
    )
    holds = bool(held.status == 0)
    return CableStatics(
        cables=list(cables),
        holds_weight=holds,
        peak_tension=float(held.x[-1]) if holds else None,
        force_closure=bool(closure.status == 0)
        and bool(pulls.any())
        and int(np.linalg.matrix_rank(A, tol=1e-9)) == n,
    )


def summary_line(s: CableStatics) -> str:
    """One line for ``mperlc check``."""
    if s.holds_weight:
        weight = f"hold its weight at home (the most loaded cable pulls {s.peak_tension:.3g} x it)"
    else:
        weight = "cannot hold its weight at home (some cable would have to push)"
    closure = (
        "taut against any load (force closure)"
        if s.force_closure
        else "not taut against every load (no force closure)"
    )
    return f"  cables ({len(s.cables)}): {weight}; {closure}"


def cables_at_home(
    program: Program, variables, kin: Kinematics, home: np.ndarray
) -> tuple[CableStatics | None, tuple[SourceError, ...]]:
    """The cables' statics at home (None without cables) and a warning where they cannot
    hold the end effector's weight."""
    cables = cable_actuators(variables, program.components)
    if not cables:
        return None, ()
    found = statics_at(kin, home, [p.name for p in cables])
    if found.holds_weight:
        return found, ()
    first = program.components[owner(cables[0])]
    warning = SourceError(
        "the cables cannot hold the end effector's weight at home: some cable would have to push",
        first.span,
        severity="warning",
    )
    return found, (warning,)


# Cable statics are two linear programs a point: a sample of the reached map points.
CABLE_SAMPLE = 100


def cable_workspace(kin: Kinematics, cables: list[str], configurations: list) -> dict:
    """The share of the map's reached points (an even sample of at most ``CABLE_SAMPLE``)
    where the cables hold the end effector's weight, and where they are force closed (None
    where no point was reached)."""
    reached = [x for x in configurations if x is not None]
    if len(reached) > CABLE_SAMPLE:
        reached = [reached[i] for i in np.linspace(0, len(reached) - 1, CABLE_SAMPLE, dtype=int)]
    found = [_statics(kin, V, cables) for V in actuator_jacobians(kin, np.array(reached))]
    n = len(found)
    return {
        "points": n,
        "holds_weight": sum(s.holds_weight for s in found) / n if n else None,
        "force_closure": sum(s.force_closure for s in found) / n if n else None,
    }


def actuator_jacobians(kin: Kinematics, X: np.ndarray) -> list[np.ndarray]:
    """``kin.actuator_jacobian`` at every row of ``X`` (B, n): the frames evaluated for the
    whole batch at once (one call per frame, not per frame and point), the small algebra
    per point with the same calls (``velocity_map``)."""
    if X.shape[0] == 0:
        return []
    out = [kin.velocity_map(*blocks) for blocks in _split_many(kin, X, angular=True)]
    if kin.balls.size and kin.task_rows.size < 6:  # as ``actuator_jacobian``: the free rows
        free = np.setdiff1d(np.arange(6), kin.task_rows)
        for V, blocks in zip(out, _split_many(kin, X, angular=False)):
            V[free] = kin.velocity_map(*blocks)[free]
    return out


def _split_many(kin: Kinematics, X: np.ndarray, angular: bool):
    """``kin.split_jacobians`` of every row of ``X``, one tuple of four blocks per row."""
    poses, jacs = kin.evaluate(X)
    if angular:
        jacs = kin.angular_rates(jacs)
    E = jacs[kin.ee]
    if kin.closures:
        G = np.concatenate([c.residual(poses, jacs)[1] for c in kin.closures], axis=1)
    else:
        G = np.zeros((X.shape[0], 0, kin.n))
    a, p = kin.actuated, kin.passive
    return [(e[:, a], e[:, p], g[:, a], g[:, p]) for e, g in zip(E, G)]
