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
    for values in path:  # level all the way: the slides equal, the platform not turned
        slides = [values[n] for n in SLIDES]
        assert max(slides) - min(slides) < 1e-10  # (was 1e-4: solved in x, y, z)
        assert (
            np.abs(robot.forward(values)[:3, :3] - np.eye(3)).max() < 1e-9
        )  # (forward: to its assembly tolerance)


def test_a_point_target_is_solved_in_the_task(tripod):
    """A point straight above the centre is reached level (z given, the turns kept): one
    answer, the slides equal -- not one of the tilts whose parasitic x, y also pass it."""
    _, robot = tripod
    for z in (0.35, 0.45, 0.55):
        q = robot.inverse((0.0, 0.0, z))
        slides = [q[n] for n in SLIDES]
        assert max(slides) - min(slides) < 1e-12
        # by hand: each rod spans 0.35 - 0.12 = 0.23 m across, so it rises sqrt(0.3² - 0.23²)
        assert slides[0] == pytest.approx(z - np.sqrt(0.3**2 - 0.23**2), abs=1e-12)


# ---------------------------------------------------------------- known singularities
R_COLUMN, R_PLATFORM, ROD = 0.35, 0.12, 0.3


def tripod_tilted(theta: float, h: float = 0.45):
    """The tripod's pose and slides turned by ``theta`` about the y axis (ball 1, on +x,
    rising), worked out by hand: balls 2 and 3 stay in their legs' planes only if the centre
    shifts by c = r (cos θ - 1) / 2 along x, which puts ball 1 at r (3 cos θ - 1) / 2 from
    the axis and balls 2, 3 at r; each slide sits below its ball by the rod's rise."""
    r, c, s = R_PLATFORM, np.cos(theta), np.sin(theta)
    T = np.eye(4)
    T[:3, :3] = [[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]]
    T[:3, 3] = (r * (c - 1) / 2, 0.0, h)
    rise = [
        np.sqrt(max(ROD**2 - (R_COLUMN - r * (3 * c - 1) / 2) ** 2, 0.0)),
        np.sqrt(ROD**2 - (R_COLUMN - r) ** 2),
    ]
    slides = (h + r * s - rise[0], h - r * s / 2 - rise[1], h - r * s / 2 - rise[1])
    return T, dict(zip(SLIDES, slides))


def constraint_wrenches(theta: float) -> np.ndarray:
    """The six lines of force by which the legs hold the tripod's platform turned by
    ``theta`` (``tripod_tilted``), as Plücker rows (direction, moment about the origin):
    each rod's line through its ball, and its hinge's reaction normal to the leg's plane
    through the ball.  The platform is locked while they span every wrench: where the 6x6
    matrix is singular, it moves with the motors held (a direct, type-2 singularity)."""
    T, q = tripod_tilted(theta)
    rows = []
    for k, angle in enumerate((0.0, 2 * np.pi / 3, -2 * np.pi / 3)):
        u = np.array([np.cos(angle), np.sin(angle), 0.0])
        t = np.array([-np.sin(angle), np.cos(angle), 0.0])
        ball = T[:3, :3] @ (R_PLATFORM * u) + T[:3, 3]
        hinge = R_COLUMN * u + (0.0, 0.0, q[SLIDES[k]])
        rod = (ball - hinge) / np.linalg.norm(ball - hinge)
        rows += [np.r_[rod, np.cross(ball, rod)], np.r_[t, np.cross(ball, t)]]
    return np.array(rows)


def test_min_singular_value_vanishes_at_the_direct_singularity(tripod):
    """Tilting the tripod about y (``tripod_tilted``, by hand), the legs' wrench matrix
    (``constraint_wrenches``, by hand) turns singular at some θ†, found here by bisection on
    its determinant.  Stepping the motors towards it, forward gives the poses worked out by
    hand, and the distance to a singularity falls to 0 there, from 0.04 at home."""
    _, robot = tripod
    robot = type(robot)(collisions=False)
    lo, hi = 0.0, 1.2
    sign = np.sign(np.linalg.det(constraint_wrenches(lo)))
    assert np.sign(np.linalg.det(constraint_wrenches(hi))) == -sign
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (
            (mid, hi) if np.sign(np.linalg.det(constraint_wrenches(mid))) == sign else (lo, mid)
        )
    singular = lo
    thetas = np.r_[np.linspace(0.0, 0.98, 20), 1 - np.geomspace(1e-2, 1e-7, 11)] * singular
    msv = []
    for theta in thetas:
        T, q = tripod_tilted(theta)
        np.testing.assert_allclose(robot.actuate(q), T, atol=1e-8)
        msv.append(robot.min_singular_value())
    assert msv[0] > 1e-2 and msv[10] > 1e-2
    assert msv[-1] < 1e-5 * msv[0], msv[-4:]
    # it vanishes as the distance to θ† does (a simple root), not just somewhere near
    assert msv[-1] / msv[-3] == pytest.approx(0.1, rel=0.2)


RADIAL = """
Top = Link()
Leg1 = Prismatic(x in (0, 0.3), actuated) -> Revolute(pitch) -> Beam(length=0.3) -> Spherical() -> Link(x=-0.12) -> Top
Leg2 = Prismatic(x in (0, 0.3), actuated) -> Revolute(pitch) -> Beam(length=0.3) -> Spherical() -> Link(x=-0.12, yaw=-2*pi/3) -> Top
Leg3 = Prismatic(x in (0, 0.3), actuated) -> Revolute(pitch) -> Beam(length=0.3) -> Spherical() -> Link(x=-0.12, yaw=2*pi/3) -> Top
Anchor(Leg1.head, (0.35, 0, 0), rpy=(0, 0, pi))
Anchor(Leg2.head, (0.35*cos(2*pi/3), 0.35*sin(2*pi/3), 0), rpy=(0, 0, 2*pi/3 + pi))
Anchor(Leg3.head, (0.35*cos(2*pi/3), -0.35*sin(2*pi/3), 0), rpy=(0, 0, -2*pi/3 + pi))
EndEffector(Top)
Home(Top, (0, 0, 0.3*sin(pi/4)), rpy=(0, 0, 0))
"""
RADIAL_SLIDES = ("Leg1.Prismatic1.x", "Leg2.Prismatic1.x", "Leg3.Prismatic1.x")


@pytest.fixture(scope="module")
def radial(tmp_path_factory):
    """A platform of this file's own: a 3-PRS whose slides are horizontal and radial (they
    move the hinges in towards the centre), rods at 45 degrees at home.  Its parasitic x and
    y grow to first order with the tilt (unlike the vertical tripod's), so the position rows
    see half its motions over the workspace -- and none of two of them at home."""
    folder = tmp_path_factory.mktemp("radial")
    path = folder / "radial_3prs.mperl"
    path.write_text(RADIAL)
    a = pipeline.analyse(load(str(path)), {})
    return path, a, import_controller(a, str(folder), "radial").Robot(collisions=False)


def test_the_radial_platform_task_is_reported_by_check(radial, capsys):
    from mperl_compiler import cli

    path, a, _ = radial
    assert a.runtime["task_rows"] == [2, 3, 4]
    assert cli.main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    assert "end effector: Top (position target; task z, roll, pitch)" in out


def test_the_radial_platform_is_well_conditioned_at_home_and_singular_with_rods_upright(radial):
    """Its inverse singularity, by hand: a rod standing upright is perpendicular to its
    slide, so at slides 0.35 - 0.12 = 0.23 (the hinges under the balls) the platform stands
    level at 0.3 and no slide moves it to first order (the motors step towards it: at it the
    follower refuses, and 1e-6 before it too: the distance is taken down to 1e-5)."""
    _, _, robot = radial
    home = robot.min_singular_value()
    assert home > 1e-2
    J = finite_difference_jacobian_of(robot, dict(robot.configuration), RADIAL_SLIDES)
    assert home <= np.linalg.svd(J[[2, 3, 4]], compute_uv=False)[-1] * (1 + 1e-4)
    start = robot.configuration[RADIAL_SLIDES[0]]
    msv = []
    for s in np.r_[np.linspace(start, 0.22, 10), 0.23 - np.geomspace(1e-2, 1e-5, 7)]:
        T = robot.actuate(dict.fromkeys(RADIAL_SLIDES, float(s)))
        level = np.eye(4)
        level[2, 3] = np.sqrt(ROD**2 - (R_COLUMN - s - R_PLATFORM) ** 2)
        np.testing.assert_allclose(T, level, atol=1e-9)
        msv.append(robot.min_singular_value())
    assert msv[-1] < 1e-3 * home, msv[-4:]  # (1e-5 m from it: 1.9e-5)
    assert msv[-1] / msv[-3] == pytest.approx(0.1, rel=0.2)  # as the distance to 0.23


def test_the_radial_platform_lifts_level_and_takes_points_in_its_task(radial):
    _, _, robot = radial
    robot = type(robot)(collisions=False)
    h0 = robot.forward(robot.configuration)[2, 3]
    path = robot.trajectory([(0, 0, h0), (0, 0, 0.27)], steps=10)
    for values in path:
        slides = [values[n] for n in RADIAL_SLIDES]
        assert max(slides) - min(slides) < 1e-10
        assert (
            np.abs(robot.forward(values)[:3, :3] - np.eye(3)).max() < 1e-9
        )  # (forward: to its assembly tolerance)
    q = robot.inverse((0.0, 0.0, 0.25))
    # by hand: the hinges 0.12 + sqrt(0.3² - 0.25²) from the axis
    expected = R_COLUMN - R_PLATFORM - np.sqrt(ROD**2 - 0.25**2)
    assert [q[n] for n in RADIAL_SLIDES] == pytest.approx([expected] * 3, abs=1e-12)


def finite_difference_jacobian_of(robot, q: dict, slides, h: float = 1e-6) -> np.ndarray:
    """``finite_difference_jacobian`` for the actuators ``slides``."""
    J = np.zeros((6, len(slides)))
    for k, name in enumerate(slides):
        up = robot.forward({**q, name: q[name] + h})
        down = robot.forward({**q, name: q[name] - h})
        J[:3, k] = (up[:3, 3] - down[:3, 3]) / (2 * h)
        J[3:, k] = _rotation_vector(up[:3, :3] @ down[:3, :3].T) / (2 * h)
    return J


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


# ---------------------------------------------------------------- a point and a tool axis
def _axis_round_trips(robot, rng, count: int, scale: float) -> int:
    """``inverse((point, axis))`` of the origin and z axis of random configurations' poses:
    every answer inside the limits, its forward at the point with its z axis along the axis
    (1e-9); returns how many were solved."""
    solved = 0
    for _ in range(count):
        q = {n: rng.uniform(*robot.limits[n]) * scale for n in robot.actuators}
        T = robot.forward(q)
        found = robot.inverse((tuple(T[:3, 3]), tuple(T[:3, 2] * 2.0)))  # (any length)
        assert all(robot.limits[n][0] <= v <= robot.limits[n][1] for n, v in found.items())
        F = robot.forward(found)
        np.testing.assert_allclose(F[:3, 3], T[:3, 3], atol=1e-9)
        np.testing.assert_allclose(F[:3, 2], T[:3, 2], atol=1e-9)
        solved += 1
    return solved


def test_a_five_joint_arm_takes_a_point_and_a_tool_axis(tmp_path):
    a = pipeline.analyse(_program(FIVE.format(task="")), {})
    module = import_controller(a, str(tmp_path), "axis")
    robot = module.Robot(collisions=False)
    assert _axis_round_trips(robot, np.random.default_rng(2), 30, 0.8) == 30
    # the turn about the axis is the arm's: a full pose it cannot take is refused at once
    # (tests/frontend/test_hostile_robots.py), a point and axis out of reach too
    with pytest.raises(module.Unreachable, match="with the tool's z axis along"):
        robot.inverse(((2.0, 0.0, 0.0), (0.0, 0.0, 1.0)))
    with pytest.raises(module.ArgumentError, match="a tool axis is a direction"):
        robot.inverse(((0.2, 0.0, 0.2), (0.0, 0.0, 0.0)))


def test_a_point_and_a_tool_axis_is_no_target_of_a_parallel_robot(tripod):
    _, robot = tripod
    with pytest.raises(Exception, match="a point and a tool axis is a target of a serial arm"):
        robot.inverse(((0.0, 0.0, 0.45), (0.0, 0.0, 1.0)))


def test_the_so101_takes_a_point_and_its_tool_axis(tmp_path):
    """The SO-101 (five joints, example-robot-data), imported: asked for the position and z
    axis of its gripper frame."""
    from mperl_compiler.importers.urdf import import_urdf

    from .test_urdf_import import ARMS, ERD

    if ERD is None:
        pytest.skip("example-robot-data is not installed")
    relative, tip = ARMS["so101"]
    urdf = ERD / relative
    path = tmp_path / "so101.mperl"
    path.write_text(import_urdf(urdf.read_text(), str(urdf), tip).source)
    module = import_controller(pipeline.analyse(load(str(path)), {}), str(tmp_path), "axis")
    robot = module.Robot(collisions=False)
    assert len(robot.actuators) == 5
    assert _axis_round_trips(robot, np.random.default_rng(4), 20, 1.0) == 20


# ---------------------------------------------------------------- a 3-RPS of this file's own
RPS = """
Top = Link()
Leg1 = Revolute(pitch) -> Prismatic(x in (0.2, 0.6), actuated) -> Spherical() -> Link(x=-0.12) -> Top
Leg2 = Revolute(pitch) -> Prismatic(x in (0.2, 0.6), actuated) -> Spherical() -> Link(x=-0.12, yaw=-2*pi/3) -> Top
Leg3 = Revolute(pitch) -> Prismatic(x in (0.2, 0.6), actuated) -> Spherical() -> Link(x=-0.12, yaw=2*pi/3) -> Top
Anchor(Leg1.head, (0.35, 0, 0), rpy=(0, 0, pi))
Anchor(Leg2.head, (0.35*cos(2*pi/3), 0.35*sin(2*pi/3), 0), rpy=(0, 0, 2*pi/3 + pi))
Anchor(Leg3.head, (0.35*cos(2*pi/3), -0.35*sin(2*pi/3), 0), rpy=(0, 0, -2*pi/3 + pi))
EndEffector(Top)
Home(Top, (0, 0, 0.4), rpy=(0, 0, 0))
"""
RPS_LEGS = RADIAL_SLIDES  # (the legs' slides: Prismatic1 of each, along its x)


@pytest.fixture(scope="module")
def rps(tmp_path_factory):
    """A 3-RPS (another family: each leg's length is its motor, on a tangential hinge at
    the base; balls at the platform).  No closed-form legs: the numeric solver."""
    folder = tmp_path_factory.mktemp("rps")
    path = folder / "rps.mperl"
    path.write_text(RPS)
    a = pipeline.analyse(load(str(path)), {})
    return a, import_controller(a, str(folder), "rps").Robot(collisions=False)


def test_the_3rps_task_and_its_singularity_with_the_legs_in_the_platform_plane(rps):
    """Its direct singularity, by hand: lowered level to the base plane, every leg and every
    hinge reaction lies in one plane, and six lines in a plane span only three wrenches.  The
    legs of a level platform at height h are sqrt(0.23² + h²) long (by hand), and the
    distance to a singularity falls to 0 with h, from 0.063 at home."""
    a, robot = rps
    assert a.runtime["task_rows"] == [2, 3, 4]
    robot = type(robot)(collisions=False)
    home = robot.min_singular_value()
    assert home > 1e-2
    msv = []
    for h in [0.4, 0.3, 0.2, 0.1, 0.05, 0.02, 1e-2, 1e-3]:
        T = robot.actuate(dict.fromkeys(RPS_LEGS, float(np.hypot(R_COLUMN - R_PLATFORM, h))))
        level = np.eye(4)
        level[2, 3] = h
        np.testing.assert_allclose(T, level, atol=1e-7)
        msv.append(robot.min_singular_value())
    assert msv[-1] < 1e-2 * home, msv
    assert msv[-1] / msv[-2] == pytest.approx(0.1, rel=0.05)  # as h: a simple root


def test_the_3rps_takes_points_in_its_task_and_lifts_level(rps):
    """Solved in the task (z, the turns kept): the legs equal, sqrt(0.23² + z²) by hand --
    in x, y, z the numeric solver stopped at a tilt of ~3e-5 (legs 7e-6 m apart)."""
    _, robot = rps
    robot = type(robot)(collisions=False)
    for z in (0.3, 0.45):
        q = robot.inverse((0.0, 0.0, z))
        legs = [q[n] for n in RPS_LEGS]
        assert max(legs) - min(legs) < 1e-11
        # (to the solver's tolerance, 1e-10 of residual)
        assert legs == pytest.approx([np.hypot(R_COLUMN - R_PLATFORM, z)] * 3, abs=1e-10)
    path = robot.trajectory([(0, 0, 0.4), (0, 0, 0.3)], steps=8)
    for values in path:
        legs = [values[n] for n in RPS_LEGS]
        assert max(legs) - min(legs) < 1e-10
    off = robot.inverse((0.01, 0.0, 0.4))  # off the axis: a tilt, solved in x, y, z
    np.testing.assert_allclose(robot.forward(off)[:3, 3], (0.01, 0.0, 0.4), atol=1e-9)
