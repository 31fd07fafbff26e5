"""Sensor feedback (paper §IV-F): a load bends the single SCARA's FlexBeam and step() brings
the end effector back; on the five-bar a disturbed motor is pulled back without oscillation."""

from __future__ import annotations

import numpy as np

from mperl_compiler import pipeline
from mperl_compiler.frontend import load
from tests.robots import controller_module, import_controller

# A five-bar pen plotter with an encoder on the left elbow (a passive joint).
SENSED_FIVE_BAR = """
Pr = Beam(length=0.15)
Di = Beam(length=0.2)
M = Revolute(yaw in (-pi/2, pi), actuated)
E = Revolute(sensed)
Pen = Revolute()
Left = M -> Pr -> E -> Di -> Pen
Right = Clone(Left, preserve=Pen)
Plotter = Merge(Left, Right)
Anchor(M, (0, 0, 0))
Anchor(Right.head, (0.1, 0, 0), rpy=(0, 0, pi))
EndEffector(Pen)
Home(Pen, (0.05, 0.25, 0))
"""


def _distance(robot, target):
    return float(np.linalg.norm(robot.pose[:3, 3] - np.asarray(target)))


def test_flexbeam_load_is_corrected():
    mod = controller_module("single_scara")
    robot = mod.Robot()
    target = (0.6, 0.3, -0.05)
    robot.move(target)
    robot.devices["S0.bend_pitch"].load = 2.0  # 0.04 rad: the tip drops ~16 mm
    robot.devices["S0.bend_yaw"].load = -1.0
    first = robot.step()
    assert first > 5e-3  # the bend was seen
    cycles = 1
    while _distance(robot, target) >= 1e-4 and cycles < 30:
        robot.step()
        cycles += 1
    assert _distance(robot, target) < 1e-4
    assert cycles <= 15
    # The model now holds the measured bend; the motors compensate for it.
    assert robot.state["S0.bend_pitch"] == np.float64(0.04)


def test_five_bar_loop_is_stable():
    mod = controller_module("dual_scara")
    robot = mod.Robot()
    target = (1.0, 1.3, 0.0)
    robot.move(target)
    robot.devices["R0.yaw"].value += 0.02  # the motor slipped
    residuals = [robot.step() for _ in range(25)]
    assert residuals[0] > 1e-3
    # Each cycle removes the same fraction of the error: monotone, no overshoot.
    assert all(b <= a + 1e-12 for a, b in zip(residuals, residuals[1:]))
    assert _distance(robot, target) < 1e-4


def test_a_simulated_encoder_reads_its_joint(tmp_path):
    """A virtual encoder on a passive joint turns with it: after ``move`` and ``actuate`` it
    reads the joint's new angle, so ``step`` sees the pen on its target and leaves it."""
    a = pipeline.analyse(load("sensed.mperl", SENSED_FIVE_BAR), {})
    robot = import_controller(a, str(tmp_path), "sensed").Robot()
    encoders = [n for n, d in robot.devices.items() if d.role == "sensed"]
    assert "E.yaw" in encoders
    home = {n: robot.devices[n].read() for n in encoders}
    target = (0.02, 0.2, 0.0)
    robot.move(target)
    for name in encoders:
        assert robot.devices[name].read() == robot.state[name]
    assert abs(robot.state["E.yaw"] - home["E.yaw"]) > 0.1  # it did turn
    pose = robot.pose.copy()
    assert robot.step() < 1e-9
    assert np.max(np.abs(robot.pose - pose)) < 1e-9
    robot.actuate({n: v + 0.05 for n, v in robot.inverse((0.05, 0.22, 0.0)).items()})
    for name in encoders:
        assert robot.devices[name].read() == robot.state[name]


def test_step_holds_where_actuate_left_the_robot():
    """After ``actuate`` the feedback target is the pose reached, not the last ``move``'s:
    a step changes nothing and reports no error."""
    mod = controller_module("dual_scara")
    robot = mod.Robot()
    robot.move((1.0, 1.2, 0.0))
    robot.actuate(robot.inverse((1.1, 1.4, 0.0)))
    pose = robot.pose.copy()
    assert robot.step() < 1e-9
    assert np.max(np.abs(robot.pose - pose)) < 1e-9


def test_a_point_robot_holds_its_point_before_any_move(tmp_path):
    """Before any ``move`` a point robot holds its position: an encoder on its tip's hinge
    turning (which moves no point) is no reason to fail or to move."""
    text = """
R0 = Revolute(yaw in (-2, 2), actuated)
R1 = Revolute(yaw in (-2, 2), actuated)
R2 = Revolute(yaw in (-2, 2), sensed)
Arm = R0 -> Beam(length=1) -> R1 -> Beam(length=1) -> R2 -> Beam(length=0.2)
Anchor(R0, (0, 0, 0))
EndEffector(R2)
Home(R2, (1, 1, 0))
"""
    a = pipeline.analyse(load("tip.mperl", text), {})
    robot = import_controller(a, str(tmp_path), "tip").Robot()
    point = robot.pose[:3, 3].copy()
    robot.devices["R2.yaw"].value = 0.5
    assert robot.step() < 1e-9
    assert np.linalg.norm(robot.pose[:3, 3] - point) < 1e-9
