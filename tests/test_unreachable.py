"""``Unreachable`` says how far off the target stays: the distance from the nearest point
the arm can reach, worked out here for a two-joint planar arm whose elbow cannot fold
completely (its reach is an annulus)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.frontend import load
from tests.robots import controller_module, import_controller

ARM = """R0 = Revolute(yaw in (-2, 2), actuated)
R1 = Revolute(yaw in (-2.5, 2.5), actuated)
Arm = R0 -> Beam(length=0.7) -> R1 -> Beam(length=0.4)
Anchor(R0, (0.1, -0.2, 0.3))
EndEffector(Arm.tail)
"""
BASE = np.array([0.1, -0.2, 0.3])
INNER = math.sqrt(0.7**2 + 0.4**2 + 2 * 0.7 * 0.4 * math.cos(2.5))  # the elbow at its limit
OUTER = 1.1


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    a = pipeline.analyse(load("planar2.mperl", ARM), {})
    return import_controller(a, str(tmp_path_factory.mktemp("unreach")), "unreach")


@pytest.mark.parametrize(
    "target",
    [(0.1, -0.2, 0.3), (0.1, -0.2, 0.4), (0.15, -0.2, 0.3), (3.0, 0.0, 0.3), (0.1, 0.1, 0.5)],
)
def test_the_closest_miss_is_the_distance_from_the_reach(arm, target):
    t = np.array(target)
    radial = float(np.linalg.norm((t - BASE)[:2]))
    height = float(t[2] - BASE[2])
    if INNER <= radial <= OUTER:
        pytest.skip("in the annulus' shadow: reachable from above")
    edge = INNER if radial < INNER else OUTER
    expected = math.hypot(radial - edge, height)
    with pytest.raises(arm.Unreachable) as caught:
        arm.Robot().inverse(target)
    assert caught.value.residual == pytest.approx(expected, abs=1e-6)
    assert f"closest miss {expected:.3g} m" in str(caught.value)


RPR = """Top = Link()
Leg1 = Revolute() -> Prismatic(x in (0.2, 1.0), actuated) -> Revolute() -> Link(x=-0.1, y=0.05) -> Top
Leg2 = Revolute() -> Prismatic(x in (0.2, 1.0), actuated) -> Revolute() -> Link(x=-0.12, yaw=-2) -> Top
Leg3 = Revolute() -> Prismatic(x in (0.2, 1.0), actuated) -> Revolute() -> Link(x=-0.08, yaw=2.2) -> Top
Anchor(Leg1.head, (0, 0, 0))
Anchor(Leg2.head, (0.8, 0.1, 0), rpy=(0, 0, 2.5))
Anchor(Leg3.head, (0.3, 0.7, 0), rpy=(0, 0, -1.8))
EndEffector(Top)
Home(Top, (0.4, 0.3, 0), rpy=(0, 0, 0.2))
"""


def test_a_pose_the_motors_cannot_go_straight_to_says_how_to_get_there(tmp_path):
    """A 3-RPR whose motors, moved straight from home to a pose's leg lengths, meet a fold
    of the mechanism on the way: ``move`` refuses, says why and points to a trajectory,
    which does reach the pose; ``inverse`` refuses the same way (issue #20: every answer of
    ``inverse`` must satisfy ``forward(answer) == target``, and ``forward`` of the pose's own
    lengths says the motors cannot follow, not "cannot be assembled")."""
    a = pipeline.analyse(load("rpr.mperl", RPR), {})
    mod = import_controller(a, str(tmp_path), "rpr_fold")
    home = mod.Robot().pose
    target = home.copy()
    target[:2, 3] += (-0.2417, 0.1566)  # 24 cm left, 16 cm up, turned by 0.495 rad
    c, s = math.cos(0.4953), math.sin(0.4953)
    target[:3, :3] = target[:3, :3] @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    robot = mod.Robot()
    before = robot.state
    with pytest.raises(mod.Unreachable, match="trajectory"):
        robot.move(target)
    assert robot.state == before
    lengths = robot.kinematics.legs.lengths(target)
    assert lengths is not None  # the legs do fit the pose
    values = dict(zip(robot.actuators, lengths))
    with pytest.raises(mod.Unreachable, match="trajectory"):
        robot.inverse(target)
    with pytest.raises(mod.AssemblyError, match="cannot follow"):
        robot.forward(values)
    for q in robot.trajectory([robot.pose, target], steps=40):
        robot.actuate(q)
    np.testing.assert_allclose(robot.pose, target, atol=1e-7)


def test_a_point_out_of_a_platforms_reach_is_refused_at_once(tmp_path):
    """A point target beyond the legs' reach, whatever the platform's orientation: each leg's
    end lies |g| from the platform origin and 0.5–1.4 m from its base point, so the origin
    must lie in a shell about each base point.  ``Unreachable`` gives the distance to the
    farthest shell (worked out here) as a lower bound, without a search."""
    from tests.test_ball_charts import _BASE, _PLATFORM, _stewart

    a = pipeline.analyse(load("s66.mperl", _stewart(False)), {})
    mod = import_controller(a, str(tmp_path), "reach66")
    robot = mod.Robot()
    g = np.linalg.norm(np.array(_PLATFORM), axis=1)
    base = np.array([(x, y, 0.0) for x, y in _BASE])
    for target in [(3.0, 0.0, 0.9), (0.0, 0.0, 2.5), (-2.0, 1.0, -1.0)]:
        r = np.linalg.norm(np.array(target) - base, axis=1)
        bound = float(np.max(np.maximum(0.0, np.maximum(r - (1.4 + g), (0.5 - g) - r))))
        assert bound > 0.0
        with pytest.raises(mod.Unreachable) as caught:
            robot.inverse(target)
        assert caught.value.residual == pytest.approx(bound, abs=1e-9)
        assert "out of the legs' reach: at least" in str(caught.value)


def test_a_step_across_the_legs_singularity_is_not_taken():
    """On the example 3-RPR, a pose on the other side of its legs' singularity from home
    (the determinant of the legs' Jacobian has the other sign) whose lengths the 15 %
    steps of the motors used to jump to: ``inverse`` and ``move`` refuse it, saying why,
    and ``forward`` of its lengths from home does not land on it either."""
    mod = controller_module("planar_3rpr")
    robot = mod.Robot()
    c, s = 0.826071845746, 0.563564819401
    target = np.array(
        [[c, -s, 0, 0.294074424361], [s, c, 0, 0.348952506295], [0, 0, 1, 0], [0, 0, 0, 1]]
    )
    legs = robot.kinematics.legs
    assert legs.side(robot.pose, None) == -legs.side(target, None) != 0.0  # the premise
    for method in (robot.inverse, robot.move):
        with pytest.raises(mod.Unreachable, match="across a singularity"):
            method(target)
    values = dict(zip(robot.actuators, legs.lengths(target)))
    try:
        reached = robot.forward(values)
    except mod.AssemblyError:
        return
    assert np.max(np.abs(reached - target)) > 1e-3


def test_a_five_bar_point_across_its_singularity_is_refused():
    """Crank legs too: on the dual SCARA, a point whose closed-form crank angles lie on the
    other side of the rods' singularity from home (found by a review: the numeric following
    used to jump there; 100 or 1000 equal motor steps end elsewhere) is refused by
    ``inverse`` and ``move``."""
    mod = controller_module("dual_scara")
    robot = mod.Robot()
    point = np.array([1.77, -0.61, 0.0])
    assert robot.kinematics.lies_across(robot.joint_values, point)  # the premise
    for method in (robot.inverse, robot.move):
        with pytest.raises(mod.Unreachable, match="across a singularity"):
            method(point)
