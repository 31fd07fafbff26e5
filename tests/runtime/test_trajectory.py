"""``Robot.trajectory``: straight lines in Cartesian space, one branch, refused near a
singularity or outside the workspace; the robot does not move.

Controllers are generated with their singularity map (as ``mperlc`` builds them), and every
step is checked by forward kinematics written out here (two-link arm + slide, five-bar
circle intersection, UR5 Denavit–Hartenberg), not by the compiler's own model.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest

from mperl_compiler import pipeline

from ..analysis.test_singularity import SHOULDER2, circle_meet, cross, ur5_frames
from ..robots import analysis, controller_module, import_controller


@cache
def mapped_controller(stem: str):
    """``<stem>.py`` with its singularity map and threshold, imported as a user would."""
    a = pipeline.with_workspace(analysis(stem))  # a new analysis: the cached one stays clean
    return import_controller(a, "/tmp/mperl-test-trajectory", "traj")


def distance_to_segment(p, a, b) -> float:
    p, a, b = (np.asarray(v, dtype=float) for v in (p, a, b))
    s = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
    return float(np.linalg.norm(p - (a + s * (b - a))))


# --------------------------------------------------------------------------- closed forms
def scara_tip(q) -> np.ndarray:
    """Single SCARA: 0.5 m (unloaded flex beam) then 0.4 m, the slide along z."""
    a, b = q["R0.yaw"], q["R1.yaw"]
    return np.array(
        [
            0.5 * math.cos(a) + 0.4 * math.cos(a + b),
            0.5 * math.sin(a) + 0.4 * math.sin(a + b),
            q["Z.z"],
        ]
    )


def five_bar_pens(q) -> list[np.ndarray]:
    """Both assemblies of the five-bar for these shoulder angles (arm 2 turned by π)."""
    e1 = np.array([math.cos(q["R0.yaw"]), math.sin(q["R0.yaw"])])
    phi2 = q["Arm2.R0.yaw"] + math.pi
    e2 = SHOULDER2 + np.array([math.cos(phi2), math.sin(phi2)])
    return [np.array([*p, 0.0]) for p in circle_meet(e1, e2)]


def five_bar_modes(q, pen) -> tuple[float, float]:
    """Each arm's working mode: the side its forearm turns to (sign of the cross product of
    upper arm and forearm) with the pen at ``pen``."""
    e1 = np.array([math.cos(q["R0.yaw"]), math.sin(q["R0.yaw"])])
    phi2 = q["Arm2.R0.yaw"] + math.pi
    e2 = SHOULDER2 + np.array([math.cos(phi2), math.sin(phi2)])
    p = np.asarray(pen, dtype=float)[:2]
    return float(np.sign(cross(e1, p - e1))), float(np.sign(cross(e2 - SHOULDER2, p - e2)))


def direct_singular_lines():
    """Lines across the five-bar's direct singularity: the forearms collinear with the pen
    between the elbows (e1, p = e1 + u, e2 = e1 + 2u, |e2 - (2, 0)| = 1), crossed along the
    normal of the forearms; with the working modes of that singular configuration."""
    for phi1 in np.linspace(0.9, 1.4, 11):
        e1 = np.array([math.cos(phi1), math.sin(phi1)])

        def f(b, e1=e1):
            return np.linalg.norm(e1 + 2 * np.array([math.cos(b), math.sin(b)]) - SHOULDER2) - 1

        betas = np.linspace(-math.pi, math.pi, 721)
        for lo, hi in zip(betas, betas[1:]):
            if f(lo) * f(hi) > 0:
                continue
            for _ in range(60):
                m = 0.5 * (lo + hi)
                lo, hi = (m, hi) if f(lo) * f(m) > 0 else (lo, m)
            u = np.array([math.cos(lo), math.sin(lo)])
            p, e2 = e1 + u, e1 + 2 * u
            if (
                not abs((math.atan2(*(e2 - SHOULDER2)[::-1]) % (2 * math.pi)) - math.pi)
                < math.pi / 2
            ):
                continue  # arm 2's shoulder outside its limits
            modes = (float(np.sign(cross(e1, u))), float(np.sign(cross(e2 - SHOULDER2, -u))))
            n = np.array([-u[1], u[0]])
            yield (*(p + 0.15 * n), 0.0), (*(p - 0.15 * n), 0.0), modes


def line_across_direct_singularity(robot):
    """A line the robot starts on (from home) in the working modes of a direct singular
    configuration lying on it: following it in those modes must pass that configuration
    (beyond it the same modes belong to the other assembly mode)."""
    for a, b, modes in direct_singular_lines():
        try:
            qa = robot.inverse(a)
            robot.inverse(b)
        except Exception:  # noqa: BLE001 - an end outside the workspace: try another line
            continue
        if five_bar_modes(qa, a) == modes:
            return a, b
    raise AssertionError("no line across the direct singularity in home's working modes")


# --------------------------------------------------------------------------- on the line
def test_single_scara_steps_lie_on_the_line():
    mod = mapped_controller("single_scara")
    robot = mod.Robot()
    a, b = (0.6, 0.3, -0.05), (0.45, 0.5, 0.02)
    path = robot.trajectory([a, b], steps=30)
    assert len(path) == 30
    for q in path:
        assert distance_to_segment(scara_tip(q), a, b) < 1e-6
    assert np.allclose(scara_tip(path[0]), a, atol=1e-6)
    assert np.allclose(scara_tip(path[-1]), b, atol=1e-6)
    # Evenly spaced along the line.
    tips = np.array([scara_tip(q) for q in path])
    gaps = np.linalg.norm(np.diff(tips, axis=0), axis=1)
    assert np.allclose(gaps, np.linalg.norm(np.subtract(b, a)) / 29, rtol=1e-4)


def test_five_bar_steps_lie_on_the_line_in_one_assembly():
    mod = mapped_controller("dual_scara")
    robot = mod.Robot()
    h = robot.pose[:3, 3]
    a, b, c = tuple(h + (0.1, -0.1, 0)), tuple(h + (0.3, -0.3, 0)), tuple(h + (0.1, -0.4, 0))
    path = robot.trajectory([a, b, c], steps=25)
    assert len(path) == 50  # steps per segment, both ends included
    assert path[24] == path[25]  # the middle waypoint ends one segment and starts the next
    previous = None
    for k, q in enumerate(path):
        a_, b_ = (a, b) if k < 25 else (b, c)
        pens = five_bar_pens(q)
        # The pen is on the line in one of the two assemblies ...
        gaps = [distance_to_segment(p, a_, b_) for p in pens]
        assert min(gaps) < 1e-6
        which = int(np.argmin(gaps))
        # ... and always the same one (no jump to the other assembly).
        if previous is not None:
            assert which == previous or np.allclose(pens[0], pens[1], atol=1e-9)
        previous = which
        # The controller's forward kinematics agrees.
        assert np.allclose(robot.forward(q)[:3, 3], pens[which], atol=1e-6)


def test_arm6_pose_steps_follow_line_and_geodesic():
    mod = mapped_controller("arm6")
    robot = mod.Robot()
    q0 = np.array([0.3, -1.2, 1.4, -1.6, -1.4, 0.2])  # well away from every UR5 singularity
    start = ur5_frames(q0)[-1]
    end = start.copy()
    end[:3, 3] += [0.05, -0.08, 0.06]
    turn = mod.rpy_matrix(0.2, -0.1, 0.15)
    end[:3, :3] = start[:3, :3] @ turn
    robot.actuate(dict(zip(robot.actuators, q0)))
    path = robot.trajectory([start, end], steps=20)
    angle = math.acos((np.trace(turn) - 1) / 2)
    for k, q in enumerate(path):
        T = ur5_frames([q[f"J{i}.yaw"] for i in range(1, 7)])[-1]
        s = k / 19
        assert np.allclose(T[:3, 3], (1 - s) * start[:3, 3] + s * end[:3, 3], atol=1e-6)
        # Rotation about one fixed axis, by s of the whole angle.
        rel = start[:3, :3].T @ T[:3, :3]
        assert math.acos(np.clip((np.trace(rel) - 1) / 2, -1, 1)) == pytest.approx(
            s * angle, abs=1e-6
        )
    # Continuous: neighbouring steps close in joint space (no branch jump).
    joints = np.array([[q[n] for n in robot.actuators] for q in path])
    assert np.max(np.abs(np.diff(joints, axis=0))) < 0.1


def test_trajectory_does_not_move_the_robot():
    mod = mapped_controller("dual_scara")
    robot = mod.Robot()
    before = robot.state, robot.pose.copy()
    h = robot.pose[:3, 3]
    robot.trajectory([tuple(h + (0.1, -0.1, 0)), tuple(h + (0.2, -0.2, 0))], steps=10)
    assert robot.state == before[0]
    assert np.array_equal(robot.pose, before[1])
    with pytest.raises(mod.SingularityError):
        robot.trajectory(line_across_direct_singularity(robot), steps=20)
    assert robot.state == before[0]


# --------------------------------------------------------------------------- refused
def test_five_bar_through_its_direct_singularity():
    """Across the configuration with the distal links collinear (found by geometry above)."""
    mod = mapped_controller("dual_scara")
    robot = mod.Robot()
    with pytest.raises(mod.SingularityError, match="singular"):
        robot.trajectory(line_across_direct_singularity(robot), steps=40)


def test_arm6_through_the_wrist_singularity():
    """From J5 = +0.35 to J5 = -0.35 (everything else fixed): both ends well conditioned,
    the straight line between their poses passes the aligned wrist (J5 = 0) half way."""
    mod = mapped_controller("arm6")
    robot = mod.Robot()
    q = np.array([0.3, -1.2, 1.4, -1.6, 0.35, 0.2])
    flipped = q.copy()
    flipped[4] = -0.35
    a, b = ur5_frames(q)[-1], ur5_frames(flipped)[-1]
    robot.actuate(dict(zip(robot.actuators, q)))
    threshold = robot.MODEL["singularity_threshold"]
    assert robot.min_singular_value() > 5 * threshold
    assert robot.min_singular_value(dict(zip(robot.actuators, flipped))) > 5 * threshold
    with pytest.raises(mod.SingularityError, match="singularity near") as e:
        robot.trajectory([a, b], steps=21)
    start = ", ".join(f"{v:.4g}" for v in a[:3, 3])
    assert start not in str(e.value)  # refused on the way, not at the start


def test_leaving_the_workspace_is_unreachable():
    mod = mapped_controller("single_scara")
    robot = mod.Robot()
    # The slide stops at z = -0.2; the arm's conditioning does not change with z.
    with pytest.raises(mod.Unreachable, match="leaves the workspace") as e:
        robot.trajectory([(0.6, 0.3, -0.05), (0.6, 0.3, -0.4)], steps=20)
    assert "near (0.6, 0.3, -0.2)" in str(e.value)  # the slide's stop, not the next sample
    five_bar = mapped_controller("dual_scara")
    # Beyond the arms' reach (y = √3 with both arms straight): refused either where the
    # arms stretch (a boundary singularity) or where the line leaves the reach.
    with pytest.raises((five_bar.Unreachable, five_bar.SingularityError)) as e:
        five_bar.Robot().trajectory([(1.0, 1.5, 0.0), (1.0, 2.0, 0.0)], steps=20)
    assert "(1, 1.7" in str(e.value)  # names where, near the edge
    # Within reach, but a shoulder reaches its limit: the rest of the line would need the
    # other elbow posture, which the arm cannot switch to on the way.
    with pytest.raises(five_bar.Unreachable, match="R0.yaw reaches its limit"):
        five_bar.Robot().trajectory([(1.3, 1.5, 0.0), (0.7, 1.5, 0.0)], steps=25)


def test_arguments_checked():
    robot = mapped_controller("single_scara").Robot()
    with pytest.raises(ValueError):
        robot.trajectory([(0.6, 0.3, -0.05)])
    with pytest.raises(ValueError):
        robot.trajectory([(0.6, 0.3, -0.05), (0.5, 0.3, -0.05)], steps=1)


def test_without_a_stored_map():
    """A controller generated without the map (no ``mperlc`` build) still checks live."""
    robot = controller_module("single_scara").Robot()
    assert "singularity_map" not in robot.MODEL
    path = robot.trajectory([(0.6, 0.3, -0.05), (0.5, 0.4, -0.05)], steps=10)
    for q in path:
        assert distance_to_segment(scara_tip(q), (0.6, 0.3, -0.05), (0.5, 0.4, -0.05)) < 1e-6
