"""Point legs (slides from fixed base points to one point, the end effector: a cable cam, a
tripod of slides meeting in a ball joint) on robots that are not examples: recognised from
the frames, solved in closed form, and checked against the distances |p - a_i| computed
here, and by round trips through ``forward``."""

from __future__ import annotations

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.frontend import load
from mperl_compiler.model.closed_form import point_legs
from tests.robots import ROBOTS, analysis, controller_module, import_controller


def _cable_cam(anchors, longest: float, home) -> str:
    """A point hung by a cable from each anchor (a winch), its ball joint shared by them."""
    lines = [
        f"C{i} = Cable(length in (0.1, {longest:g}), actuated)" for i in range(1, len(anchors) + 1)
    ]
    lines.append("P = Spherical()")
    lines += [f"L{i} = C{i} -> P" for i in range(1, len(anchors) + 1)]
    lines += [f"Anchor(C{i}, {tuple(a)})" for i, a in enumerate(anchors, 1)]
    lines += ["EndEffector(P)", f"Home(P, {tuple(home)})"]
    return "\n".join(lines) + "\n"


# Three winches on a ceiling (a cable cam).
ANCHORS3 = [(0, 0, 1), (1, 0, 1), (0.5, 0.8, 1)]
CABLES3 = _cable_cam(ANCHORS3, 2, (0.5, 0.3, 0.3))

# Four winches on a 1 m x 1 m frame, 1.5 m up: one more cable than the point has freedoms.
ANCHORS4 = [(0, 0, 1.5), (1, 0, 1.5), (1, 1, 1.5), (0, 1, 1.5)]
CABLES4 = _cable_cam(ANCHORS4, 3, (0.5, 0.5, 0.5))

# A tripod: three universal joints on the floor, slides meeting in one ball joint above.
TRIPOD = """
Top = Spherical()
Leg1 = Universal() -> Prismatic(x in (0.3, 0.9), actuated) -> Top
Leg2 = Universal() -> Prismatic(x in (0.3, 0.9), actuated) -> Top
Leg3 = Universal() -> Prismatic(x in (0.3, 0.9), actuated) -> Top
Anchor(Leg1.head, (0.4, 0, 0))
Anchor(Leg2.head, (-0.2, 0.35, 0))
Anchor(Leg3.head, (-0.2, -0.35, 0))
EndEffector(Top)
Home(Top, (0, 0, 0.5))
"""
ANCHORS_TRIPOD = [(0.4, 0, 0), (-0.2, 0.35, 0), (-0.2, -0.35, 0)]

# The same tripod with its universal joints turned (anchor rpy) and limited: their frames
# are no longer the world's.
TURNED_TRIPOD = (
    TRIPOD.replace("Universal()", "Universal(yaw in (-2, 2), pitch in (-1.5, 1.5))")
    .replace("(0.4, 0, 0))", "(0.4, 0, 0), rpy=(0.3, -0.2, 2.5))")
    .replace("(-0.2, 0.35, 0))", "(-0.2, 0.35, 0), rpy=(0, 0.4, -1.0))")
    .replace("(-0.2, -0.35, 0))", "(-0.2, -0.35, 0), rpy=(-0.5, 0, 0.7))")
)


def _compile(tmp_path, name: str, text: str):
    a = pipeline.analyse(load(f"{name}.mperl", text), {})
    return a, import_controller(a, str(tmp_path), name)


def _points(robot, anchors, count: int, seed: int, centre, spread: float):
    """Random points near ``centre`` whose distances from the anchors fit every length range
    (all below the anchors, on home's side of their plane)."""
    rng = np.random.default_rng(seed)
    lo = np.array([robot.limits[n][0] for n in robot.actuators])
    hi = np.array([robot.limits[n][1] for n in robot.actuators])
    out = []
    while len(out) < count:
        p = np.asarray(centre, dtype=float) + rng.uniform(-spread, spread, 3)
        d = np.linalg.norm(p - np.asarray(anchors, dtype=float), axis=1)
        if np.all(d > lo + 0.02) and np.all(d < hi - 0.02):
            out.append(p)
    return out


@pytest.mark.parametrize(
    "name, text, anchors, centre, spread",
    [
        ("cables3", CABLES3, ANCHORS3, (0.5, 0.3, 0.3), 0.15),
        ("cables4", CABLES4, ANCHORS4, (0.5, 0.5, 0.5), 0.3),
        ("tripod", TRIPOD, ANCHORS_TRIPOD, (0.0, 0.0, 0.5), 0.15),
        ("turned", TURNED_TRIPOD, ANCHORS_TRIPOD, (0.0, 0.0, 0.5), 0.1),
    ],
)
def test_point_legs_are_the_distances(tmp_path, name, text, anchors, centre, spread):
    a, mod = _compile(tmp_path, name, text)
    assert "points" in a.runtime
    robot = mod.Robot()
    assert isinstance(robot.kinematics.legs, mod.PointLegs)
    order = [int(n.split(".")[0][-1]) - 1 for n in robot.actuators]  # C2.length -> anchor 1
    points = _points(robot, anchors, 40, seed=2, centre=centre, spread=spread)
    kin = robot.kinematics
    for p in points:
        q = robot.inverse(p)
        expected = np.linalg.norm(p - np.asarray(anchors, dtype=float)[order], axis=1)
        np.testing.assert_allclose([q[n] for n in robot.actuators], expected, atol=1e-9)
        assert np.linalg.norm(robot.forward(q)[:3, 3] - p) < 1e-9
        T = kin.pose(robot.joint_values)
        T[:3, 3] = p
        x = kin.legs.solve(T, robot.joint_values)  # every variable, not only the lengths
        assert kin.closure_error(x) < 1e-9 and np.linalg.norm(kin.pose(x)[:3, 3] - p) < 1e-9
    for p in points[:5]:  # the velocity map: least squares on the leg directions
        U = p - np.asarray(anchors, dtype=float)[order]
        U /= np.linalg.norm(U, axis=1)[:, None]
        q = robot.inverse(p)
        J = robot.jacobian(q)
        np.testing.assert_allclose(J[:3], np.linalg.pinv(U), atol=1e-8)
        # The whole twist, turn included, is forward's along a motion the legs allow.
        rates, h = U @ np.array([0.3, -0.2, 0.1]), 1e-6
        poses = [
            robot.forward({n: q[n] + sign * h * r for n, r in zip(robot.actuators, rates)})
            for sign in (1, -1)
        ]
        dR = (poses[0][:3, :3] - poses[1][:3, :3]) / (2 * h) @ poses[0][:3, :3].T
        twist = np.concatenate(
            [(poses[0][:3, 3] - poses[1][:3, 3]) / (2 * h), [dR[2, 1], dR[0, 2], dR[1, 0]]]
        )
        np.testing.assert_allclose(J @ rates, twist, atol=1e-5)
    values, reached = robot.inverse_many(points)
    assert reached.all()
    for p, row in zip(points, values):
        q = robot.inverse(p)
        assert np.max(np.abs(row - [q[n] for n in robot.actuators])) < 1e-9
    with pytest.raises(mod.Unreachable):
        robot.inverse((10.0, 10.0, 10.0))


def test_a_walk_of_small_moves_stays_on_its_side(tmp_path):
    """From home, moves keep the point on home's side of the anchors' plane: the mirror
    point has the same three lengths, and ``move``/``forward`` must not jump to it."""
    a, mod = _compile(tmp_path, "cables3", CABLES3)
    robot = mod.Robot()
    normal = np.cross(np.subtract(ANCHORS3[1], ANCHORS3[0]), np.subtract(ANCHORS3[2], ANCHORS3[0]))
    side = np.sign(normal @ (robot.pose[:3, 3] - ANCHORS3[0]))
    for p in _points(robot, ANCHORS3, 30, seed=5, centre=(0.5, 0.3, 0.3), spread=0.12):
        reached = robot.move(p)
        assert np.linalg.norm(reached[:3, 3] - p) < 1e-9
        assert np.sign(normal @ (reached[:3, 3] - ANCHORS3[0])) == side


def test_only_point_robots_are_taken_for_point_legs():
    for stem in ROBOTS:
        assert point_legs(analysis(stem).controller.core) is None, stem
    # The legs must end where the end effector is: a tool offset from the ball is not a point
    # (and swings freely about it, hence the under-actuation allowed here).
    offset = CABLES3.replace(
        "EndEffector(P)\nHome(P,",
        "Tool = Link(x=0.1)\nL4 = P -> Tool\nEndEffector(Tool)\nHome(Tool,",
    )
    a = pipeline.analyse(load("offset.mperl", offset), {"allow_underactuated": True})
    assert point_legs(a.controller.core) is None and not isinstance(a.runtime.get("points"), dict)


def test_a_pose_target_still_sets_the_turns_at_the_point(tmp_path):
    """A 4x4 target on a point robot: the idle turns at the point take its orientation, as
    the numeric solver gives them (the point legs only place the point)."""
    a, mod = _compile(tmp_path, "cables3", CABLES3)
    robot = mod.Robot()
    kin = robot.kinematics
    T = mod.pose_matrix((0.45, 0.3, 0.35), (0.0, 0.0, np.pi / 2))
    x = robot._solve(T)
    assert np.max(np.abs(kin.pose(x) - T)) < 1e-8 and kin.closure_error(x) < 1e-9
    values, reached = robot.inverse_many([T])
    assert reached[0] and np.allclose(values[0], x[kin.actuated], atol=1e-9)


def test_what_is_not_taken_for_point_legs(tmp_path):
    # Slides reaching backwards: their lengths are not distances (still solved numerically).
    backwards = TRIPOD.replace("x in (0.3, 0.9)", "x in (-0.9, -0.3)")
    a, mod = _compile(tmp_path, "backwards", backwards)
    assert "points" not in a.runtime
    robot = mod.Robot()
    q = robot.inverse((0.05, 0.02, 0.55))
    assert np.linalg.norm(robot.forward(q)[:3, 3] - (0.05, 0.02, 0.55)) < 1e-9
    # Two cables to a ball: too few for the point, so the task is a pose (under-actuated).
    two = "\n".join(line for line in CABLES3.splitlines() if "C3" not in line and "L3" not in line)
    a = pipeline.analyse(load("two.mperl", two), {"allow_underactuated": True})
    assert a.mobility.task == "pose" and "points" not in a.runtime


def test_check_says_how_inverse_kinematics_is_solved(tmp_path):
    """The summary's "inverse kinematics" line names what the controller really uses."""
    cases = [(stem, analysis(stem), None) for stem in ROBOTS]
    cases.append(("cables3", *_compile(tmp_path, "cables3", CABLES3)))
    for stem, a, mod in cases:
        kin = (mod or controller_module(stem)).Robot().kinematics
        line = next(x for x in pipeline.summary_text(a).splitlines() if "inverse kinematics" in x)
        kind = type(kin.legs).__name__ if kin.legs is not None else None
        expected = {
            "DistanceLegs": "to a platform",
            "PointLegs": "meeting in one point",
            "CrankLegs": "crank legs",
            None: "a UR-type" if kin.ur_arm is not None else "numeric",
        }[kind]
        assert expected in line, (stem, line)


def test_forward_is_follow_s_pose_on_point_legs(tmp_path):
    """``Robot.forward`` reports the pose ``follow`` reaches, turn included (the end
    effector turns with the legs' angles), and refuses a cable of length zero as it does."""
    a, mod = _compile(tmp_path, "cables3", CABLES3)
    robot = mod.Robot()
    kin, x0 = robot.kinematics, robot.joint_values
    for p in _points(robot, ANCHORS3, 10, seed=7, centre=(0.5, 0.3, 0.3), spread=0.15):
        q = robot.inverse(p)
        target = robot._with_actuators(q)
        y, _, ok = kin.follow(x0, target, robot._rng)
        assert ok and np.max(np.abs(robot.forward(q) - kin.pose(y))) < 1e-12
    a, mod = _compile(tmp_path, "slack", CABLES3.replace("(0.1, 2)", "(0, 2)"))
    robot = mod.Robot()
    names = robot.actuators
    at_anchor = np.linalg.norm(np.asarray(ANCHORS3, dtype=float) - ANCHORS3[0], axis=1)
    order = [int(n.split(".")[0][-1]) - 1 for n in names]
    with pytest.raises(mod.AssemblyError):
        robot.forward(dict(zip(names, at_anchor[order])))


def test_intersecting_two_or_three_distances():
    """``_intersect`` (the closed form ``forward`` tries before Newton) against points placed
    here: three distances fix a point up to its mirror image across the bases' plane; two
    (a five-bar) in the plane through the bases and the start.  The start picks the side; a
    start on the bases' plane, or spheres that miss, give no answer (Newton decides)."""
    from mperl_compiler.runtime.legs import _intersect

    rng = np.random.default_rng(5)
    for count in (2, 3):
        for _ in range(200):
            base = rng.normal(size=(count, 3))
            point = rng.normal(size=3)
            if count == 2:  # a planar five-bar: everything in z = 0.3
                base[:, 2] = point[2] = 0.3
            rod = np.linalg.norm(point - base, axis=1)
            if count == 3:
                normal = np.cross(base[1] - base[0], base[2] - base[0])
                normal /= np.linalg.norm(normal)
                height = float((point - base[0]) @ normal)
                mirror = point - 2 * height * normal
            else:
                line = (base[1] - base[0]) / np.linalg.norm(base[1] - base[0])
                foot = base[0] + ((point - base[0]) @ line) * line
                height = float(np.linalg.norm(point - foot))
                mirror = 2 * foot - point
            if abs(height) < 0.05:
                continue  # nearly singular: the two answers nearly meet
            nudge = rng.normal(size=3) * 0.2 * abs(height)
            if count == 2:
                nudge[2] = 0.0
            found = _intersect((point + nudge).tolist(), base.tolist(), rod.tolist())
            assert found is not None
            np.testing.assert_allclose(found[0], point, atol=1e-9)
            assert found[1] < 1e-12
            found = _intersect((mirror - nudge).tolist(), base.tolist(), rod.tolist())
            np.testing.assert_allclose(found[0], mirror, atol=1e-9)
            # Halfway between the two answers it is not clear which is meant.
            assert _intersect(((point + mirror) / 2).tolist(), base.tolist(), rod.tolist()) is None
            # Spheres that do not meet.
            assert _intersect(point.tolist(), base.tolist(), (rod * 0.1).tolist()) is None
