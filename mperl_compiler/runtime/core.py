"""The names ``runtime/core.py`` held before the runtime was split by job, for the other
branches' imports until they are merged (the lead removes this file then).  Import from the
modules themselves: ``errors``, ``se3``, ``frames``, ``lm``, ``singularity``, ``kinematics``.
Not inlined into generated controllers."""

from .assembly import FOLLOW_TOL, SAME_POSE, continuation
from .errors import (
    ArgumentError,
    AssemblyError,
    LimitError,
    MperlError,
    ParameterError,
    SingularityError,
    Unreachable,
)
from .frames import Closure, KinematicFrame, task_residual
from .inverse import NEAR, OTHER_MODE_TRIES
from .kinematics import Kinematics
from .lm import MAX_STEP, solve_least_squares
from .se3 import ROT, TRANS, axis_angle_matrix, log_error, pose_matrix, rotvec, rpy_matrix
from .singularity import null_space

__all__ = [
    "FOLLOW_TOL",
    "MAX_STEP",
    "NEAR",
    "OTHER_MODE_TRIES",
    "ROT",
    "SAME_POSE",
    "TRANS",
    "ArgumentError",
    "AssemblyError",
    "Closure",
    "KinematicFrame",
    "Kinematics",
    "LimitError",
    "MperlError",
    "ParameterError",
    "SingularityError",
    "Unreachable",
    "axis_angle_matrix",
    "continuation",
    "log_error",
    "null_space",
    "pose_matrix",
    "rotvec",
    "rpy_matrix",
    "solve_least_squares",
    "task_residual",
]
