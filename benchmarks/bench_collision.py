"""The controller's collision model against the exact meshes: on random assembled poses of
each robot (joints uniform in their limits; a closed loop's map configurations moved at
random), the share of poses it flags where the meshes are apart (false alarms; target
<= 5 %), the poses it calls free where they touch (misses: must be 0), and its cost per
pose (CPU time: the frames and the boxes, batched as ``trajectory`` runs it, and one pose at a time
as ``move`` does, in plain floats), and for a serial robot the cost of checking the way of a
``move`` between two random free poses (``check_motion``: the samples and the grown boxes).  Run: ``python benchmarks/bench_collision.py [N] [robots...]``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mperl_compiler import pipeline  # noqa: E402
from mperl_compiler.analysis import collision  # noqa: E402
from mperl_compiler.backends import mesh_bridge  # noqa: E402
from mperl_compiler.backends.parts import dimensions as dim  # noqa: E402
from mperl_compiler.frontend import load  # noqa: E402
from mperl_compiler.runtime.collision import CollisionError, CollisionGuard  # noqa: E402

ROBOTS = ["dual_scara", "single_scara", "arm6", "synthesis", "planar_3rpr", "delta"]
# (Robots outside the examples: pass a path, e.g. tests/other_robots/X.mperl.)


def prepared(source: str):
    """The analysis, the placed bodies, the collision data and the print scale of a robot."""
    path = Path(source) if "/" in source else ROOT / "examples" / f"{source}.mperl"
    program = load(str(path), path.read_text())
    options = dict(program.options)
    a = pipeline.with_workspace(pipeline.analyse(program, options))
    bodies = mesh_bridge.emit(a, options).bodies
    a = collision.with_collisions(a, bodies, options)
    mm = 1000.0 * float(options.get("scale") or dim.DEFAULT_SCALE)
    return a, bodies, a.controller.collision, mm


def main() -> None:
    args = sys.argv[1:]
    count = int(args.pop(0)) if args and args[0].isdigit() else 2000
    robots = args or ROBOTS
    print(
        "| robot | parts | pairs | boxes | poses | colliding | flagged | false alarms |"
        " missed | µs/pose batched | µs/pose single | ms/move's way |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name in robots:
        a, bodies, data, mm = prepared(name)
        X = collision.random_configurations(a, count, np.random.default_rng(1))
        result = collision.audit(a, bodies, data, X, mm)
        guard = CollisionGuard(data, a.runtime["component_frames"], X.shape[1])
        t0 = time.process_time()
        guard.first_contacts(X)
        batched = (time.process_time() - t0) / len(X) * 1e6
        t0 = time.process_time()
        for x in X[:200]:
            guard.first_contacts(x)
        single = (time.process_time() - t0) / min(200, len(X)) * 1e6
        way = _way(a, guard, X)
        print(
            f"| {name} | {len(data['parts'])} | {len(data['pairs'])} | {len(data['boxes'])} |"
            f" {result.poses} | {result.colliding} | {result.flagged} |"
            f" {100 * result.false_alarm_share:.1f} % | {result.missed} | {batched:.0f} |"
            f" {single:.0f} | {way} |"
        )


def _way(a, guard: CollisionGuard, X) -> str:
    """Mean ms of ``check_motion`` between consecutive free poses (20 motions; a serial
    robot's: a closed loop's needs the controller's ``follow``)."""
    kin = a.kinematics()
    if kin.closures:
        return "-"
    free = [x for x, p in zip(X, guard.first_contacts(X)) if p is None][:40]
    if len(free) < 2:
        return "- (no free pose)"
    t0 = time.process_time()
    for x0, x1 in zip(free[0::2], free[1::2]):
        try:
            guard.check_motion(x0, x1, None, kin.pose)
        except CollisionError:
            pass
    return f"{(time.process_time() - t0) / (len(free) // 2) * 1e3:.1f}"


if __name__ == "__main__":
    main()
