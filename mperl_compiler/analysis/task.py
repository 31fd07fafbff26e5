"""The end effector's task from the structure: the rows of its twist its motors control.

The motors' motions are the range of the velocity map ``J`` (actuator rates to the end
effector's twist, ``runtime/singularity.py``), angular rows scaled by the robot's own length
so metres and radians weigh alike.  With ``U`` an orthonormal basis of that range, the rows
``S`` of a task see it fully where ``U[S]`` keeps every direction: its least singular value,
between 0 and 1, says how well.  A 3-PRS's slides move its platform in z, roll and pitch (its
x, y and yaw follow, to second order at a level home): the position rows see one direction
of three there (0), the rows z, roll, pitch all of them (1).

The mobility analysis's task (position, or the whole pose) is kept unless a task of as many
rows as the robot has freedoms sees the motions at least three times better over the
workspace (the median over home and configurations spread over the joints' ranges: near
home alone, a stretched arm's boundary singularity looks like a tripod's parasitic motion).  A source may name its task, ``EndEffector(X,
task=(z, roll, pitch))``; it is checked here against the same measure.
"""

from __future__ import annotations

from dataclasses import replace
from itertools import combinations

import numpy as np

from ..diagnostics import SourceError
from ..ir import Program
from ..model.controller_model import TaskSettings
from ..runtime.kinematics import Kinematics
from ..tasks import ROW_NAMES, describe, rows_of
from .home import assembled_near
from .mobility import Mobility

BETTER = 3.0  # how much better a chosen task must see the motions than the mobility's
SPREAD, SAMPLES = 0.6, 6  # configurations over the workspace (fractions of each range)
LOST = 1e-6  # rows seeing less of a motion than this at home lose it (by symmetry)
CONTROLLED = 1e-3  # a named task seeing the motions less than this is not controlled


def choose_task(
    program: Program, kin: Kinematics, home: np.ndarray, mobility: Mobility, settings
) -> TaskSettings:
    """``settings`` with the task rows the structure (or the source) says."""
    dof = int(mobility.dof)
    if program.task is not None:
        bases = _motion_bases(kin, home, dof)
        return replace(settings, task_rows=_named_task(program, bases, dof)) if bases else settings
    # Only a positioning task of three freedoms can see the motors' motions worse than
    # another (the whole pose sees them all; fewer freedoms are a planar robot's).
    if mobility.task != "position" or dof != 3 or mobility.underactuated:
        return settings
    at_home = _motion_bases(kin, home, dof, samples=0)
    if at_home and _seen(at_home, settings.task_rows, dof) >= 1.0 / BETTER:
        return settings  # it sees them well at home: no need to look further (a delta)
    bases = _motion_bases(kin, home, dof)
    if not bases:
        return settings
    best = max(combinations(range(6), dof), key=lambda rows: _seen(bases, rows, dof))
    if _replaces(bases, at_home, settings.task_rows, best, dof):
        return replace(settings, task_rows=tuple(best))
    return settings


def _replaces(bases: list, at_home: list, rows, best, dof: int) -> bool:
    """Whether the rows ``best`` are the task rather than ``rows``: they see the motions at
    least ``BETTER`` times better over the workspace, or no worse where ``rows`` lose a
    motion at home (``_lost_at_home``)."""
    seen, now = _seen(bases, best, dof), _seen(bases, rows, dof)
    lost = _lost_at_home(at_home, rows, best, dof)
    return seen >= BETTER * max(now, 1e-12) or (lost and seen >= now)


def _lost_at_home(at_home: list[np.ndarray], rows, best, dof: int) -> bool:
    """Whether the rows ``rows`` lose a motion at home (see none of it: a 3-PRS's parasitic
    x and y are of second order at its level home) where the rows ``best`` see every motion
    well.  Then ``best`` is the task wherever it sees the motions over the workspace no
    worse than ``rows`` (a 3-PRS with radial slides: its parasitic x, y grow to first order
    with the tilt, so ``rows`` see half as much there, not a third); a stretched arm's
    boundary singularity at home is no such loss, as ``best`` sees worse away from it."""
    return bool(at_home) and (
        _seen(at_home, rows, dof) < LOST and _seen(at_home, best, dof) >= 1.0 / BETTER
    )


def _named_task(program: Program, bases: list[np.ndarray], dof: int) -> tuple[int, ...]:
    """The task the source names, checked: no more motions than the motors give, and each
    controlled (a positioning task of a robot with more freedoms is one)."""
    rows = rows_of(program.task or ())
    names = describe(rows)
    if len(rows) > dof:
        raise SourceError(
            f"the motors move the end effector in {dof} direction{'s' * (dof != 1)}: a task"
            f" of {len(rows)} ({names}) cannot be controlled",
            program.task_span,
        )
    if len(rows) < dof and rows != (0, 1, 2):
        raise SourceError(
            f"the robot has {dof} end-effector freedoms: name {dof} motions (or x, y, z for"
            f" a positioning task), not {len(rows)} ({names})",
            program.task_span,
        )
    seen = _seen(bases, rows, len(rows))
    if seen < CONTROLLED:
        raise SourceError(
            f"the motors do not control {names} independently (near home they see"
            f" {seen:.2g} of it); the structure's task is {_best_names(bases, dof)}",
            program.task_span,
        )
    return rows


def _best_names(bases: list[np.ndarray], dof: int) -> str:
    best = max(combinations(range(6), dof), key=lambda rows: _seen(bases, rows, dof))
    return describe(best)


def _motion_bases(
    kin: Kinematics, home: np.ndarray, dof: int, samples: int = SAMPLES
) -> list[np.ndarray]:
    """An orthonormal basis (6 x dof) of the motors' motions at home and at assembled
    configurations spread over the workspace; angular rows scaled to the position rows'
    size."""
    spread = assembled_near(kin, home, count=samples, spread=SPREAD, seed=3) if samples else []
    out = []
    for x in [home, *spread]:
        try:
            J = kin.actuator_jacobian(x)[:, kin.task_actuators]
        except (np.linalg.LinAlgError, ValueError):
            continue
        if not np.all(np.isfinite(J)):
            continue
        lin, ang = np.linalg.norm(J[:3]), np.linalg.norm(J[3:])
        J = J.copy()
        if ang <= 1e-9 * lin:
            J[3:] = 0.0  # it never turns (a delta): rounding, not a motion
        elif lin <= 1e-9 * ang:
            J[:3] = 0.0
        else:
            J[3:] *= lin / ang  # metres and radians weigh alike
        U, s, _ = np.linalg.svd(J, full_matrices=False)
        if s.size < dof or s[dof - 1] <= 1e-9 * max(s[0], 1e-300):
            continue  # singular here: says nothing of the task
        out.append(U[:, :dof])
    return out


def _seen(bases: list[np.ndarray], rows, k: int) -> float:
    """How well the rows ``rows`` see the motions: the median over the samples of the
    ``k``-th singular value of the basis' rows (1: fully, 0: one motion unseen)."""
    values = []
    for U in bases:
        s = np.linalg.svd(U[list(rows)], compute_uv=False)
        values.append(float(s[k - 1]) if s.size >= k else 0.0)
    return float(np.median(values)) if values else 0.0


__all__ = ["ROW_NAMES", "choose_task"]
