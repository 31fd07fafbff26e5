"""The offline 3-D page in headless Chromium: how long a page takes to show the robot (from
navigation to its first frame drawn) and one slider move (the passive joints solved in the
page), for the five-bar, the Stewart platform and a generated robot of 500 printed parts (10
motors, 490 beams of different lengths: no two meshes alike).

Run: ``python benchmarks/bench_page.py [--parts 500] [--keep DIR]``.  It compiles the robots
first (the 500-part one takes minutes on a busy 2-core machine, its interference check
skipped); ``--keep DIR`` keeps the builds there and reuses them.
Needs Playwright and Debian's ``chromium`` (as the tests do).
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mperl_compiler import cli, pipeline  # noqa: E402
from mperl_compiler.api import build_options  # noqa: E402
from mperl_compiler.frontend import load  # noqa: E402

LOADS = 5  # page loads per robot (the median is printed)
MOVES = 20  # slider moves per robot


def many_parts_source(parts: int) -> str:
    """A robot of ``parts`` printed parts: a serial arm of 10 motors, each followed by a beam
    from which short chains of beams of different lengths hang (a tree: a chain of 500 parts
    hits a recursion limit in the compiler today)."""
    joints = 10
    per = (parts - 2 * joints) // joints  # hanging beams per joint
    lines, main, k = [], [], 0
    for j in range(joints):
        lines += [f"R{j} = Revolute(yaw in (-pi/2, pi/2), actuated)", f"A{j} = Beam(length=0.1)"]
        main += [f"R{j}", f"A{j}"]
    lines.append("Arm = " + " -> ".join(main))
    for j in range(joints):
        for c in range(0, per, 7):
            chain = [f"A{j}"]
            for _ in range(min(7, per - c)):
                lines.append(f"S{k} = Beam(length={0.01 + 0.00002 * k:.5f})")
                chain.append(f"S{k}")
                k += 1
            lines.append(f"Side{j}_{c} = " + " -> ".join(chain))
    lines += ["Anchor(R0, (0, 0, 0))", f"EndEffector(A{joints - 1})"]
    return "\n".join(lines) + "\n"


def build(source: Path, out: Path, interference: bool = True) -> Path:
    """``mperlc source -o out`` (kept if there); without the parts' pairwise interference
    check where not ``interference`` (quadratic in the parts, and not what is measured)."""
    page = out / f"{source.stem}.html"  # (the examples' stems are their module names)
    if not page.exists():
        if interference:
            assert cli.main([str(source), "-o", str(out)]) == 0, f"mperlc {source} failed"
        else:
            program = load(str(source))
            options = build_options(program, str(source), None, False)
            pipeline.build(program, {**options, "interference": False}, out)
    return page


def measure(browser, page_path: Path) -> tuple[float, float, int]:
    """Median load time (ms, navigation to first frame), median slider move (ms), parts."""
    context = browser.new_context(viewport={"width": 1100, "height": 700})
    page = context.new_page()
    loads = []
    for _ in range(LOADS):
        page.goto(page_path.as_uri())
        page.wait_for_function("() => window.mperlPage && window.mperlPage.timing.drawn")
        loads.append(page.evaluate("mperlPage.timing.drawn"))
    moves = page.evaluate(
        """(count) => {
            const times = [];
            const names = mperlPage.actuators;
            for (let k = 0; k < count; k++) {
                const name = names[k % names.length];
                const value = mperlPage.state().values[name];
                mperlPage.move({ [name]: value + (k % 2 ? -0.02 : 0.02) });
                times.push(mperlPage.state().ms);
            }
            return times;
        }""",
        MOVES,
    )
    parts = page.evaluate("mperlPage.partMatrices().length")
    context.close()
    return statistics.median(loads), statistics.median(moves), parts


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--parts", type=int, default=500)
    parser.add_argument("--keep", type=Path, default=None)
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    folder = args.keep or Path(tempfile.mkdtemp(prefix="mperl-bench-page-"))
    folder.mkdir(parents=True, exist_ok=True)
    generated = folder / f"tree{args.parts}.mperl"
    generated.write_text(many_parts_source(args.parts))
    robots = [ROOT / "examples" / "dual_scara.mperl", ROOT / "examples" / "gough_stewart.mperl"]
    pages = [build(r, folder / r.stem) for r in robots]
    pages.append(build(generated, folder / generated.stem, interference=False))
    chromium = shutil.which("chromium")
    print("| robot | parts | page MB | load ms (median of 5) | slider move ms (median of 20) |")
    print("|---|---:|---:|---:|---:|")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium)
        for path in pages:
            load, move, parts = measure(browser, path)
            size = path.stat().st_size / 1e6
            print(f"| {path.stem} | {parts} | {size:.1f} | {load:.0f} | {move:.1f} |")
        browser.close()
    if args.keep is None:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
