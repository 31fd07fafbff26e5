"""Sensor feedback (paper §IV-F): a load bends the single SCARA's FlexBeam and step() brings
the end effector back; on the five-bar a disturbed motor is pulled back without oscillation."""

from __future__ import annotations

import numpy as np

from tests.robots import controller_module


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
