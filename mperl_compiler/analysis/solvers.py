"""Which closed-form solvers the controller uses (the recognisers are ``model/closed_form.py``
and ``model/analytic6r.py``; each needs the kinematic core alone, except what the mobility
and a few assembled samples decide):

1. before the mobility: distance legs, else point legs; a UR-type arm;
2. after it: point legs only for a position task (they say nothing of an orientation), crank
   legs only where neither leg kind applies and the platform keeps its orientation.

Each recogniser is linear in the number of frames and their motions.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..model.analytic6r import ur_arm
from ..model.closed_form import (
    CrankLegs,
    carriage_legs,
    crank_legs,
    distance_legs,
    point_legs,
    rod_legs,
)
from ..model.controller_model import ClosedForms, KinematicCore, TaskSettings
from ..runtime.kinematics import Kinematics
from .home import assembled_near
from .mobility import Mobility


def recognise(core: KinematicCore) -> ClosedForms:
    """The closed forms that follow from the kinematic core alone."""
    legs = distance_legs(core)
    points = point_legs(core) if legs is None else None
    return ClosedForms(legs=legs, points=points, ur_arm=ur_arm(core))


def settle(
    core: KinematicCore, forms: ClosedForms, mobility: Mobility, kin: Kinematics, home
) -> ClosedForms:
    """The closed forms kept once the task is known (``kin``: the provisional solver,
    ``home``: a first home configuration)."""
    if forms.points is not None and mobility.task != "position":
        # The point's legs say nothing of a pose task's orientation.
        forms = dataclasses.replace(forms, points=None)
    if forms.legs is not None or forms.points is not None:
        return forms
    carriage = carriage_legs(core)  # distance legs on a carriage of passive joints
    if carriage is not None:
        return dataclasses.replace(forms, carriage=carriage)
    cranks = crank_legs(core)
    if cranks is not None and platform_keeps_orientation(kin, home, cranks):
        return dataclasses.replace(forms, cranks=cranks)
    rods = rod_legs(core)  # cranks or carriages with rods to a platform that may turn
    return forms if rods is None else dataclasses.replace(forms, rods=rods)


def task_settings(mobility: Mobility) -> TaskSettings:
    return TaskSettings(
        task_rows=(0, 1, 2) if mobility.task == "position" else (0, 1, 2, 3, 4, 5),
        idle=mobility.msv_idle,
        redundant_actuation=mobility.redundantly_actuated,
        underactuated=mobility.underactuated,
        dof=mobility.dof,
    )


def solver_data(
    core: KinematicCore,
    tools: tuple[str, ...],
    forms: ClosedForms,
    settings: TaskSettings | None = None,
) -> dict:
    """What a runtime ``Kinematics`` reads, before the controller's model is complete."""
    extra: dict = {"tools": list(tools)}
    extra.update((key, spec.to_dict()) for key, spec in forms.items())
    if forms.cranks is not None:
        extra["cranks"] = forms.cranks.to_dict()
    if forms.rods is not None:
        extra["rods"] = forms.rods.to_dict()
    if settings is not None:
        extra.update(
            task_rows=list(settings.task_rows),
            idle=settings.idle,
            redundant_actuation=settings.redundant_actuation,
            underactuated=settings.underactuated,
            dof=settings.dof,
        )
    return core.to_dict(**extra)


def platform_keeps_orientation(kin: Kinematics, home: np.ndarray, cranks: CrankLegs) -> bool:
    """Whether crank legs' forward kinematics (Newton on the platform position alone) holds:
    their rods all end at the platform origin, or the platform never turns -- checked on
    assembled configurations spread around home (a delta's parallelograms keep it level)."""
    if not any(np.any(np.abs(leg.point) > 1e-12) for leg in cranks.legs):
        return True
    R0 = kin.pose(home)[:3, :3]
    samples = assembled_near(kin, home, count=6, spread=0.1, seed=2)
    if any(np.max(np.abs(kin.pose(x)[:3, :3] - R0)) > 1e-8 for x in samples):
        return False
    return len(samples) >= 3  # too few assembled samples to tell: keep the numeric solver
