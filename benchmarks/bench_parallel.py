"""Parallel robots outside the examples (#16): IK and FK medians in µs with success beside
every time.  Run: ``python benchmarks/bench_parallel.py [--count 1000] [--only STEM ...]``.

Targets: random motor values around home (up to ±25 % of each motor's range) that
``forward`` assembles from home; their end-effector pose (a point for a position task) is
the target.  IK is ``Robot().inverse`` from home (it checks its answer with ``forward``);
success: ``forward`` of the answer within 1e-6 of the target.  FK is ``forward`` of the
drawn values from home; success: it assembles.  A robot solved by the numeric path is
given a time budget (``--budget`` s per robot), so its count may be smaller.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mperl_compiler import pipeline  # noqa: E402
from mperl_compiler.frontend import load  # noqa: E402
from tests.robots import import_controller  # noqa: E402

ROBOTS = ["linear_delta", "three_rrr", "hexapod_6rus", "tripod_3prs", "cable4_planar"]


def _miss(T: np.ndarray, target: np.ndarray) -> float:
    if target.shape == (3,):
        return float(np.max(np.abs(T[:3, 3] - target)))
    return float(np.max(np.abs(T - target)))


def bench(stem: str, count: int, budget: float, folder: str) -> dict:
    a = pipeline.analyse(load(str(ROOT / "tests" / "other_robots" / f"{stem}.mperl")), {})
    robot = import_controller(a, folder, "bench").Robot()
    kin = robot.kinematics
    act = kin.actuated
    lo, hi = kin.lo[act], kin.hi[act]
    home = np.array(a.home)[act]
    point = len(kin.task_rows) == 3
    rng = np.random.default_rng(0)
    fk, fk_ok, ik, ik_ok, drawn = [], 0, [], 0, 0
    start = time.perf_counter()
    while len(ik) < count and time.perf_counter() - start < budget:
        drawn += 1
        v = np.clip(home + rng.uniform(-0.25, 0.25, len(act)) * (hi - lo), lo, hi)
        values = dict(zip(robot.actuators, v.tolist()))
        t0 = time.perf_counter()
        try:
            T = robot.forward(values)
            fk_ok += 1
        except Exception:  # noqa: BLE001 -- not assembled from home: not a target
            fk.append(time.perf_counter() - t0)
            continue
        fk.append(time.perf_counter() - t0)
        target = T[:3, 3].copy() if point else T
        t0 = time.perf_counter()
        try:
            q = robot.inverse(target)
            ik.append(time.perf_counter() - t0)
            ik_ok += _miss(robot.forward(q), target) <= 1e-6
        except Exception:  # noqa: BLE001 -- a failure, counted
            ik.append(time.perf_counter() - t0)
    legs = type(kin.legs).__name__ if kin.legs is not None else "numeric"
    return {
        "robot": stem,
        "solver": legs,
        "ik": np.median(ik) * 1e6,
        "ik90": np.percentile(ik, 90) * 1e6,
        "ik_ok": 100.0 * ik_ok / max(len(ik), 1),
        "n": len(ik),
        "fk": np.median(fk) * 1e6,
        "fk90": np.percentile(fk, 90) * 1e6,
        "fk_ok": 100.0 * fk_ok / max(drawn, 1),
        "drawn": drawn,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=1000)
    parser.add_argument("--budget", type=float, default=60.0)
    parser.add_argument("--only", nargs="*", default=ROBOTS)
    args = parser.parse_args()
    print(
        "| robot | solver | IK median µs | IK p90 µs | IK success | FK median µs | FK p90 µs"
        " | FK assembles |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as folder:
        for stem in args.only:
            r = bench(stem, args.count, args.budget, folder)
            print(
                f"| {r['robot']} | {r['solver']} | {r['ik']:.0f} | {r['ik90']:.0f}"
                f" | {r['ik_ok']:.1f} % (n={r['n']}) | {r['fk']:.0f} | {r['fk90']:.0f}"
                f" | {r['fk_ok']:.1f} % (n={r['drawn']}) |",
                flush=True,
            )


if __name__ == "__main__":
    main()
