"""Serial arms that are not UR-shaped, side by side in one process: our generated controller
against roboticstoolbox-python's C++ ``ETS.ik_LM`` on the same targets.  Prints a markdown
table.

Run: ``python benchmarks/bench_serial.py [--count 200]`` (``pip install .[bench,test]``).

Arms: real URDFs from the ``example-robot-data`` package, imported with ``mperlc import``
(Franka Panda, Kinova Jaco 6-joint, xArm7, Unitree Z1, the Romeo humanoid's left arm), and
random arms drawn by seed (random link offsets and rotations between joints whose axes are
random, 6 and 7 joints), plus the UR5 (closed form) for reference.  rtb gets the very same
kinematics: its ETS is built from our compiled model's end-effector frame (the constant
matrices as ``ET.SE3``, the joint motions as ``ET.Rx/Ry/Rz/tx/ty/tz``), and its forward
kinematics is checked against ours.

Targets: forward kinematics of joint vectors drawn uniformly inside the limits (so every
target is reachable).  Every solver starts from the robot's home (a fresh ``Robot()``; rtb's
``q0``), every target.  Success, the same for both: the solution inside the joint limits and
its pose within 1e-9 of the target (position in metres and turn in radians, each).  rtb runs
with ``tol=1e-20`` (its error measure is ``½ eᵀe``), joint limits on, its default 30
iterations and 100 searches.  "nearest" counts targets whose answer is no farther from home
(joint-space norm) than the target's own configuration.

Times are the CPU time of this process per call (``time.process_time``), for both solvers:
on a shared machine the wall clock mostly measures the other users' load.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mperl_compiler import pipeline  # noqa: E402
from mperl_compiler.frontend import load  # noqa: E402
from mperl_compiler.importers.urdf import import_urdf  # noqa: E402
from tests.robots import import_controller  # noqa: E402
from tests.test_urdf_import import ARMS, ERD  # noqa: E402

REAL = ["panda", "kinova", "xarm7", "z1", "romeo_arm"]
SUCCESS = 1e-9


def random_arm_source(seed: int, joints: int) -> str:
    """A serial arm with random link offsets and a random joint axis per joint (each joint
    a ``Revolute(yaw)`` between random ``Link`` rotations), limits ±(2..3) rad."""
    rng = np.random.default_rng(seed)
    lines = [f"# random arm {seed}: {joints} joints, random offsets and axes"]
    chain = []
    for k in range(joints):
        lo = -float(rng.uniform(2.0, 3.0))
        lines.append(f"J{k + 1} = Revolute(yaw in ({lo:.4f}, {-lo:.4f}), actuated)")
        x, y, z = rng.uniform(-0.25, 0.25, 3)
        r, p, w = rng.uniform(-math.pi, math.pi, 3)
        chain.append(
            f"Link(x={x:.4f}, y={y:.4f}, z={z + 0.15:.4f}, roll={r:.4f}, pitch={p:.4f}, yaw={w:.4f})"
        )
        chain.append(f"J{k + 1}")
    chain.append("Link(z=0.1)")
    lines.append("Arm = (\n    " + "\n    -> ".join(chain) + "\n)")
    lines += ["Anchor(Arm.head, (0, 0, 0))", "EndEffector(Arm.tail)"]
    return "\n".join(lines) + "\n"


def compile_source(name: str, text: str, folder: Path):
    path = folder / f"{name}.mperl"
    path.write_text(text)
    return import_controller(pipeline.analyse(load(str(path)), {}), str(folder), "bench")


def rtb_ets(robot):
    """The end-effector frame of our model as a roboticstoolbox ETS (joint order = ours)."""
    from roboticstoolbox import ET

    frame = robot.MODEL["frames"][robot.MODEL["end_effector"]]
    order = [robot.kinematics.index[name] for name in robot.actuators]
    column = {var: k for k, var in enumerate(order)}
    ets = None

    def add(et):
        nonlocal ets
        ets = et if ets is None else ets * et

    eye = np.eye(4)
    for k, (kind, axis, var, coeff, offset) in enumerate(frame["ops"]):
        const = np.asarray(frame["consts"][k], dtype=float)
        if not np.allclose(const, eye, atol=0.0):
            add(ET.SE3(const))
        if coeff not in (1.0, -1.0) or offset != 0.0:
            raise ValueError("only unit joint motions are translated to rtb")
        make = [[ET.Rx, ET.Ry, ET.Rz], [ET.tx, ET.ty, ET.tz]][kind][axis]
        add(make(jindex=column[var], flip=coeff < 0))
    last = np.asarray(frame["consts"][-1], dtype=float)
    if not np.allclose(last, eye, atol=0.0):
        add(ET.SE3(last))
    ets.qlim = np.array([robot.limits[name] for name in robot.actuators]).T
    return ets


def pose_error(T: np.ndarray, target: np.ndarray) -> float:
    if target.shape == (3,):
        return float(np.linalg.norm(T[:3, 3] - target))
    # the angle between the orientations from the chord (acos of the trace has only ~1e-8
    # resolution near 0): |Ra - Rb|_F = 2·√2·sin(θ/2)
    chord = float(np.linalg.norm(T[:3, :3] - target[:3, :3]))
    angle = 2.0 * math.asin(min(1.0, chord / (2.0 * math.sqrt(2.0))))
    return max(float(np.linalg.norm(T[:3, 3] - target[:3, 3])), angle)


def run_arm(name: str, mod, count: int, seed: int, position: bool):
    robot = mod.Robot()
    names = robot.actuators
    lo = np.array([robot.limits[n][0] for n in names])
    hi = np.array([robot.limits[n][1] for n in names])
    home = np.array([robot.configuration[n] for n in names])
    rng = np.random.default_rng(seed)
    Q = rng.uniform(lo, hi, (count, len(names)))
    poses = [robot.forward(dict(zip(names, q))) for q in Q]
    targets = [T[:3, 3].copy() if position else T for T in poses]
    ets = rtb_ets(robot)
    fk_gap = max(float(np.abs(ets.eval(q) - T).max()) for q, T in zip(Q[:20], poses))
    assert fk_gap < 1e-12, f"{name}: rtb's ETS differs from our FK by {fk_gap}"
    state = robot.joint_values.copy()
    ours, ok, near = [], 0, 0
    for q_own, target in zip(Q, targets):
        robot.joint_values = state.copy()
        t0 = time.process_time()
        try:
            sol = robot.inverse(target)
        except mod.Unreachable:
            ours.append(time.process_time() - t0)
            continue
        ours.append(time.process_time() - t0)
        qv = np.array([sol[n] for n in names])
        good = pose_error(robot.forward(sol), target) <= SUCCESS
        ok += good and bool(np.all((qv >= lo) & (qv <= hi)))
        near += good and np.linalg.norm(qv - home) <= np.linalg.norm(q_own - home) + 1e-9
    mask = [1, 1, 1, 0, 0, 0] if position else None
    theirs, rok, rnear = [], 0, 0
    for q_own, target, T in zip(Q, targets, poses):
        goal = T.copy()
        t0 = time.process_time()
        q = ets.ik_LM(goal, q0=home, tol=1e-20, joint_limits=True, mask=mask).q
        theirs.append(time.process_time() - t0)
        good = pose_error(ets.eval(q), target) <= SUCCESS and bool(np.all((q >= lo) & (q <= hi)))
        rok += good
        rnear += good and np.linalg.norm(q - home) <= np.linalg.norm(q_own - home) + 1e-9
    return ours, ok, near, theirs, rok, rnear


def us(values, q=50):
    return statistics.median(values) * 1e6 if q == 50 else float(np.percentile(values, q)) * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--count", type=int, default=200)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--only", nargs="*", help="arm names to run")
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="mperl-bench-serial-"))
    arms: dict[str, object] = {}
    wanted = set(args.only or [])
    for name in ["ur5", *REAL]:
        if wanted and name not in wanted:
            continue  # compiled only when asked for (a compile is seconds)
        relative, tip = ARMS[name]
        path = ERD / relative
        arms[name] = compile_source(
            name, import_urdf(path.read_text(), str(path), tip).source, folder
        )
    for seed, joints in ((1, 6), (2, 6), (3, 6), (4, 7), (5, 7), (6, 7)):
        if wanted and f"random{seed}_{joints}R" not in wanted:
            continue
        arms[f"random{seed}_{joints}R"] = compile_source(
            f"random{seed}", random_arm_source(seed, joints), folder
        )
    print(
        "| arm | joints | task | ours median µs | ours p99 µs | ours success | ours nearest"
        " | rtb ik_LM median µs | rtb p99 µs | rtb success | rtb nearest | ours / rtb |"
    )
    print("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, mod in arms.items():
        if args.only and name not in args.only:
            continue
        for position in (False, True):
            ours, ok, near, theirs, rok, rnear = run_arm(name, mod, args.count, args.seed, position)
            n = args.count
            print(
                f"| {name} | {len(mod.Robot().actuators)} | {'point' if position else 'pose'}"
                f" | {us(ours):.0f} | {us(ours, 99):.0f} | {100 * ok / n:.1f} %"
                f" | {100 * near / n:.1f} % | {us(theirs):.0f} | {us(theirs, 99):.0f}"
                f" | {100 * rok / n:.1f} % | {100 * rnear / n:.1f} % | {us(ours) / us(theirs):.2f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
