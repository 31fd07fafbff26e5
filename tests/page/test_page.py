"""The offline 3-D page (``<module>.html``) in a real browser: headless Chromium (Debian's
``chromium``, which ``scripts/test.sh`` installs) driven by Playwright, one browser for all
pages.

Every page is checked against the compiled controller, not against itself: its sliders are
moved and its end-effector read-out compared with ``Robot().forward()`` of the same actuator
values, its component frames with ``robot.frames()`` and its parts' placements with
``<module>.json``'s ``"parts"``; where the page says the mechanism cannot be assembled, the
controller must refuse the same values.  No request may leave the page.

Screenshots go to a temporary folder, or to ``$MPERL_SCREENSHOTS`` where that is set (the
README's and ``docs/images/``'s were made so).
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from tests import builds

playwright = pytest.importorskip("playwright.sync_api")

HERE = Path(__file__).resolve().parent
CHROMIUM = os.environ.get("MPERL_CHROMIUM") or shutil.which("chromium")
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="no chromium (scripts/test.sh installs Debian's)"
)

# Robots outside the examples: a delta (linear), an 8-cable robot, a 6R arm.
OTHERS = [
    str(builds.ROOT / "tests" / "other_robots" / "linear_delta.mperl"),
    str(builds.ROOT / "tests" / "other_robots" / "cable8_wide.mperl"),
    str(HERE / "puma6.mperl"),
]
SOURCES = builds.EXAMPLES + OTHERS
FRACTIONS = (0.2, 0.5, 0.8)  # of each actuator's range, in turn
TOLERANCE = 1e-6


@pytest.fixture(scope="module")
def browser():
    with playwright.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM)
        yield b
        b.close()


@pytest.fixture(scope="module")
def screenshots(tmp_path_factory) -> Path:
    folder = os.environ.get("MPERL_SCREENSHOTS")
    return Path(folder) if folder else tmp_path_factory.mktemp("page-screenshots")


class OpenPage:
    """A page opened in its own browser context, every request and console error recorded."""

    def __init__(self, browser, path: Path):
        self.context = browser.new_context(viewport={"width": 1100, "height": 700})
        self.url = path.resolve().as_uri()
        self.requests: list[str] = []
        self.errors: list[str] = []
        # Anything but the page itself is recorded and refused (none should be asked for).
        self.context.route("**/*", self._route)
        self.page = self.context.new_page()
        self.page.on("console", lambda m: m.type == "error" and self.errors.append(m.text))
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.goto(self.url)
        self.page.wait_for_function("() => window.mperlPage && window.mperlPage.timing.drawn")

    def _route(self, route):
        if route.request.url.split("?")[0] == self.url:
            route.continue_()
        else:
            self.requests.append(route.request.url)
            route.abort()

    def wait_for_status(self, word: str) -> None:
        """Until the trajectory player's status line says ``word``."""
        self.page.wait_for_function(
            "(word) => document.getElementById('trajectory-status').textContent.includes(word)",
            arg=word,
        )

    def state(self) -> dict:
        return self.page.evaluate("mperlPage.state()")

    def pose(self) -> np.ndarray:
        """The read-out: the pose the page shows (its element carries it in full precision)."""
        text = self.page.get_attribute("#readout", "data-pose")
        return np.array(json.loads(text), dtype=float).reshape(4, 4)

    def slide(self, name: str, value: float) -> None:
        """Move one slider as a user does: its value set, one ``input`` event fired (as at
        the end of a drag; ``fill`` would pass through the empty value, the range's middle)."""
        self.page.evaluate(
            """([name, value]) => {
                const slider = document.querySelector(`input[data-name="${name}"]`);
                slider.value = String(value);
                slider.dispatchEvent(new Event("input", { bubbles: true }));
            }""",
            [name, float(value)],
        )

    def close(self) -> None:
        self.context.close()


def _module(source: str) -> str:
    return builds.report(source)["module"]


def _page(source: str) -> Path:
    return builds.build(source) / f"{_module(source)}.html"


def _stem(source: str) -> str:
    return Path(source).stem


def _assert_frames_and_parts(page: OpenPage, robot, report: dict) -> None:
    """The page's component frames are the controller's, and every part sits at its frame
    times its ``mesh_to_frame``."""
    frames = robot.frames()
    shown = {
        k: np.array(v).reshape(4, 4) for k, v in page.page.evaluate("mperlPage.frames()").items()
    }
    assert shown.keys() == frames.keys()
    worst = max(float(np.abs(shown[k] - frames[k]).max()) for k in frames)
    assert worst <= TOLERANCE, worst
    matrices = page.page.evaluate("mperlPage.partMatrices()")
    assert len(matrices) == len(report["parts"])
    for part, elements in zip(report["parts"], matrices):
        expected = frames[part["frame"]] @ np.array(part["mesh_to_frame"])
        placed = np.array(elements).reshape(4, 4).T  # three.js stores columns
        assert np.abs(placed - expected).max() <= TOLERANCE, part["stl"]


@pytest.mark.parametrize("source", SOURCES, ids=_stem)
def test_page_moves_as_the_controller(browser, screenshots, source):
    mod = builds.controller(source)
    report = builds.report(source)
    # The page's kinematics against the controller's: the sweep moves one motor at a time
    # across its range, through poses where some printed parts touch (the controller's
    # self-collision check, tested in tests/test_collision.py, would refuse those).
    robot = mod.Robot(collisions=False)
    # A redundantly actuated robot (8 cables, 6 freedoms) assembles only where all its
    # motors agree: one motor moved alone is refused, whatever the value; one try each.
    redundant = report["mobility"]["status"].startswith("redundant")
    fractions = FRACTIONS[1:2] if redundant else FRACTIONS
    started = time.perf_counter()
    page = OpenPage(browser, _page(source))
    try:
        assert page.page.evaluate("mperlPage.actuators") == list(robot.actuators)
        assert np.abs(page.pose() - robot.pose).max() <= TOLERANCE
        _assert_frames_and_parts(page, robot, report)
        moved = refused = 0
        worst = 0.0  # the read-out's largest difference from forward()
        for name in robot.actuators:
            lo, hi = robot.limits[name]
            for fraction in fractions:
                before = page.state()["values"]
                asked = {**before, name: lo + fraction * (hi - lo)}
                page.slide(name, asked[name])
                state = page.state()
                shown = page.pose()
                if state["reached"]:
                    assert state["values"][name] == pytest.approx(asked[name], abs=1e-12)
                    error = np.abs(shown - robot.forward(asked)).max()
                    assert error <= TOLERANCE, (name, asked[name], error)
                    worst = max(worst, error)
                    moved += 1
                else:
                    # The motors cannot take it there: the controller refuses the values too,
                    # and the page, as the robot, stays where it was, and says so.
                    with pytest.raises(mod.AssemblyError):
                        robot.forward(asked)
                    assert state["values"] == before
                    assert page.page.is_visible("#mark")
                    assert state["residual"] <= 1e-9
                    refused += 1
                # Where the page stands, the controller agrees; it follows the page there.
                assert np.abs(shown - robot.forward(state["values"])).max() <= TOLERANCE
                robot.actuate(state["values"])
        if not redundant:
            assert moved > 0
        _assert_frames_and_parts(page, robot, report)
        if page.page.is_enabled("#show-map"):
            page.page.check("#show-map")  # the picture shows the workspace too
        page.page.screenshot(path=str(screenshots / f"{_module(source)}_page.png"))
        assert page.requests == []
        assert page.errors == []
        print(
            f"{_stem(source)}: {moved} moves (read-out within {worst:.1e} of forward),"
            f" {refused} refused, last {page.state()['ms']:.1f} ms;"
            f" {time.perf_counter() - started:.1f} s in all (the build before not counted)"
        )
    finally:
        page.close()


# Waypoints (offsets from home) of the trajectories played: the five-bar, and the 8-cable robot
# (redundantly actuated: its motors move only together, so a trajectory is how it moves).
PATHS = {
    "dual_scara": [(0.0, 0.0, 0.0), (0.3, -0.1, 0.0), (0.1, -0.3, 0.0)],
    OTHERS[1]: [(0.0, 0.0, 0.0), (0.2, 0.1, 0.05), (-0.1, 0.2, -0.05)],
}


@pytest.mark.parametrize("source", list(PATHS), ids=_stem)
def test_trajectory_plays_what_the_controller_saved(browser, tmp_path, source):
    """``save_trajectory`` writes ``robot.trajectory(...)``'s output; the page loads it from a
    file and plays it to the controller's last configuration."""
    mod = builds.controller(source)
    robot = mod.Robot()
    start = robot.pose[:3, 3]
    path = robot.trajectory([start + np.array(d) for d in PATHS[source]], steps=15)
    saved = tmp_path / "path.json"
    mod.save_trajectory(saved, path)
    assert json.loads(saved.read_text()) == [dict(c) for c in path]
    page = OpenPage(browser, _page(source))
    try:
        page.page.set_input_files("#trajectory-file", str(saved))
        page.wait_for_status("loaded")
        page.page.click("#play")
        page.wait_for_status("played")
        assert page.state()["values"] == pytest.approx(path[-1], abs=1e-12)
        assert np.abs(page.pose() - robot.forward(path[-1])).max() <= TOLERANCE
        assert page.requests == [] and page.errors == []
    finally:
        page.close()


def test_save_trajectory_refuses_what_is_not_one(tmp_path):
    mod = builds.controller("dual_scara")
    for bad in ("R0.yaw", [1.0], [{"R0.yaw": math.nan}], [{"R0.yaw": "x"}]):
        with pytest.raises(mod.ArgumentError):
            mod.save_trajectory(tmp_path / "bad.json", bad)


def test_toggles_show_the_map_and_the_axes(browser):
    page = OpenPage(browser, _page("delta"))
    try:
        before = page.page.screenshot()
        page.page.check("#show-map")
        page.page.check("#show-axes")
        assert page.page.screenshot() != before
        assert page.errors == []
    finally:
        page.close()


def test_page_is_one_file():
    """Nothing outside the file is named: no script, style or image by address."""
    html = _page("gough_stewart").read_text("utf-8")
    tags = re.findall(r"<(?:script|link|img|iframe|source)\b[^>]*>", html, flags=re.I)
    assert tags and all(not re.search(r"\b(src|href)\s*=", t, flags=re.I) for t in tags), tags
    assert "default-src 'none'" in html  # and the browser refuses any request it might make
