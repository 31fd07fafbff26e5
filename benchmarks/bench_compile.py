"""The whole ``mperlc ROBOT.mperl -o build/`` per robot: wall seconds and CPU seconds of the
process (``getrusage(RUSAGE_CHILDREN)``: the machine is shared, CPU is the fairer number), and
a per-stage breakdown in CPU seconds (a second process timing the pipeline's stages in order).

Robots: every example, ``tests/other_robots/``, ``benchmarks/robots/``, the serial arms of
``example-robot-data`` that the URDF tests use (``tests/test_urdf_import.ARMS``, imported with
``mperlc import``, when the package is installed) and serial chains of N parts
(``--chain N``, the generator of ``bench_limits``).  Targets (#16): every example <= 2 s, every
robot of <= 12 joints <= 10 s, the 500-part chain in minutes.

Run: ``python benchmarks/bench_compile.py [--no-stages] [--only NAME ...] [--chain N ...]``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# As a user's install runs: compiled bytecode cached (PYTHONDONTWRITEBYTECODE, set in some
# sessions, recompiles ~125 modules in every process: 0.8 s of a compile).
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
ENV["OPENBLAS_NUM_THREADS"] = "1"
STAGES = (  # (label, module, function): timed in order by ``_stage_times``
    ("analyse", "mperl_compiler.pipeline", "analyse"),
    ("preflight", "mperl_compiler.pipeline", "preflight"),
    ("map", "mperl_compiler.pipeline", "with_workspace"),
    ("collision", "mperl_compiler.analysis.collision", "with_collisions"),
    ("controller", "mperl_compiler.backends.controller", "emit"),
    ("meshes", "mperl_compiler.backends.mesh_bridge", "emit"),
    ("firmware", "mperl_compiler.backends.firmware_bridge", "emit"),
    ("mjcf+urdf", "mperl_compiler.backends.mjcf", "emit"),
    ("report", "mperl_compiler.backends.report", "emit"),
    ("page", "mperl_compiler.backends.page", "emit"),
    ("png", "mperl_compiler.pipeline", "_picture"),
)


def robots(folder: Path, chains: list[int]) -> list[tuple[str, Path]]:
    """(name, source) of every robot to compile."""
    found = [(p.stem, p) for p in sorted((ROOT / "examples").glob("*.mperl"))]
    found += [(f"other/{p.stem}", p) for p in sorted((ROOT / "tests/other_robots").glob("*.mperl"))]
    found += [(f"bench/{p.stem}", p) for p in sorted((ROOT / "benchmarks/robots").glob("*.mperl"))]
    found += _arms(folder)
    for parts in chains:
        path = folder / f"chain{parts}.mperl"
        path.write_text(_chain(parts // 2), encoding="utf-8")
        found.append((f"chain of {parts} parts", path))
    return found


def _chain(joints: int) -> str:
    sys.path.insert(0, str(ROOT))
    from benchmarks.bench_limits import chain

    return chain(joints, min(joints, 6))


def _arms(folder: Path) -> list[tuple[str, Path]]:
    """The URDF tests' arms of example-robot-data as .mperl (``mperlc import``), if installed."""
    sys.path.insert(0, str(ROOT))
    from tests.test_urdf_import import ARMS, ERD

    if ERD is None:
        return []
    found = []
    for name, (relative, tip) in ARMS.items():
        out = folder / f"{name}.mperl"
        cmd = [sys.executable, "-m", "mperl_compiler.cli", "import", str(ERD / relative)]
        cmd += ["-o", str(out), *(["--tip", tip] if tip else [])]
        done = subprocess.run(cmd, capture_output=True, env=ENV, check=False, cwd=folder)
        if done.returncode == 0:
            found.append((f"{name} (URDF import)", out))
    return found


def whole(path: Path, out: Path) -> tuple[float, float, int]:
    """Wall and CPU seconds of one ``mperlc PATH -o OUT`` process, and its exit status."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "mperl_compiler.cli", str(path), "-o", str(out)]
    if path.stem.startswith("chain"):  # six motors at the base of a longer chain
        cmd.append("--allow-underactuated")
    # From the output's folder, not the repository's: ``-m`` puts the working directory first
    # on the path, and PYTHONPATH (another checkout, to measure it) must win.
    done = subprocess.run(cmd, capture_output=True, env=ENV, check=False, cwd=out.parent)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    return wall, cpu, done.returncode


def stages(path: Path, out: Path) -> dict[str, float]:
    """The stages' seconds (a fresh process: the first stage that imports a library pays)."""
    cmd = [sys.executable, __file__, "--stage-times", str(path), str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, env=ENV, check=False, cwd=out.parent)
    try:
        return json.loads(done.stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        return {}


def _stage_times(path: str, out: str) -> None:
    """In this process: wrap every stage in a timer, run the build, print the times."""
    import importlib

    t0 = time.process_time()
    from mperl_compiler import pipeline
    from mperl_compiler.api import build_options
    from mperl_compiler.frontend import load

    times = {"import": time.process_time() - t0}
    for label, module, name in STAGES:
        _wrap(importlib.import_module(module), name, label, times)
    program = load(path, Path(path).read_text(encoding="utf-8"))
    chain = Path(path).stem.startswith("chain")  # (--allow-underactuated, as whole())
    pipeline.build(program, build_options(program, Path(path), None, chain), Path(out))
    times["total"] = time.process_time() - t0
    print(json.dumps(times))


def _wrap(module, name: str, label: str, times: dict[str, float]) -> None:
    inner = getattr(module, name)

    def timed(*args, **kwargs):
        t0 = time.process_time()
        try:
            return inner(*args, **kwargs)
        finally:
            times[label] = times.get(label, 0.0) + time.process_time() - t0

    setattr(module, name, timed)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--no-stages", action="store_true", help="whole process only")
    parser.add_argument(
        "--only", nargs="*", default=[], help="only these robots (names as in the table)"
    )
    parser.add_argument("--chain", nargs="*", type=int, default=[], help="chains of N parts")
    parser.add_argument("--stage-times", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.stage_times:
        _stage_times(*args.stage_times)
        return
    print(f"load average {os.getloadavg()[0]:.2f} (2 cores shared)")
    labels = ["import", *dict.fromkeys(label for label, _, _ in STAGES)]
    head = "| robot | wall s | CPU s | exit |" + (
        "" if args.no_stages else " " + " | ".join(labels) + " |"
    )
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    with tempfile.TemporaryDirectory() as folder:
        for name, path in robots(Path(folder), args.chain):
            if args.only and name not in args.only:
                continue
            wall, cpu, code = whole(path, Path(folder) / "out")
            row = f"| {name} | {wall:.2f} | {cpu:.2f} | {code} |"
            if not args.no_stages:
                times = stages(path, Path(folder) / "staged")
                row += "".join(f" {times.get(label, 0.0):.2f} |" for label in labels)
            print(row, flush=True)


if __name__ == "__main__":
    main()
