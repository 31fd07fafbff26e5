"""Parallel robots outside the examples (#16): IK and FK medians in µs with success beside
every time.  Run: ``python benchmarks/bench_parallel.py [--count 1000] [--only STEM ...]``.

Targets: random motor values around home (up to ``--spread`` of each motor's range, 10 %
by default) that ``forward`` assembles from home; their end-effector pose is the target
(a pose for every robot, also where the task is a position: a 3-PRS's point fixes its
roll and pitch only to second order where it is level, so a point target is the numeric
solver's there).  "legs IK" is the closed-form legs' answer alone
(``Kinematics.solve_actuators``, what ``inverse`` computes before its check); "inverse" is
``Robot().inverse`` from home, which checks its answer with ``forward`` (the motors moved
there from home).  Success: ``forward`` of the answer within 1e-6 of the target.  FK is
``forward`` of the drawn values from home, timed where it assembles (the share that does
is in the last column).  Each robot has a time budget (``--budget`` s), so a robot on the
numeric path may have fewer targets.  Times are CPU time (``time.process_time``): the
machine is shared, so the load average is printed with the table.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mperl_compiler import pipeline  # noqa: E402
from mperl_compiler.frontend import load  # noqa: E402
from mperl_compiler.runtime.kinematics import Kinematics  # noqa: E402
from tests.robots import import_controller  # noqa: E402

ROBOTS = ["linear_delta", "three_rrr", "hexapod_6rus", "tripod_3prs", "cable4_planar"]


def _miss(T: np.ndarray, target: np.ndarray) -> float:
    if target.shape == (3,):
        return float(np.max(np.abs(T[:3, 3] - target)))
    return float(np.max(np.abs(T - target)))


def _ms(times: list, q: float = 50) -> float:
    return float(np.percentile(times, q)) * 1e6 if times else float("nan")


def bench(stem: str, count: int, budget: float, folder: str, spread: float) -> dict:
    path = ROOT / "tests" / "other_robots" / f"{stem}.mperl"
    if not path.exists():  # (benchmarks/robots/: not in the suites that build every robot)
        path = ROOT / "benchmarks" / "robots" / f"{stem}.mperl"
    if not path.exists():  # an example, for comparison (``--only cable_robot``)
        path = ROOT / "examples" / f"{stem}.mperl"
    a = pipeline.analyse(load(str(path)), {})
    robot = import_controller(a, folder, "bench").Robot()
    kin = robot.kinematics
    act = kin.actuated
    lo, hi = kin.lo[act], kin.hi[act]
    home = np.array(a.home)[act]
    rng = np.random.default_rng(0)
    span = np.where(np.isfinite(kin.hi - kin.lo), kin.hi - kin.lo, 2.0)
    # (the compiler's own solver draws them: a controller holds only what its robot uses)
    drawer = Kinematics(a.runtime) if kin.redundant else None
    fk, fk_ok, ik, ik_ok, drawn = [], 0, [], 0, 0
    legs_ik, legs_ok = [], 0
    start = time.process_time()
    while len(ik) < count and time.process_time() - start < budget:
        drawn += 1
        if kin.redundant:  # more motors than freedoms: values of an assembled configuration
            x = np.array(a.home) + rng.uniform(-spread, spread, kin.lo.size) * span
            x, assembled = drawer.project(x)
            if not assembled:
                continue
            v = x[act]
        else:
            v = np.clip(home + rng.uniform(-spread, spread, len(act)) * (hi - lo), lo, hi)
        values = dict(zip(robot.actuators, v.tolist()))
        t0 = time.process_time()
        try:
            T = robot.forward(values)
            fk_ok += 1
        except Exception:  # noqa: BLE001 -- not assembled from home: not a target
            continue
        fk.append(time.process_time() - t0)
        target = T  # (a pose: a 3-PRS's point task is ill-conditioned where it is level)
        t0 = time.process_time()
        x = kin.solve_actuators(robot.joint_values, target)
        legs_ik.append(time.process_time() - t0)
        if x is not None:
            answer = dict(zip(robot.actuators, x[act].tolist()))
            legs_ok += _miss(robot.forward(answer), target) <= 1e-6
        t0 = time.process_time()
        try:
            q = robot.inverse(target)
            ik.append(time.process_time() - t0)
            ik_ok += _miss(robot.forward(q), target) <= 1e-6
        except Exception:  # noqa: BLE001 -- a failure, counted
            ik.append(time.process_time() - t0)
    legs = type(kin.legs).__name__ if kin.legs is not None else "numeric"
    return {
        "robot": stem,
        "solver": legs,
        "legs": _ms(legs_ik),
        "legs_ok": 100.0 * legs_ok / max(len(legs_ik), 1),
        "ik": _ms(ik),
        "ik90": _ms(ik, 90),
        "ik_ok": 100.0 * ik_ok / max(len(ik), 1),
        "n": len(ik),
        "fk": _ms(fk),
        "fk90": _ms(fk, 90),
        "fk_ok": 100.0 * fk_ok / max(drawn, 1),
        "drawn": drawn,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=1000)
    parser.add_argument("--budget", type=float, default=60.0)
    parser.add_argument("--spread", type=float, default=0.1)
    parser.add_argument("--only", nargs="*", default=ROBOTS)
    args = parser.parse_args()
    print(
        "| robot | solver | legs IK median µs | legs IK success | inverse median µs"
        " | inverse p90 µs | inverse success | FK median µs | FK p90 µs | FK assembles |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    print(f"(CPU time of this process; load average at the start {os.getloadavg()[0]:.1f})")
    with tempfile.TemporaryDirectory() as folder:
        for stem in args.only:
            r = bench(stem, args.count, args.budget, folder, args.spread)
            print(
                f"| {r['robot']} | {r['solver']} | {r['legs']:.0f} | {r['legs_ok']:.1f} %"
                f" | {r['ik']:.0f} | {r['ik90']:.0f}"
                f" | {r['ik_ok']:.1f} % (n={r['n']}) | {r['fk']:.0f} | {r['fk90']:.0f}"
                f" | {r['fk_ok']:.1f} % (n={r['drawn']}) |",
                flush=True,
            )
    print(f"(load average at the end {os.getloadavg()[0]:.1f})")


if __name__ == "__main__":
    main()
