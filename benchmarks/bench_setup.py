"""Table I beside the MPERL paper's: graph size, passive and active parameters, and the time
to set a robot up (parse, build the graph, check it, build the kinematic model and solve the
start configuration — what ``mperlc check`` does).  Run: ``python benchmarks/bench_setup.py``.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks.paper import paper_row  # noqa: E402
from mperl_compiler import pipeline  # noqa: E402
from mperl_compiler.frontend import load  # noqa: E402


def main() -> None:
    print(
        "| robot | vertices (ours) | paper | passive (ours) | paper | active (ours) | paper |"
        " setup ms (ours, median of 5) | paper setup ms |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for path in sorted((ROOT / "examples").glob("*.mperl")):
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            a = pipeline.analyse(load(str(path)), {})
            times.append(time.perf_counter() - t0)
        vertices = len(a.model.components) + len(a.program.anchors)
        passive = sum(p.role in ("passive", "sensed") for p in a.model.variables)
        active = sum(p.role == "actuated" for p in a.model.variables)
        p = paper_row(path.stem)
        print(
            f"| {path.stem} | {vertices} | {p.get('graph_nodes', '-')} | {passive} | "
            f"{p.get('passive_params', '-')} | {active} | {p.get('active_params', '-')} | "
            f"{statistics.median(times) * 1e3:.0f} | {p.get('setup_ms', '-')} |"
        )


if __name__ == "__main__":
    main()
