"""Inputs up to the documented size limits (``mperl_compiler/limits.py``) and past them: how
long ``mperlc check`` takes to answer, as a whole process (Python's start and the imports
included), wall clock and CPU.  Run: ``python benchmarks/bench_limits.py``.

The targets (issue 14): a 1,000-joint chain checks in 2 s, any input up to the limits answers
in 5 s, and one past a limit gets its error in well under a second.  On a shared machine the
wall clock follows the load; the CPU column is the process's own time.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mperl_compiler.frontend import limits  # noqa: E402
from mperl_compiler.frontend.parse import count_tokens  # noqa: E402


def chain(joints: int, actuated: int, extra: str = "") -> str:
    """A serial chain of yaw joints with a short beam after each; the first ``actuated``
    have motors."""
    lines = []
    for i in range(joints):
        flag = ", actuated" if i < actuated else ""
        lines += [f"R{i} = Revolute(yaw in (-1, 1){flag})", f"B{i} = Beam(length=0.01)"]
    path = " -> ".join(f"R{i} -> B{i}" for i in range(joints))
    lines += [f"Arm = {path}", "Anchor(R0, (0, 0, 0))", f"EndEffector(B{joints - 1})"]
    return "\n".join(lines) + "\n" + extra


def loop(joints: int) -> str:
    """Two chains of ``joints // 2`` hinges meeting at one: a closed loop (a long five-bar)."""
    half = joints // 2
    lines = []
    for side in "LR":
        for i in range(half):
            flag = ", actuated" if i == 0 else ""
            lines += [
                f"{side}{i} = Revolute(yaw in (-3, 3){flag})",
                f"{side}B{i} = Beam(length=0.02)",
            ]
    lines.append("Tip = Revolute(yaw in (-3, 3))")
    for side, x in (("L", 0), ("R", 0.02)):
        path = " -> ".join(f"{side}{i} -> {side}B{i}" for i in range(half))
        lines += [f"{side}Arm = {path} -> Tip", f"Anchor({side}0, ({x}, 0, 0))"]
    lines.append("EndEffector(Tip)")
    return "\n".join(lines) + "\n"


def tokens_file(total: int) -> str:
    """A small robot and named sums, exactly ``total`` tokens in all (``check_tokens``'
    count): ``Ki = 1+1+...`` lines of 25 tokens, the last one cut to fit."""
    head = chain(2, 2)
    left = total - count_tokens(head)
    lines = []
    while left > 0:
        count = 25 if left > 30 else left  # name, '=', an optional '-', terms and '+'s
        minus = "-" if count % 2 == 0 else ""
        terms = (count - 1 - len(minus)) // 2
        lines.append(f"K{len(lines)} = {minus}" + "+".join(["1"] * terms))
        left -= count
    return head + "\n".join(lines) + "\n"


def cases() -> list[tuple[str, str, str, list[str]]]:
    """(what, target, source, extra arguments) for each input."""
    unused = "".join(f"U{i} = Beam(length=0.1)\n" for i in range(limits.MAX_COMPONENTS - 4))
    terms = limits.MAX_STATEMENT_TOKENS // 2 - 10
    long_sum = "X = " + "+".join(["0.001"] * terms) + "\n"
    comments = "# comment\n" * ((limits.MAX_SOURCE_BYTES - 2_000) // 10)
    flag = ["--allow-underactuated"]
    at, past, chain_target = "<= 5 s", "< 1 s", "<= 2 s"
    joints = limits.MAX_JOINT_VARIABLES
    return [
        (f"{joints:,}-joint chain (100 motors)", chain_target, chain(joints, 100), flag),
        ("500-joint chain (100 motors)", at, chain(500, 100), flag),
        ("250-joint chain (100 motors)", at, chain(250, 100), flag),
        (f"{limits.MAX_NODES} motors (the bus's nodes)", at, chain(limits.MAX_NODES, limits.MAX_NODES), []),
        ("closed loop of 200 hinges", at, loop(200), flag),
        (f"{limits.MAX_COMPONENTS - 4:,} unused components", at, chain(2, 2, unused), []),
        (f"a sum of {terms:,} terms (~{limits.MAX_STATEMENT_TOKENS:,} tokens)", at, chain(2, 2, long_sum), []),
        (f"{limits.MAX_TOKENS:,} tokens", at, tokens_file(limits.MAX_TOKENS), []),
        (f"{limits.MAX_LINES - 10:,} lines", at, chain(2, 2, "\n" * (limits.MAX_LINES - 10)), []),
        (f"{len(chain(2, 2, comments)):,} bytes (comments)", at, chain(2, 2, comments), []),
        (f"past: {limits.MAX_NODES + 1} motors", past, chain(130, 130), []),
        ("past: 10,000 actuated joints", past, chain(10_000, 10_000)[: limits.MAX_SOURCE_BYTES - 1], []),
        ("past: 10,000 unused components", past, chain(2, 2, unused * 4), []),
        (f"past: {joints + 1:,} joints", past, chain(joints + 1, 100), flag),
        (f"past: {limits.MAX_TOKENS + 1:,} tokens", past, tokens_file(limits.MAX_TOKENS + 1), []),
        ("past: a sum of 10,001 terms", past, "X = " + "+".join(["1"] * 10_001) + "\n", []),
        ("past: 100,000 blank lines", past, chain(2, 2, "\n" * 100_000), []),
        ("past: 100,000 keyword arguments", past, "X = Beam(" + ", ".join(f"a{i}=1" for i in range(100_000)) + ")\n", []),
        ("past: 1e300 m beam", past, chain(2, 2).replace("length=0.01", "length=1e300", 1), []),
    ]  # fmt: skip


# As a user's install runs: compiled bytecode cached (a session with
# PYTHONDONTWRITEBYTECODE compiled ~90 modules in every process, 0.2-0.3 s).
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
ENV["OPENBLAS_NUM_THREADS"] = "1"


def run(text: str, extra: list[str]) -> tuple[float, float, int, str]:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "robot.mperl"
        path.write_text(text, encoding="utf-8")
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        done = subprocess.run(
            [sys.executable, "-m", "mperl_compiler.cli", "check", str(path), *extra],
            capture_output=True,
            text=True,
            env=ENV,
            check=False,
        )
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    said = next((line for line in done.stderr.splitlines() if ": error: " in line), "")
    return wall, cpu, done.returncode, said.split(": error: ", 1)[-1][:70]


def stages(joints: int) -> list[tuple[str, float]]:
    """CPU seconds of each stage of ``check`` on a ``joints``-joint chain, in this process
    (the imports not included: a separate process measures them, the table above)."""
    from mperl_compiler import pipeline
    from mperl_compiler.api import build_options
    from mperl_compiler.frontend.check import resolve
    from mperl_compiler.frontend.parse import parse, parser
    from mperl_compiler.frontend.source import check_counts, check_size

    parser()  # built (or loaded from lark's cache) once per process
    text = chain(joints, 100)
    out, clock = [], time.process_time
    t = clock()
    check_size(text)
    check_counts(text)
    out.append(("size checks", clock() - t))
    t = clock()
    module = parse(text)
    out.append(("parse", clock() - t))
    t = clock()
    program = resolve(module, "robot.mperl", text)
    out.append(("check", clock() - t))
    options = build_options(program, Path("robot.mperl"), None, True)
    t = clock()
    analysis = pipeline.analyse(program, options)
    out.append(("analyse (graph, model, mobility, home)", clock() - t))
    t = clock()
    pipeline.preflight(analysis, options)
    out.append(("preflight", clock() - t))
    return out


def main() -> None:
    run(chain(2, 2), [])  # once, to leave the bytecode cached
    print(f"load average before: {os.getloadavg()[0]:.2f}\n")
    print("| input | target | exit | wall s | CPU s | answer |")
    print("|---|---|---:|---:|---:|---|")
    for name, target, text, extra in cases():
        wall, cpu, code, said = run(text, extra)
        print(f"| {name} | {target} | {code} | {wall:.2f} | {cpu:.2f} | {said or 'checked'} |")
    joints = limits.MAX_JOINT_VARIABLES
    print(f"\nThe {joints:,}-joint chain's stages, in one process (CPU s):\n")
    print("| stage | CPU s |")
    print("|---|---:|")
    for name, seconds in stages(joints):
        print(f"| {name} | {seconds:.2f} |")
    print(f"\nload average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
