"""Motor loads on long serial chains (``benchmarks/bench_limits.py``'s chain: a yaw hinge
and a short beam per joint, two parts each): the CPU time of ``loads_at_home`` (weighing
the parts and the loads at home, as ``mperlc check`` runs it) and of one ``MotorLoads.loads``
(the controller's ``motor_loads``), per chain and per part.  Near-linear: the time per part
stays about flat from 50 to 1,000 parts.  Run: ``python benchmarks/bench_statics.py
[PARTS...]`` (default 50 200 1000).
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks.bench_limits import chain  # noqa: E402
from mperl_compiler import pipeline  # noqa: E402
from mperl_compiler.analysis import statics  # noqa: E402
from mperl_compiler.frontend import load  # noqa: E402
from mperl_compiler.runtime.statics import MotorLoads  # noqa: E402


def row(parts: int) -> tuple[float, float]:
    """Seconds of ``loads_at_home`` and milliseconds of one ``loads`` for a chain of
    ``parts`` components (CPU time)."""
    program = load("chain.mperl", chain(parts // 2, min(parts // 2, 6)))
    options = {**program.options, "allow_underactuated": True}
    analysis = pipeline.analyse(program, options)
    t = time.process_time()
    home = statics.loads_at_home(analysis, options)
    weigh = time.process_time() - t
    loads = MotorLoads(analysis.kinematics(), home.data)
    t, runs = time.process_time(), 20
    for _ in range(runs):
        loads.loads(analysis.home)
    return weigh, 1e3 * (time.process_time() - t) / runs


def main() -> None:
    sizes = [int(a) for a in sys.argv[1:]] or [50, 200, 1000]
    print(f"{'parts':>6} {'loads_at_home s':>16} {'µs/part':>8} {'loads ms':>9} {'µs/part':>8}")
    for parts in sizes:
        weigh, one = row(parts)
        print(
            f"{parts:>6} {weigh:>16.3f} {1e6 * weigh / parts:>8.0f} {one:>9.2f}"
            f" {1e3 * one / parts:>8.1f}"
        )


if __name__ == "__main__":
    main()
