"""S-P-U legs (a ball joint on the base, a universal joint under the platform), alone and
mixed with U-P-S legs: recognised as distance legs and solved in closed form, checked
against the kinematic model's own frames (every closure met, the pose reached) and against
the numeric solver with the closed form switched off."""

from __future__ import annotations

import numpy as np

from mperl_compiler import pipeline
from mperl_compiler.frontend import load
from tests.robots import import_controller

BASE = [-15, 15, 105, 135, 225, 255]
TOP = [-45, 45, 75, 165, 195, 285]


def _stewart(ball_universal: list[bool]) -> str:
    lines = ["Top = Link()"]
    for i, (spu, top) in enumerate(zip(ball_universal, TOP), 1):
        start, end = ("Spherical()", "Universal()") if spu else ("Universal()", "Spherical()")
        lines.append(
            f"L{i} = {start} -> Prismatic(x in (0.35, 0.75), actuated) -> {end} ->"
            f" Link(y=-0.2*sin({top}*pi/180), z=0.2*cos({top}*pi/180), pitch=pi/2) -> Top"
        )
    for i, base in enumerate(BASE, 1):
        lines.append(
            f"Anchor(L{i}.head, (0.4*cos({base}*pi/180), 0.4*sin({base}*pi/180), 0),"
            " rpy=(0, -pi/2, 0))"
        )
    lines += ["EndEffector(Top)", "Home(Top, (0, 0, 0.5), rpy=(0, 0, 0))"]
    return "\n".join(lines) + "\n"


def _poses(mod, robot, count: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        T = robot.pose.copy()
        T[:3, 3] += rng.uniform(-0.05, 0.05, 3)
        T[:3, :3] = mod.axis_angle_matrix(rng.uniform(-0.15, 0.15, 3)) @ T[:3, :3]
        out.append(T)
    return out


def test_s_p_u_legs_alone_and_mixed(tmp_path):
    for name, kinds in (("spu", [True] * 6), ("mixed", [True, False] * 3)):
        a = pipeline.analyse(load(f"{name}.mperl", _stewart(kinds)), {})
        assert pipeline.ik_method(a.runtime).startswith("closed form (6 slide or cable legs")
        mod = import_controller(a, str(tmp_path), name)
        robot = mod.Robot()
        kin = robot.kinematics
        assert kin.legs.spu.tolist() == [k for k, spu in enumerate(kinds) if spu]
        for T in _poses(mod, robot, 40, seed=4):
            x = kin.legs.solve(T, robot.joint_values)
            assert x is not None
            assert kin.closure_error(x) < 1e-9  # every leg angle assembles
            assert np.max(np.abs(kin.pose(x) - T)) < 1e-9
            q = robot.inverse(T)
            assert np.max(np.abs(robot.forward(q) - T)) < 1e-9
        # The numeric solver, closed form off, finds the same lengths.
        numeric = mod.Robot()
        numeric.kinematics.legs = None
        for T in _poses(mod, robot, 5, seed=5):
            q, p = robot.inverse(T), numeric.inverse(T)
            assert max(abs(q[n] - p[n]) for n in robot.actuators) < 1e-8
