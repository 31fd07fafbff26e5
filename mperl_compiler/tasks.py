"""The end effector's task: the motions its motors control, as rows of its world twist.

A task is a subset of ``x y z roll pitch yaw`` -- the rows ``vx vy vz wx wy wz`` of the end
effector's twist (its origin's velocity and its angular velocity, world frame), as
``robot.jacobian`` orders them.  A positioning robot's is ``x, y, z``, a six-joint arm's all
six, a 3-PRS tripod's ``z, roll, pitch`` (its x, y and yaw follow from those: parasitic).
``analysis/task.py`` chooses it from the structure, or checks the one the source names with
``EndEffector(X, task=(z, roll, pitch))``; the distance to a singularity is measured in it.
Standard library only: the front end reads the names.
"""

from __future__ import annotations

from .diagnostics import SourceError, did_you_mean
from .frontend import ast

ROW_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")
# Words for whole tasks: `task=position`, `task=pose`.
WHOLE = {"position": ("x", "y", "z"), "pose": ROW_NAMES}
USAGE = "task=(z, roll, pitch): names among x, y, z, roll, pitch, yaw (or task=position, pose)"


def task_names(keyword: ast.Keyword) -> tuple[str, ...]:
    """The row names ``task=`` gives, in row order, checked (each a known name, once)."""
    node = keyword.value
    items = node.items if isinstance(node, ast.Tuple) else [node]
    names: list[str] = []
    for item in items:
        if not isinstance(item, ast.Name):
            raise SourceError(f"a task is named, not computed: {USAGE}", item.span)
        if item.id in WHOLE and len(items) == 1:
            return WHOLE[item.id]
        if item.id not in ROW_NAMES:
            hint = did_you_mean(item.id, ROW_NAMES + tuple(WHOLE))
            raise SourceError(f"'{item.id}' is no motion of a task{hint}; {USAGE}", item.span)
        if item.id in names:
            raise SourceError(f"'{item.id}' is named twice in the task", item.span)
        names.append(item.id)
    if not names:
        raise SourceError(f"the task names no motion: {USAGE}", keyword.span)
    return tuple(sorted(names, key=ROW_NAMES.index))


def rows_of(names: tuple[str, ...]) -> tuple[int, ...]:
    """The twist rows of the task named ``names``."""
    return tuple(ROW_NAMES.index(n) for n in names)


def describe(rows) -> str:
    """``z, roll, pitch`` for rows ``(2, 3, 4)``."""
    return ", ".join(ROW_NAMES[int(r)] for r in rows)
