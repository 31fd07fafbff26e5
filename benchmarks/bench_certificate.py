"""How often ``forward`` refuses an answer of the closed-form legs that every check at the
legs' own configuration passes.  Run: ``python benchmarks/bench_certificate.py --count 100``.

``solve_actuators`` already refuses what the legs' configuration alone can tell (no leg
reaches, a value outside its limits, the target across the legs' singularities from the
start); its answer's closure and task residuals are zero by construction (the lengths or
crank angles are computed from the target's pose).  So a certificate evaluated only at that
configuration accepts every answer it returns.  ``inverse`` checks the answer with ``forward``
(the motors moved straight from the current state, the passive joints following): this
counts the answers that ``forward`` refuses, i.e. where such a certificate would disagree
with it.  Starts: home for even draws, a random assembled configuration for odd ones;
targets: the poses of random assembled configurations (large moves).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mperl_compiler import pipeline  # noqa: E402
from mperl_compiler.frontend import load  # noqa: E402
from tests.robots import import_controller  # noqa: E402

EXAMPLES = ["dual_scara", "cable_robot", "delta", "gough_stewart", "planar_3rpr"]


def sources():
    for stem in EXAMPLES:
        yield ROOT / "examples" / f"{stem}.mperl"
    yield from sorted((ROOT / "tests" / "other_robots").glob("*.mperl"))


def count(path: Path, n: int, folder: str) -> tuple[Counter, list[float]]:
    robot = import_controller(pipeline.analyse(load(str(path)), {}), folder, "cert").Robot()
    kin = robot.kinematics
    tally: Counter = Counter()
    times: list[float] = []
    if kin.legs is None:
        return tally, times
    rng = np.random.default_rng(0)
    span = np.where(np.isfinite(kin.hi - kin.lo), kin.hi - kin.lo, 2.0)
    home = robot.joint_values.copy()
    point = kin.task_rows.size == 3

    def near(x: np.ndarray, width: float):
        y = x.copy()
        y[kin.solvable] += rng.uniform(-width, width, kin.solvable.size) * span[kin.solvable]
        y, ok = kin.project(np.clip(y, kin.lo, kin.hi))
        inside = np.all(y >= kin.lo - 1e-12) and np.all(y <= kin.hi + 1e-12)
        return y if ok and inside and kin.closure_error(y) < 1e-9 else None

    for k in range(n):
        x0 = home if k % 2 == 0 else near(home, 0.3)
        goal = None if x0 is None else near(x0, 0.3)
        if goal is None:
            tally["no sample"] += 1
            continue
        T = kin.pose(goal)
        target = T[:3, 3].copy() if point else T
        robot.joint_values = x0
        x = kin.solve_actuators(x0, target)
        if x is None:
            tally["legs refuse"] += 1
            continue
        values = {name: float(x[kin.index[name]]) for name in robot.actuators}
        t0 = time.perf_counter()
        reached = robot._miss(values, target) <= robot.VERIFY_TOLERANCE
        times.append(time.perf_counter() - t0)
        tally["both accept" if reached else "forward refuses"] += 1
    return tally, times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--count", type=int, default=100)
    args = parser.parse_args()
    folder = tempfile.mkdtemp(prefix="mperl-bench-certificate-")
    print("| robot | legs answer | both accept | forward refuses | forward check median µs |")
    print("|---|---:|---:|---:|---:|")
    for path in sources():
        tally, times = count(path, args.count, folder)
        if not times:
            print(f"| {path.stem} | (no closed-form legs) | - | - | - |")
            continue
        answered = tally["both accept"] + tally["forward refuses"]
        print(
            f"| {path.stem} | {answered} | {tally['both accept']} | {tally['forward refuses']} |"
            f" {statistics.median(times) * 1e6:.0f} |"
        )


if __name__ == "__main__":
    main()
