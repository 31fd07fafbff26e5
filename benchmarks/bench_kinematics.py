"""Forward and inverse kinematics of every example: median / p90 in µs and success rate,
beside the MPERL paper's Table II (ms, mean over 20).  Run: ``python benchmarks/bench_kinematics.py``.

Targets are drawn as in the tests: random assembled configurations near home (in home's
assembly mode, away from singularities), their end-effector pose the target; each IK starts
from the robot's home state, as a fresh ``Robot()`` would.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks.paper import paper_row  # noqa: E402
from tests.robots import ROBOTS, analysis, controller_module, random_configurations  # noqa: E402

EXAMPLES = ROBOTS


def tracking(mod, task: str, steps: int = 60, seed: int = 3) -> float:
    """Median IK time while following a random walk of small steps from home (the
    controller's everyday use: each target near the current state).  Each target is the
    pose of a configuration perturbed by 1 % of every joint's range and snapped back onto
    the closures, so it is reachable; ``move`` then adopts it."""
    robot = mod.Robot()
    kin = robot.kinematics
    rng = np.random.default_rng(seed)
    span = np.where(np.isfinite(kin.hi - kin.lo), kin.hi - kin.lo, 1.0)
    times = []
    for _ in range(steps):
        x = robot.joint_values.copy()
        x[kin.solvable] += rng.normal(size=kin.solvable.size) * 0.01 * span[kin.solvable]
        x, ok = kin.project(np.clip(x, kin.lo, kin.hi))
        if not ok:
            continue
        T = kin.pose(x)
        target = T[:3, 3].copy() if task == "position" else T
        t0 = time.perf_counter()
        try:
            robot.inverse(target)
        except mod.Unreachable:
            continue
        times.append(time.perf_counter() - t0)
        robot.move(target)
    return statistics.median(times) * 1e6 if times else float("nan")


def batched(mod, kin, configs, task: str, copies: int = 10):
    """``inverse_many`` from home on the targets, ``copies`` times over in one call (each
    entry solved in full: nothing is cached): time per target, and the share whose
    ``forward`` lands on its target within 1e-6."""
    poses = [kin.pose(x) for x in configs] * copies
    targets = [T[:3, 3].copy() if task == "position" else T for T in poses]
    robot = mod.Robot()
    t0 = time.perf_counter()
    values, reached = robot.inverse_many(targets)
    per_target = (time.perf_counter() - t0) / len(targets) * 1e6
    good = 0
    for T, row, ok in zip(poses, values, reached):
        if ok:
            pose = robot.forward(dict(zip(robot.actuators, row)))
            err = np.max(np.abs(pose[:3, 3] - T[:3, 3]))
            if task == "pose":
                err = max(err, np.max(np.abs(pose[:3, :3] - T[:3, :3])))
            good += err < 1e-6
    return per_target, good / len(targets), len(targets)


def percentile(values, p):
    return float(np.percentile(values, p))


def bench(stem: str, count: int):
    a = analysis(stem)
    mod = controller_module(stem)
    kin, configs = random_configurations(stem, count, seed=11)
    robot = mod.Robot()
    home = robot.joint_values.copy()
    ik_times, fk_times, move_times, ok = [], [], [], 0
    for x in configs:
        T = kin.pose(x)
        target = T[:3, 3].copy() if a.mobility.task == "position" else T
        robot.joint_values = home.copy()
        t0 = time.perf_counter()
        try:
            q = robot.inverse(target)
        except mod.Unreachable:
            ik_times.append(time.perf_counter() - t0)
            continue
        ik_times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        pose = robot.forward(q)
        fk_times.append(time.perf_counter() - t0)
        err = np.max(np.abs(pose[:3, 3] - T[:3, 3]))
        if a.mobility.task == "pose":
            err = max(err, np.max(np.abs(pose[:3, :3] - T[:3, :3])))
        ok += err < 1e-6
        robot.joint_values = home.copy()
        t0 = time.perf_counter()
        try:  # inverse, the check that the motors moved straight get there, and the drive
            robot.move(target)
        except mod.Unreachable:
            pass
        move_times.append(time.perf_counter() - t0)
    track = tracking(mod, a.mobility.task)
    batch_us, batch_ok, batch_n = batched(mod, kin, configs, a.mobility.task)
    return {
        "robot": stem,
        "batch_us": batch_us,
        "batch_success": batch_ok,
        "batch_n": batch_n,
        "track_ik_median_us": track,
        "ik_median_us": statistics.median(ik_times) * 1e6,
        "ik_p90_us": percentile(ik_times, 90) * 1e6,
        "fk_median_us": statistics.median(fk_times) * 1e6 if fk_times else float("nan"),
        "fk_p90_us": percentile(fk_times, 90) * 1e6 if fk_times else float("nan"),
        "move_median_us": statistics.median(move_times) * 1e6,
        "success": ok / len(configs),
        "n": len(configs),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--count", type=int, default=100)
    parser.add_argument("--only", nargs="*")
    args = parser.parse_args()
    rows = [bench(stem, args.count) for stem in (args.only or EXAMPLES)]
    print(
        "| robot | IK median µs | IK p90 µs | FK median µs | FK p90 µs | success |"
        " move median µs | IK tracking, median µs | IK batched, µs per target (success) |"
        " paper IK LS ms | paper IK CCD ms | paper FK ms |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        p = paper_row(r["robot"])
        print(
            f"| {r['robot']} | {r['ik_median_us']:.0f} | {r['ik_p90_us']:.0f} | "
            f"{r['fk_median_us']:.0f} | {r['fk_p90_us']:.0f} | {100 * r['success']:.1f} % "
            f"(n={r['n']}) | {r['move_median_us']:.0f} | {r['track_ik_median_us']:.0f} |"
            f" {r['batch_us']:.0f}"
            f" ({100 * r['batch_success']:.1f} %, n={r['batch_n']}) |"
            f" {p.get('ik_least_squares_ms', '-')} | {p.get('ik_ccd_ms', '-')} | "
            f"{p.get('fk_dreal_ms', '-')} |"
        )


if __name__ == "__main__":
    main()
