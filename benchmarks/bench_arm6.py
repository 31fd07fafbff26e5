"""A six-joint arm (UR5, standard DH) side by side in one process: our generated controller,
roboticstoolbox-python's C++ ``ETS.ik_LM`` (tol=1e-14) and ikpy, on the same full-pose
targets (forward kinematics of joint vectors drawn with one seed).  Prints a markdown table.

Run: ``python benchmarks/bench_arm6.py [--count 200]``  (``pip install .[bench]`` first).

Each solver gets the same start for every target: ours the robot's home state (a fresh
``Robot()``), rtb and ikpy the same joint vector (ikpy's ``initial_position``; rtb's ``q0``).
Success: the solution's pose within 1e-6 m and 1e-6 rad of the target and inside the limits.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tests.robots import controller_module  # noqa: E402
from tests.runtime.test_kinematics import ur5_dh  # noqa: E402

D = [0.089159, 0, 0, 0.10915, 0.09465, 0.0823]
A = [0, -0.425, -0.39225, 0, 0, 0]
ALPHA = [math.pi / 2, 0, 0, math.pi / 2, -math.pi / 2, 0]


def pose_error(T: np.ndarray, target: np.ndarray) -> float:
    cos = np.clip((np.trace(T[:3, :3].T @ target[:3, :3]) - 1) / 2, -1, 1)
    return max(float(np.linalg.norm(T[:3, 3] - target[:3, 3])), math.acos(cos))


def bench_ours(targets, q0):
    mod = controller_module("arm6")
    robot = mod.Robot()
    names = robot.actuators
    home = robot.joint_values.copy()
    home[:] = q0
    times, ok = [], 0
    for T in targets:
        robot.joint_values = home.copy()
        t0 = time.perf_counter()
        try:
            q = robot.inverse(T)
        except mod.Unreachable:
            times.append(time.perf_counter() - t0)
            continue
        times.append(time.perf_counter() - t0)
        qv = [q[n] for n in names]
        ok += pose_error(ur5_dh(qv), T) < 1e-6 and all(-math.pi <= v <= math.pi for v in qv)
    return times, ok


def bench_rtb(targets, q0):
    import roboticstoolbox as rtb

    # The same geometry as ours (rtb's bundled UR5 has d1 = 0.08946, a later datasheet value).
    robot = rtb.DHRobot(
        [rtb.RevoluteDH(d=D[i], a=A[i], alpha=ALPHA[i], qlim=[-math.pi, math.pi]) for i in range(6)]
    )
    ets = robot.ets()
    times, ok = [], 0
    for T in targets:
        t0 = time.perf_counter()
        sol = ets.ik_LM(T, q0=q0, tol=1e-14)
        times.append(time.perf_counter() - t0)
        if sol.success:
            ok += pose_error(ur5_dh(sol.q), T) < 1e-6
    return times, ok


def bench_ikpy(targets, q0):
    from ikpy.chain import Chain
    from ikpy.link import OriginLink, URDFLink

    links = [OriginLink()]
    # Standard DH: joint i turns about z after the previous link's T(a, 0, d)·Rx(alpha).
    prev_a, prev_d, prev_alpha = 0.0, 0.0, 0.0
    for i in range(6):
        links.append(
            URDFLink(
                name=f"j{i + 1}",
                origin_translation=[prev_a, 0, prev_d],
                origin_orientation=[prev_alpha, 0, 0],
                rotation=[0, 0, 1],
                bounds=(-math.pi, math.pi),
            )
        )
        prev_a, prev_d, prev_alpha = A[i], D[i], ALPHA[i]
    links.append(
        URDFLink(
            name="tool",
            origin_translation=[prev_a, 0, prev_d],
            origin_orientation=[prev_alpha, 0, 0],
            joint_type="fixed",
        )
    )
    chain = Chain(links, active_links_mask=[False] + [True] * 6 + [False])
    times, ok = [], 0
    start = [0.0, *q0, 0.0]
    for T in targets:
        t0 = time.perf_counter()
        q = chain.inverse_kinematics(
            T[:3, 3], T[:3, :3], orientation_mode="all", initial_position=start
        )
        times.append(time.perf_counter() - t0)
        ok += pose_error(ur5_dh(q[1:7]), T) < 1e-6
    return times, ok


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--count", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    qs = rng.uniform(-math.pi, math.pi, (args.count, 6))
    targets = [ur5_dh(q) for q in qs]
    q0 = np.array([0.3, -1.2, 1.4, -0.6, 1.2, 0.1])  # a non-singular start, shared by all
    rows = []
    for name, fn in (
        ("mperl (ours)", bench_ours),
        ("roboticstoolbox ik_LM (C++)", bench_rtb),
        ("ikpy", bench_ikpy),
    ):
        try:
            times, ok = fn(targets, q0)
        except ImportError as e:
            rows.append((name, None, None, f"not installed ({e.name})"))
            continue
        rows.append(
            (
                name,
                statistics.median(times) * 1e6,
                float(np.percentile(times, 90)) * 1e6,
                f"{100 * ok / len(targets):.1f} %",
            )
        )
    ours = rows[0][1]
    print(f"UR5 full-pose IK, {args.count} targets, seed {args.seed}\n")
    print("| solver | median µs | p90 µs | success | median vs ours |")
    print("|---|---:|---:|---:|---:|")
    for name, med, p90, success in rows:
        if med is None:
            print(f"| {name} | - | - | {success} | - |")
        else:
            print(f"| {name} | {med:.0f} | {p90:.0f} | {success} | {med / ours:.2f} |")


if __name__ == "__main__":
    main()
