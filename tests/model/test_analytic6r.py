"""Closed-form inverse kinematics of UR-type six-joint arms (model/ and runtime/analytic6r)."""

from __future__ import annotations

import itertools
import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.frontend import load
from mperl_compiler.model.analytic6r import dh_matrix, ur_arm, ur_forward
from mperl_compiler.runtime.analytic6r import URArm
from mperl_compiler.runtime.kinematics import Kinematics
from mperl_compiler.runtime.se3 import pose_matrix

from ..robots import EXAMPLES, analysis, controller_module, import_controller
from ..runtime.test_kinematics import ur5_dh

UR5 = {"d1": 0.089159, "a2": -0.425, "a3": -0.39225, "d4": 0.10915, "d5": 0.09465, "d6": 0.0823}
UR10 = {"d1": 0.1273, "a2": -0.612, "a3": -0.5723, "d4": 0.163941, "d5": 0.1157, "d6": 0.0922}
ANCHOR, ANCHOR_RPY = (0.4, -0.2, 0.3), (0.1, -0.2, 0.5)
TOOL = (0.05, 0.1, 0.3)  # x, z, roll of the tool Link after the last joint

# A UR10 written differently from examples/arm6.mperl: a tilted, offset base, J2 as a pitch
# joint (so it turns the other way round), wider and narrower limits, and a tool flange
# that is off axis 6.
UR10_TEXT = f"""
J1 = Revolute(yaw in (-2*pi, 2*pi), actuated)
J2 = Revolute(pitch in (-pi, pi), actuated)
J3 = Revolute(yaw in (-2.8, 2.8), actuated)
J4 = Revolute(yaw in (-2*pi, 2*pi), actuated)
J5 = Revolute(yaw in (-pi, pi), actuated)
J6 = Revolute(yaw in (-2*pi, 2*pi), actuated)
Arm = J1 -> Link(z={UR10["d1"]}) -> J2 -> Link(roll=pi/2) -> Link(x={UR10["a2"]}) -> J3 \
-> Link(x={UR10["a3"]}) -> J4 -> Link(z={UR10["d4"]}, roll=pi/2) -> J5 \
-> Link(z={UR10["d5"]}, roll=-pi/2) -> J6 -> Link(z={UR10["d6"]}) \
-> Link(x={TOOL[0]}, z={TOOL[1]}, roll={TOOL[2]})
Anchor(J1, {ANCHOR}, rpy={ANCHOR_RPY})
EndEffector(Arm.tail)
"""

# Not UR-type: a spherical wrist (axes 4, 5, 6 meet; axis 4 is not parallel to 2 and 3).
SPHERICAL_TEXT = """
J1 = Revolute(yaw in (-pi, pi), actuated)
J2 = Revolute(yaw in (-pi, pi), actuated)
J3 = Revolute(yaw in (-pi, pi), actuated)
J4 = Revolute(yaw in (-pi, pi), actuated)
J5 = Revolute(yaw in (-pi, pi), actuated)
J6 = Revolute(yaw in (-pi, pi), actuated)
Arm = J1 -> Link(z=0.5, roll=pi/2) -> J2 -> Link(x=0.4) -> J3 -> Link(x=0.05, roll=pi/2) \
-> J4 -> Link(z=0.4, roll=-pi/2) -> J5 -> Link(roll=pi/2) -> J6 -> Link(z=0.1)
Anchor(J1, (0, 0, 0))
EndEffector(Arm.tail)
"""

ARM6 = (Path(__file__).resolve().parents[2] / "examples" / "arm6.mperl").read_text()
# Not UR-type: the UR5 with the link after J3 tilted, so axes 2, 3 and 4 are not parallel.
TILTED_TEXT = ARM6.replace("J3 -> Link(x=-0.39225)", "J3 -> Link(x=-0.39225, roll=0.2)")
# Not all actuated: a passive joint means the chain is not the motors' arm.
PASSIVE_TEXT = ARM6.replace("J6 = Revolute(yaw in (-pi, pi), actuated)", "J6 = Revolute(yaw)")


@cache
def _compiled(text: str, name: str, tmp: str = "/tmp/mperl-test-analytic6r"):
    """(analysis, generated controller module) of a source text."""
    out = Path(tmp)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{name}.mperl"
    path.write_text(text)
    a = pipeline.analyse(load(str(path)), {})
    return a, import_controller(a, tmp, f"gen6r_{name}")


def ur10_reference(q) -> np.ndarray:
    """Independent forward kinematics of UR10_TEXT: base · DH product · tool (J2 reversed)."""
    d = [UR10["d1"], 0, 0, UR10["d4"], UR10["d5"], UR10["d6"]]
    a = [0, UR10["a2"], UR10["a3"], 0, 0, 0]
    alpha = [math.pi / 2, 0, 0, math.pi / 2, -math.pi / 2, 0]
    theta = np.array(q, dtype=float) * [1, -1, 1, 1, 1, 1]
    T = pose_matrix(ANCHOR, ANCHOR_RPY)
    for i in range(6):
        T = T @ dh_matrix(theta[i], d[i], a[i], alpha[i])
    return T @ pose_matrix((TOOL[0], 0.0, TOOL[1]), (TOOL[2], 0.0, 0.0))


def _arm(stem_or_text: str) -> tuple[Kinematics, URArm]:
    a = analysis(stem_or_text) if "\n" not in stem_or_text else _compiled(stem_or_text, "ur10")[0]
    kin = Kinematics(a.runtime)
    assert kin.ur_arm is not None
    return kin, kin.ur_arm


def _random_q(kin: Kinematics, rng, count: int) -> np.ndarray:
    return rng.uniform(kin.lo, kin.hi, (count, kin.n))


def _pose_error(T: np.ndarray, target: np.ndarray) -> float:
    return float(np.max(np.abs(T[:3] - target[:3])))


# --------------------------------------------------------------------------- recognition
def test_recognises_the_ur5_example_with_its_dh_numbers():
    data = ur_arm(analysis("arm6").controller.core).to_dict()
    assert data is not None
    for key, value in UR5.items():
        assert data[key] == pytest.approx(value, abs=1e-12)
    np.testing.assert_allclose(data["theta0"], 0.0, atol=1e-12)
    np.testing.assert_allclose(data["base"], np.eye(4), atol=1e-12)
    np.testing.assert_allclose(data["tool"], np.eye(4), atol=1e-12)
    rng = np.random.default_rng(3)
    for q in rng.uniform(-math.pi, math.pi, (20, 6)):
        np.testing.assert_allclose(ur_forward(data, q), ur5_dh(q), atol=1e-12)


def test_recognises_a_ur10_written_differently():
    a, _ = _compiled(UR10_TEXT, "ur10")
    data = a.runtime.get("ur_arm")
    assert data is not None
    for key, value in UR10.items():
        if key != "d6":  # the tool flange is off axis 6: part of d6 moves into the tool
            assert abs(data[key]) == pytest.approx(abs(value), abs=1e-12)
    kin = Kinematics(a.runtime)
    rng = np.random.default_rng(4)
    for q in _random_q(kin, rng, 20):
        np.testing.assert_allclose(kin.pose(q), ur10_reference(q), atol=1e-12)
        np.testing.assert_allclose(ur_forward(data, q), ur10_reference(q), atol=1e-12)


@pytest.mark.parametrize(
    "text", [SPHERICAL_TEXT, TILTED_TEXT, PASSIVE_TEXT], ids=["spherical", "tilted", "passive"]
)
def test_rejects_other_six_joint_chains(text):
    path = Path("/tmp/mperl-test-analytic6r")
    path.mkdir(parents=True, exist_ok=True)
    (path / "other6r.mperl").write_text(text)
    runtime = pipeline.analyse(load(str(path / "other6r.mperl")), {"allow_underactuated": True})
    assert ur_arm(runtime.controller.core) is None
    assert "ur_arm" not in runtime.runtime


@pytest.mark.parametrize("stem", [p.stem for p in EXAMPLES if p.stem != "arm6"])
def test_rejects_the_other_examples(stem):
    assert ur_arm(analysis(stem).controller.core) is None
    assert Kinematics(analysis(stem).runtime).ur_arm is None


# --------------------------------------------------------------------------- solutions
@pytest.mark.parametrize("which", ["arm6", "ur10"])
def test_every_analytic_solution_reproduces_the_pose(which):
    kin, arm = _arm("arm6" if which == "arm6" else UR10_TEXT)
    fk = ur5_dh if which == "arm6" else ur10_reference
    rng = np.random.default_rng(5)
    counts = []
    for q in _random_q(kin, rng, 300):
        T = fk(q)
        x0 = _random_q(kin, rng, 1)[0]
        solutions = arm.solutions(T, x0.tolist())
        assert solutions
        data = kin.model["ur_arm"]
        joints, sign, theta0 = data["joints"], np.array(data["sign"]), np.array(data["theta0"])
        for s in solutions:
            x = np.zeros(6)
            x[joints] = sign * (np.array(s) - theta0)
            assert _pose_error(fk(x), T) < 1e-9
        counts.append(len(solutions))
        x = arm.solve(T, x0)
        assert x is not None
        assert _pose_error(fk(x), T) < 1e-9
        assert np.all(x >= kin.lo) and np.all(x <= kin.hi)
    assert max(counts) == 8


def _brute_force_nearest(kin: Kinematics, arm: URArm, T: np.ndarray, x0: np.ndarray):
    """The nearest verified solution (``_travel2``): every analytic solution, every 2π
    representative of every joint inside the limits, checked by forward kinematics."""
    data = kin.model["ur_arm"]
    joints, sign, theta0 = data["joints"], np.array(data["sign"]), np.array(data["theta0"])
    best, best_cost = None, math.inf
    for s in arm.solutions(T, x0.tolist()):
        base = sign * (np.array(s) - theta0)
        options = []
        for i, j in enumerate(joints):
            reps = [base[i] + 2 * math.pi * k for k in range(-4, 5)]
            options.append([v for v in reps if kin.lo[j] - 1e-12 <= v <= kin.hi[j] + 1e-12])
        for combo in itertools.product(*options):
            x = x0.copy()
            x[joints] = np.clip(combo, kin.lo[joints], kin.hi[joints])
            cost = _travel2(kin, x0, x)
            if cost < best_cost and _pose_error(kin.pose(x), T) <= 1e-9:
                best, best_cost = x, cost
    return best, best_cost


@pytest.mark.parametrize("which", ["arm6", "ur10"])
def test_solution_is_the_nearest_of_the_analytic_set(which):
    kin, arm = _arm("arm6" if which == "arm6" else UR10_TEXT)
    rng = np.random.default_rng(6)
    for q in _random_q(kin, rng, 40):
        T = kin.pose(q)
        x0 = _random_q(kin, rng, 1)[0] if rng.uniform() < 0.5 else q + rng.normal(0, 0.3, 6)
        x0 = np.clip(x0, kin.lo, kin.hi)
        x = arm.solve(T, x0)
        best, cost = _brute_force_nearest(kin, arm, T, x0)
        assert x is not None and best is not None
        assert _travel2(kin, x0, x) == pytest.approx(cost, abs=1e-9)


def _travel2(kin: Kinematics, x0: np.ndarray, x: np.ndarray) -> float:
    """The squared travel from ``x0`` to ``x``: the short way across the ends of a range of
    exactly one turn (its ends are one angle: the contract's continuous joint), else plain."""
    d = x - x0
    one_turn = np.abs(kin.hi - kin.lo - 2 * math.pi) <= 1e-9
    d = np.where(one_turn, np.remainder(d + math.pi, 2 * math.pi) - math.pi, d)
    return float(np.sum(d**2))


def test_a_nearby_start_gets_its_own_branch_back():
    kin, arm = _arm("arm6")
    rng = np.random.default_rng(7)
    for q in _random_q(kin, rng, 50):
        x = arm.solve(ur5_dh(q), np.clip(q + rng.normal(0, 1e-3, 6), -math.pi, math.pi))
        np.testing.assert_allclose(x, q, atol=1e-7)


# --------------------------------------------------------------------------- singular cases
def test_wrist_singularity_keeps_the_current_theta6():
    """θ5 = 0: axes 4 and 6 align and only θ4 + θ6 matters; the current θ6 is kept."""
    kin, arm = _arm("arm6")
    rng = np.random.default_rng(8)
    kept = 0
    for q in _random_q(kin, rng, 20):
        q[4] = 0.0
        T = ur5_dh(q)
        x0 = q.copy()
        x0[5] = math.remainder(q[5] + 1.0, 2 * math.pi)  # turn θ6 by one radian
        x = arm.solve(T, x0)
        assert x is not None
        assert _pose_error(ur5_dh(x), T) < 1e-9
        if abs(x[0] - q[0]) < 1e-9:  # the singular shoulder branch (the other is regular)
            assert x[5] == pytest.approx(x0[5], abs=1e-12)
            kept += 1
    assert kept >= 15


def test_shoulder_and_elbow_singularities_are_never_wrong():
    """The wrist point in the shoulder's singular plane, or the elbow stretched: a solution
    reproduces the pose, or there is none (the numeric solver takes over) -- and the
    controller reaches every such target."""
    kin, arm = _arm("arm6")
    mod = controller_module("arm6")
    rng = np.random.default_rng(9)
    targets = []
    for q in _random_q(kin, rng, 10):
        q[1:4] = (-math.pi / 2, 0.0, math.pi / 2)  # straight up: x1·p5 = 0, R = d4
        targets.append(q.copy())
        q[1:4] = (rng.uniform(-3, 3), 0.0, rng.uniform(-3, 3))  # θ3 = 0: stretched elbow
        targets.append(q.copy())
    used = 0
    for q in targets:
        T = ur5_dh(q)
        x = arm.solve(T, _random_q(kin, rng, 1)[0])
        if x is not None:
            used += 1
            assert _pose_error(ur5_dh(x), T) < 1e-9
        robot = mod.Robot()
        pose = robot.forward(robot.inverse(T))
        assert _pose_error(pose, T) < 1e-8
    assert used >= len(targets) // 2


def test_point_target_keeps_the_orientation():
    kin, arm = _arm("arm6")
    x0 = np.array([0.3, -1.2, 1.4, -0.6, 1.2, 0.1])
    point = np.array([0.3, 0.25, 0.4])
    x = arm.solve(point, x0)
    assert x is not None
    T = kin.pose(x)
    np.testing.assert_allclose(T[:3, 3], point, atol=1e-9)
    np.testing.assert_allclose(T[:3, :3], kin.pose(x0)[:3, :3], atol=1e-9)


def test_unreachable_pose_has_no_closed_form_solution():
    kin, arm = _arm("arm6")
    assert arm.solve(pose_matrix((3.0, 0.0, 0.5)), np.zeros(6)) is None


# --------------------------------------------------------------------------- controller
@pytest.mark.parametrize("which", ["arm6", "ur10"])
def test_controller_inverse_round_trips_200_full_poses(which):
    if which == "arm6":
        mod, kin = controller_module("arm6"), Kinematics(analysis("arm6").runtime)
    else:
        a, mod = _compiled(UR10_TEXT, "ur10")
        kin = Kinematics(a.runtime)
    assert "class URArm" in Path(mod.__file__).read_text()
    robot = mod.Robot()
    arm = robot.kinematics.ur_arm
    assert arm is not None
    closed_form = 0
    solve = arm.solve

    def counting(T, x0):
        nonlocal closed_form
        x = solve(T, x0)
        closed_form += x is not None
        return x

    arm.solve = counting
    rng = np.random.default_rng(10)
    for q in _random_q(kin, rng, 200):
        T = kin.pose(q)
        values = robot.inverse(T)
        x = np.zeros(kin.n)
        for name, value in values.items():
            x[kin.index[name]] = value
        assert np.all(x >= kin.lo) and np.all(x <= kin.hi)
        assert _pose_error(robot.forward(values), T) < 1e-9
    assert closed_form == 200
