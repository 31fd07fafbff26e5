"""The end effector's task from the structure (issue 21, item 2): a 3-PRS tripod's slides
control its platform's z, roll and pitch (x, y and yaw follow), so that is its task, and its
distance to a singularity is measured there; ``EndEffector(X, task=(...))`` names a task, and
a task the motors cannot control is an error at the argument."""

from __future__ import annotations

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.analysis.summary import summary_text
from mperl_compiler.diagnostics import SourceError, SourceErrors, render
from mperl_compiler.frontend import load

from .robots import import_controller

# The parallel branch's tests/other_robots/tripod_3prs.mperl, written here so this test
# stands alone: vertical slides 120 degrees apart, tangential hinges, rods, balls.
TRIPOD = """
Top = Link()
Leg1 = Prismatic(z in (0.05, 0.6), actuated) -> Revolute(pitch) -> Beam(length=0.3) -> Spherical() -> Link(x=-0.12) -> Top
Leg2 = Prismatic(z in (0.05, 0.6), actuated) -> Revolute(pitch) -> Beam(length=0.3) -> Spherical() -> Link(x=-0.12, yaw=-2*pi/3) -> Top
Leg3 = Prismatic(z in (0.05, 0.6), actuated) -> Revolute(pitch) -> Beam(length=0.3) -> Spherical() -> Link(x=-0.12, yaw=2*pi/3) -> Top
Anchor(Leg1.head, (0.35, 0, 0), rpy=(0, 0, pi))
Anchor(Leg2.head, (0.35*cos(2*pi/3), 0.35*sin(2*pi/3), 0), rpy=(0, 0, 2*pi/3 + pi))
Anchor(Leg3.head, (0.35*cos(2*pi/3), -0.35*sin(2*pi/3), 0), rpy=(0, 0, -2*pi/3 + pi))
EndEffector(Top)
Home(Top, (0, 0, 0.45), rpy=(0, 0, 0))
"""
SLIDES = ("Leg1.Prismatic1.z", "Leg2.Prismatic1.z", "Leg3.Prismatic1.z")


@pytest.fixture(scope="module")
def tripod(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tripod")
    path = folder / "tripod.mperl"
    path.write_text(TRIPOD)
    a = pipeline.analyse(load(str(path)), {})
    return a, import_controller(a, str(folder), "task").Robot()


def _rotation_vector(R: np.ndarray) -> np.ndarray:
    """The axis times the angle of rotation ``R`` (small angles)."""
    return 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])


def finite_difference_jacobian(robot, q: dict, h: float = 1e-6) -> np.ndarray:
    """The platform's twist per slide rate by central differences of ``forward`` (rows vx vy
    vz wx wy wz, world frame): independent of the controller's velocity map."""
    J = np.zeros((6, len(SLIDES)))
    for k, name in enumerate(SLIDES):
        up = robot.forward({**q, name: q[name] + h})
        down = robot.forward({**q, name: q[name] - h})
        J[:3, k] = (up[:3, 3] - down[:3, 3]) / (2 * h)
        J[3:, k] = _rotation_vector(up[:3, :3] @ down[:3, :3].T) / (2 * h)
    return J


def test_the_task_is_z_roll_pitch(tripod):
    a, _ = tripod
    assert a.runtime["task_rows"] == [2, 3, 4]
    assert "end effector: Top (position target; task z, roll, pitch)" in summary_text(a)


def test_the_position_rows_lose_a_motion_at_home_and_the_task_rows_do_not(tripod):
    """Why the position is not its task: by finite differences of forward, at the level home
    the slides move the platform's x and y not at all (to first order)."""
    _, robot = tripod
    q = dict(robot.configuration)
    J = finite_difference_jacobian(robot, q)
    position = np.linalg.svd(J[:3], compute_uv=False)
    task = np.linalg.svd(J[[2, 3, 4]], compute_uv=False)
    assert position[-1] < 1e-6 * position[0]
    assert task[-1] > 0.1  # (m/m for z, rad/m for the turns)


def test_min_singular_value_is_positive_at_home_and_bounded_by_the_task_jacobian(tripod):
    _, robot = tripod
    msv = robot.min_singular_value()
    assert msv > 1e-2  # was 1e-14 with the position task
    q = dict(robot.configuration)
    J = finite_difference_jacobian(robot, q)[[2, 3, 4]]
    # the task Jacobian's least singular value bounds it (the constraints' may be smaller)
    assert msv <= np.linalg.svd(J, compute_uv=False)[-1] * (1 + 1e-4)


def test_a_level_lift_from_home_is_a_valid_trajectory(tripod):
    _, robot = tripod
    path = robot.trajectory([(0, 0, 0.45), (0, 0, 0.52)], steps=8)
    assert len(path) == 8
    for values in path:
        pose = robot.forward(values)
        assert abs(pose[0, 3]) < 1e-6 and abs(pose[1, 3]) < 1e-6
    last = robot.forward(path[-1])
    assert last[2, 3] == pytest.approx(0.52, abs=1e-6)
    slides = [path[-1][n] for n in SLIDES]
    assert max(slides) - min(slides) < 1e-3  # (level to about 1e-4: see the report)


def _program(source: str):
    return load("robot.mperl", source)


def _analysis_error(source: str) -> str:
    with pytest.raises((SourceError, SourceErrors)) as info:
        pipeline.analyse(_program(source), {})
    error = info.value.errors[0] if isinstance(info.value, SourceErrors) else info.value
    return render(error, source, "robot.mperl")


def test_the_source_names_the_task(tmp_path):
    source = TRIPOD.replace("EndEffector(Top)", "EndEffector(Top, task=(pitch, z, roll))")
    program = _program(source)
    assert program.task == ("z", "roll", "pitch")  # in row order
    a = pipeline.analyse(program, {})
    assert a.runtime["task_rows"] == [2, 3, 4]
    assert "(position target; task z, roll, pitch as the source names it)" in summary_text(a)


ARM = """
R1 = Revolute(yaw in (-3, 3), actuated)
R2 = Revolute(pitch in (-2, 2), actuated)
R3 = Revolute(pitch in (-2.5, 2.5), actuated)
Arm = R1 -> Link(z=0.1) -> R2 -> Beam(length=0.3) -> R3 -> Beam(length=0.25)
Anchor(R1, (0, 0, 0))
EndEffector(Arm.tail{task})
"""


def test_a_spatial_three_joint_arm_keeps_the_position():
    a = pipeline.analyse(_program(ARM.format(task="")), {})
    assert a.runtime["task_rows"] == [0, 1, 2]


@pytest.mark.parametrize(
    "task, message, column",
    [
        ("(x, y, z, roll)", "the motors move the end effector in 3 directions", 23),
        ("(x, y)", "name 3 motions (or x, y, z for a positioning task)", 23),
        ("(x, y, up)", "'up' is no motion of a task", 35),
        ("(z, z, x)", "'z' is named twice", 32),
        ("(x, y, 1)", "a task is named, not computed", 35),
    ],
)
def test_bad_tasks_are_errors_at_the_argument(task, message, column):
    source = ARM.format(task=f", task={task}")
    text = _analysis_error(source)
    assert text.startswith(f"robot.mperl:7:{column}: error: "), text
    assert message in text
    assert "^" in text.splitlines()[2]


def test_a_task_the_motors_do_not_control_is_an_error():
    # A Cartesian robot never turns: roll is no motion of it.
    text = _analysis_error(
        "R1 = Prismatic(x in (0, 1), actuated)\nR2 = Prismatic(y in (0, 1), actuated)\n"
        "R3 = Prismatic(z in (0, 1), actuated)\nArm = R1 -> R2 -> R3\nAnchor(R1, (0, 0, 0))\n"
        "EndEffector(Arm.tail, task=(x, y, roll))\n"
    )
    assert text.startswith("robot.mperl:6:23: error: the motors do not control x, y, roll"), text
    assert "the structure's task is x, y, z" in text


FIVE = """
J1 = Revolute(yaw in (-3, 3), actuated)
J2 = Revolute(pitch in (-2, 2), actuated)
J3 = Revolute(pitch in (-2.5, 2.5), actuated)
J4 = Revolute(pitch in (-2, 2), actuated)
J5 = Revolute(roll in (-3, 3), actuated)
Arm = J1 -> Link(z=0.1) -> J2 -> Beam(length=0.3) -> J3 -> Beam(length=0.25) -> J4 -> Beam(length=0.05) -> J5 -> Beam(length=0.08)
Anchor(J1, (0, 0, 0))
EndEffector(Arm.tail{task})
"""


def test_a_five_joint_arm_can_be_asked_for_its_position(tmp_path):
    """A 5-joint arm's task is its whole pose (five of six motions); `task=position` makes
    it a positioning arm: point targets, its singularities measured in x, y, z."""
    whole = pipeline.analyse(_program(FIVE.format(task="")), {})
    assert whole.runtime["task_rows"] == [0, 1, 2, 3, 4, 5]
    a = pipeline.analyse(_program(FIVE.format(task=", task=position")), {})
    assert a.runtime["task_rows"] == [0, 1, 2]
    assert "(position target; task x, y, z as the source names it)" in summary_text(a)
    robot = import_controller(a, str(tmp_path), "task").Robot()
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = {n: rng.uniform(*robot.limits[n]) * 0.6 for n in robot.actuators}
        target = robot.forward(q)[:3, 3]
        found = robot.inverse(tuple(target))
        np.testing.assert_allclose(robot.forward(found)[:3, 3], target, atol=1e-7)
