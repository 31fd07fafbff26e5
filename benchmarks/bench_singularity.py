"""Time to build the singularity map of every example, beside the MPERL paper's Table III.

Run: ``python benchmarks/bench_singularity.py [--repeat N]``.  Prints a markdown table.

The time is ``workspace.singularity_map`` on a finished analysis: sampling the reach,
solving and measuring every grid cell (81 planar, 541 spatial) and one level of refinement
(all batched numpy).  The paper's Table III (the times of its singularity maps) is not
legible in the text we have; only its cell counts are: 81 for the two SCARAs, 541 for the
cable robot, the delta and the Gough–Stewart platform.  Our target: ≤ 1 s for 541 cells.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mperl_compiler.analysis import workspace  # noqa: E402
from tests.robots import ROBOTS, analysis  # noqa: E402

EXAMPLES = ROBOTS + ["synthesis"]
# Cell counts given in the paper's text (its single SCARA is planar; ours has a z slide).
PAPER_CELLS = {
    "single_scara": 81,
    "dual_scara": 81,
    "cable_robot": 541,
    "delta": 541,
    "gough_stewart": 541,
}


def bench(stem: str, repeat: int) -> dict:
    a = analysis(stem)
    times = []
    smap = None
    for _ in range(repeat):
        start = time.perf_counter()
        smap = workspace.singularity_map(a)
        times.append(time.perf_counter() - start)
    reached = sum(s is not None for s in smap["msv"])
    near = sum(s is not None and s < smap["threshold"] for s in smap["msv"])
    return {
        "stem": stem,
        "ms": 1e3 * statistics.median(times),
        "best": 1e3 * min(times),
        "cells": smap["cells"],
        "refined": smap["refined"],
        "reached": reached,
        "near": near,
        "total": len(smap["points"]),
        "threshold": smap["threshold"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs per example (median)")
    parser.add_argument("examples", nargs="*", default=EXAMPLES)
    args = parser.parse_args()
    print(
        "| robot | cells (paper) | cells | refined | reachable | near singular | threshold |"
        " map time ms (median / best) | paper Table III |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    worst_spatial = 0.0
    for stem in args.examples:
        r = bench(stem, args.repeat)
        paper = PAPER_CELLS.get(stem)
        if r["cells"] == 541:
            worst_spatial = max(worst_spatial, r["ms"])
        print(
            f"| {stem} | {paper if paper else '—'} | {r['cells']} | {r['refined']} |"
            f" {r['reached']}/{r['total']} | {r['near']} | {r['threshold']:.3g} |"
            f" {r['ms']:.0f} / {r['best']:.0f} | {'not legible' if paper else '—'} |"
        )
    print()
    verdict = "met" if worst_spatial <= 1000 else "NOT met"
    print(f"Target ≤ 1 s for 541 cells: {verdict} (slowest spatial map {worst_spatial:.0f} ms).")


if __name__ == "__main__":
    main()
