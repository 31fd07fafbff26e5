"""Motor loads against independent math: a two-link arm's gravity torques by hand, virtual
work through the actuator Jacobian, and finite differences of the potential energy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.diagnostics import CompileError
from mperl_compiler.frontend import load
from mperl_compiler.model.build import component_poses
from mperl_compiler.runtime.frames import KinematicFrame
from mperl_compiler.runtime.statics import MotorLoads
from tests.robots import ROOT, import_controller

G = 9.81
TWO_LINK = """
R1 = Revolute(pitch in (-pi, pi), actuated)
B1 = Beam(length=1)
R2 = Revolute(pitch in (-pi, pi), actuated)
B2 = Beam(length=0.8)
Tip = Link()
Arm = R1 -> B1 -> R2 -> B2 -> Tip
Anchor(R1, (0, 0, 0))
EndEffector(Tip)
"""


def _analyse(tmp_path, text: str, name: str = "robot"):
    path = tmp_path / f"{name}.mperl"
    path.write_text(text)
    program = load(str(path))
    return pipeline.analyse(program, dict(program.options))


def _example(stem: str, extra: str = ""):
    text = (ROOT / "examples" / f"{stem}.mperl").read_text() + extra
    program = load(f"{stem}.mperl", text)
    return pipeline.analyse(program, dict(program.options))


def _configuration(a, values: dict) -> np.ndarray:
    kin = a.kinematics()
    x = a.home.copy()
    for name, v in values.items():
        x[kin.index[name]] = v
    return x


def _placed(loads: dict, n: int, x: np.ndarray) -> tuple[list, list]:
    """Each loads frame's world pose at ``x`` (composed along its parents, one 4x4 product
    each) and the variables that move it (its own and its ancestors')."""
    poses, moved = [], []
    for d in loads["frames"]:
        frame, p = KinematicFrame(d, n), d.get("parent", -1)
        T = frame.evaluate(x[None, :], jacobian=False)[0][0]
        poses.append(T if p < 0 else poses[p] @ T)
        moved.append(set(frame.variables) | (moved[p] if p >= 0 else set()))
    return poses, moved


def test_two_link_payload_by_hand(tmp_path):
    a = _analyse(tmp_path, TWO_LINK + "Settings(scale=0.1)\n")
    statics = MotorLoads(a.kinematics(), a.runtime["loads"])
    q1, q2, m, s = 0.3, 0.5, 0.5, 0.1
    x = _configuration(a, {"R1.pitch": q1, "R2.pitch": q2})
    # R_y(θ) turns x towards -z: the tip is at height -s·(L1 sin q1 + L2 sin(q1 + q2)), so
    # V = m g z and τ = ∂V/∂q.
    tau1 = -m * G * s * (1.0 * math.cos(q1) + 0.8 * math.cos(q1 + q2))
    tau2 = -m * G * s * 0.8 * math.cos(q1 + q2)
    payload = statics.loads(x, m) - statics.loads(x, 0.0)
    assert payload == pytest.approx([tau1, tau2], rel=1e-9, abs=1e-12)


def test_two_link_parts_by_hand(tmp_path):
    """Every mass the compiler found, its torque about each joint upstream summed by the
    textbook formula τ_j = -Σ ((p - o_j) × m g)·a_j, positions from the compiler's own
    component frames (not the statics' Jacobians)."""
    a = _analyse(tmp_path, TWO_LINK)
    loads = a.runtime["loads"]
    statics = MotorLoads(a.kinematics(), loads)
    x = _configuration(a, {"R1.pitch": -0.7, "R2.pitch": 1.1})
    poses = component_poses(a.model, a.statics, x)
    placed, moved = _placed(loads, a.kinematics().n, x)
    g = np.array(loads["gravity"])
    index = a.kinematics().index
    joints = {"R1": index["R1.pitch"], "R2": index["R2.pitch"]}
    expected = np.zeros(2)
    assert len(loads["masses"]) >= 4  # two housings, two beams
    for k, px, py, pz, mass in loads["masses"]:
        T = placed[int(k)]
        p = T[:3, :3] @ [px, py, pz] + T[:3, 3]
        moved_by = moved[int(k)]  # the joints between it and the anchor
        for j, (joint, var) in enumerate(joints.items()):
            if var in moved_by:
                o = poses[joint][0][:3, 3]
                axis = poses[joint][0][:3, 1]  # pitch: the local y axis
                expected[j] -= np.cross(p - o, mass * g) @ axis
    expected *= 0.1  # the print's lever arms
    assert statics.loads(x, 0.0) == pytest.approx(expected, rel=1e-9, abs=1e-12)


def _potential(statics: MotorLoads, x: np.ndarray, payload: float) -> float:
    """-Σ m g·p over the mass points and the payload (model metres)."""
    q = x[None, :]
    V = 0.0
    placed = []
    for frame, p in zip(statics.frames, statics.parent):
        T = frame.evaluate(q, jacobian=False)[0][0]
        placed.append(T if p < 0 else placed[p] @ T)
    for k, px, py, pz, mass in statics.masses:
        T = placed[int(k)]
        V -= mass * statics.gravity @ (T[:3, :3] @ [px, py, pz] + T[:3, 3])
    kin = statics.kin
    V -= payload * statics.gravity @ kin.frames[kin.ee].evaluate(q, jacobian=False)[0][0][:3, 3]
    return float(V)


@pytest.mark.parametrize(
    "stem, extra",
    [
        ("dual_scara", "Settings(gravity=(0, -9.81, 0))\n"),  # the five-bar on a wall
        ("delta", ""),
        ("planar_3rpr", "Settings(gravity=(0, -9.81, 0))\n"),
        ("gough_stewart", "Settings(payload=0.3)\n"),
    ],
)
def test_finite_differences_of_potential_energy(stem, extra, tmp_path):
    """τ_k = dV/dq_k along the mechanism: the actuators moved one at a time, the passive
    joints re-solved by the controller's ``forward`` (its own assembly), V differenced."""
    a = _example(stem, extra)
    module = import_controller(a, str(tmp_path), f"fd_{stem}")
    robot = module.Robot()
    statics = MotorLoads(a.kinematics(), a.runtime["loads"])
    payload = a.runtime["loads"]["payload"]
    tau = statics.loads(robot._configuration(None), payload)
    h = 1e-5
    for k, name in enumerate(robot.actuators):
        V = []
        for sign in (1, -1):
            q = dict(robot.configuration)
            q[name] += sign * h
            V.append(_potential(statics, robot._configuration(q), payload))
        fd = (V[0] - V[1]) / (2 * h) * statics.factor[k]
        assert tau[k] == pytest.approx(fd, rel=1e-4, abs=1e-7 * max(1.0, np.abs(tau).max()))
    assert np.abs(tau).max() > 0  # something to hold


@pytest.mark.parametrize("stem", ["gough_stewart", "delta", "cable_robot"])
def test_virtual_work_through_the_actuator_jacobian(stem, tmp_path):
    """A payload's share of the loads is Jᵀ of its weight: τ·δq = -w·δp with J the
    controller's actuator Jacobian (its velocity map, another code path)."""
    a = _example(stem)
    module = import_controller(a, str(tmp_path), f"vw_{stem}")
    robot = module.Robot()
    m = 0.4
    loads0 = robot.motor_loads()
    loads1 = robot.motor_loads(payload=m)
    share = np.array([loads1[n]["load"] - loads0[n]["load"] for n in robot.actuators])
    J = robot.jacobian()[:3]
    g = np.array(a.runtime["loads"]["gravity"])
    expected = -m * g @ J  # dV/dq of the payload (forces: per metre of slide or cable)
    if stem == "delta":
        expected *= a.runtime["loads"]["scale"]  # torques: the printed lever arms
    assert share == pytest.approx(expected, rel=1e-6, abs=1e-9)


def test_passive_joints_carry_no_torque(tmp_path):
    """A five-bar on a wall: its motors hold what its two arms and the joint weigh, nothing
    is left on the passive joints (the virtual work balances on every motion)."""
    a = _example("dual_scara", "Settings(gravity=(0, -9.81, 0), payload=0.1)\n")
    kin = a.kinematics()
    statics = MotorLoads(kin, a.runtime["loads"])
    x = a.home
    grad = statics.gradient(x, 0.1)
    poses, jacs = kin.evaluate(x[None, :])
    G = np.concatenate([c.residual(poses, jacs)[1][0] for c in kin.closures])
    tau = statics.loads(x, 0.1) / statics.factor
    # Generalised forces: the motors' τ at their joints, nothing at the passive ones;
    # equilibrium: ∇V − τ lies in the closure forces' span (rows of G).
    forces = np.zeros(kin.n)
    forces[kin.actuated] = tau
    residual = grad - forces
    lam, *_ = np.linalg.lstsq(G.T, residual, rcond=None)
    assert np.linalg.norm(G.T @ lam - residual) < 1e-9 * max(1.0, np.linalg.norm(grad))


def test_arm6_says_whether_its_motors_hold_it():
    a = _example("arm6")
    line = pipeline.summary_text(a)
    assert "motor loads at home" in line
    assert ("the motors hold it" in line) != ("the motors do NOT hold it" in line)
    weak = [n for n, v in a.motor_loads["home"].items() if v["share"] > 1.0]
    assert weak  # 28BYJ-48s at this scale: the shoulder and the elbow cannot hold the arm
    for name in weak:  # each is named with its share, and told what to do
        share = a.motor_loads["home"][name]["share"]
        assert f"{name} needs {share:.1f} times its rating" in line
    assert "Settings(motor=" in line or "Settings(scale=" in line
    # NEMA 17s weigh eight times as much but hold twelve times the torque: J2's share falls.
    strong = _example("arm6", 'Settings(motor="nema17")\n')
    weak_share = a.motor_loads["home"]["J2.yaw"]["share"]
    assert strong.motor_loads["home"]["J2.yaw"]["share"] < weak_share / 2


def test_check_warns_an_overloaded_motor(tmp_path):
    a = _analyse(tmp_path, TWO_LINK + "Settings(payload=2)\n")
    texts = [w.message for w in a.warnings]
    assert any(
        "R1.pitch cannot hold the robot at home" in t and "times its rated" in t for t in texts
    )


@pytest.mark.parametrize(
    "setting, message",
    [
        ("payload=-1", "payload must be a mass in kilograms from 0 to 100"),
        ("clearance=5", "clearance must be a gap in millimetres from 0 to 2"),
        ("infill=1.5", "infill must be a share from 0 to 1"),
        ("gravity=(0, 0)", "gravity must be three accelerations"),
        ('motor="nema23"', "motor must be a stepper of the hardware table"),
    ],
)
def test_settings_are_range_checked(setting, message, tmp_path):
    path = tmp_path / "bad.mperl"
    path.write_text(TWO_LINK + f"Settings({setting})\n")
    with pytest.raises(CompileError, match=message.replace("(", r"\(")):
        load(str(path))


def test_motor_loads_in_the_controller(tmp_path):
    a = _analyse(tmp_path, TWO_LINK, "two_link")
    module = import_controller(a, str(tmp_path), "ml")
    robot = module.Robot()
    loads = robot.motor_loads({"R1.pitch": 0.2, "R2.pitch": 0.1}, payload=0.05)
    assert set(loads) == {"R1.pitch", "R2.pitch"}
    for v in loads.values():
        assert v["unit"] == "N·m" and v["rated"] == pytest.approx(0.0343)
        assert v["share"] == pytest.approx(abs(v["load"]) / v["rated"])
    with pytest.raises(module.ArgumentError):
        robot.motor_loads(payload=-1)


def _from_the_world(loads: dict) -> list[dict]:
    """The loads frames as the statics had them before the tree: each one a single frame
    from the world (its ancestors' constants and motions joined in front of its own)."""
    flat: list[dict] = []
    for d in loads["frames"]:
        p = d.get("parent", -1)
        if p < 0:
            flat.append({"name": d["name"], "consts": d["consts"], "ops": d["ops"]})
            continue
        up = flat[p]
        joint = (np.asarray(up["consts"][-1]) @ np.asarray(d["consts"][0])).tolist()
        consts = [*up["consts"][:-1], joint, *d["consts"][1:]]
        flat.append({"name": d["name"], "consts": consts, "ops": [*up["ops"], *d["ops"]]})
    return flat


def _jacobian_gradient(statics: MotorLoads, x: np.ndarray, payload: float) -> np.ndarray:
    """∇V the way the statics worked it out before the tree: every mass frame from the
    world with its full Jacobian (``Kinematics.angular_rates`` for the balls), a point's
    velocity v + ω × r."""
    kin = statics.kin
    flat = _from_the_world(statics.loads_data)
    jacs, poses = {}, {}
    for k in {int(row[0]) for row in statics.masses}:  # (the frames that carry a part)
        poses[k], jacs[k] = KinematicFrame(flat[k], kin.n).evaluate(x[None, :])
    jacs[-1] = kin.frames[kin.ee].evaluate(x[None, :])[1]
    jacs = kin.angular_rates(jacs)
    grad = np.zeros(kin.n)
    for k, px, py, pz, mass in statics.masses:
        T, J = poses[int(k)][0], jacs[int(k)][0]
        r = T[:3, :3] @ [px, py, pz]
        skew = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
        grad -= mass * (statics.gravity @ (J[:3] - skew @ J[3:]))
    return grad - payload * (statics.gravity @ jacs[-1][0][:3])


BRANCHED = [
    *(ROOT / "examples" / f"{s}.mperl" for s in ("dual_scara", "arm6", "delta", "gough_stewart")),
    *(ROOT / "examples" / f"{s}.mperl" for s in ("single_scara", "planar_3rpr", "cable_robot")),
    ROOT / "tests" / "other_robots" / "three_rrr.mperl",  # three legs from one base
    ROOT / "tests" / "other_robots" / "hexapod_6rus.mperl",  # six legs, ball joints
]


@pytest.mark.parametrize("path", BRANCHED, ids=lambda p: p.stem)
def test_the_tree_gives_what_the_jacobians_gave(path):
    """The loads from the frames' tree (subtree masses and moments) equal, to 1e-10, the
    gradient of every mass frame's full Jacobian from the world (the old way) at home and
    at three configurations near it, with a payload."""
    program = load(str(path))
    a = pipeline.analyse(program, dict(program.options))
    loads = a.runtime["loads"]
    assert any(d.get("parent", -1) >= 0 for d in loads["frames"])  # a tree, not paths
    statics = MotorLoads(a.kinematics(), loads)
    statics.loads_data = loads
    rng = np.random.default_rng(2)
    X = [a.home, *(a.home + 0.05 * rng.standard_normal(a.home.size) for _ in range(3))]
    for x in X:  # (not assembled: the gradient is defined off the closures too)
        old = _jacobian_gradient(statics, x, 0.25)
        new = statics.gradient(x, 0.25)
        assert new == pytest.approx(old, rel=1e-10, abs=1e-10 * max(1.0, np.abs(old).max()))


def test_a_chain_past_the_old_cap_gets_its_loads():
    """300 components (the cap was 200): the loads are worked out, in the summary, and
    equal the Jacobian way's (gravity across the yaw axes, so every joint carries some)."""
    from benchmarks.bench_limits import chain
    from mperl_compiler.analysis.statics import summary_line

    program = load("chain.mperl", chain(150, 6, "Settings(gravity=(0, -9.81, 0))\n"))
    a = pipeline.analyse(program, {**program.options, "allow_underactuated": True})
    assert len(a.model.components) == 300 and a.motor_loads is not None
    assert "motor loads at home" in summary_line(a)
    statics = MotorLoads(a.kinematics(), a.runtime["loads"])
    statics.loads_data = a.runtime["loads"]
    old = _jacobian_gradient(statics, a.home, 0.1)
    new = statics.gradient(a.home, 0.1)
    assert np.abs(old[:6]).min() > 0
    assert new == pytest.approx(old, rel=1e-10, abs=1e-10 * np.abs(old).max())
