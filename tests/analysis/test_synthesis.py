"""Parameter synthesis: the designs reach their targets through the generated controller.

Reaching is judged by geometry written out here (a two-link arm's reach annulus and forward
kinematics, the five-bar's two circles), not by the compiler's model; the controller is
generated and imported as a user would.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.diagnostics import SourceError
from mperl_compiler.frontend import load
from tests.robots import ROOT, analysis, controller_module, import_controller

TWO_LINK = """\
B0 = Beam(length in (0.2, 2))
B1 = Beam(length in (0.2, 2))
R0 = Revolute(yaw in (-pi, pi), actuated)
R1 = Revolute(yaw in (-2.8, 2.8), actuated)
R2 = Revolute()
Arm = R0 -> B0 -> R1 -> B1 -> R2
Anchor(R0, (0, 0, 0))
EndEffector(R2)
"""


def compile_source(tmp_path: Path, name: str, text: str):
    """Analyse ``text`` and import its generated controller; returns (analysis, module)."""
    path = tmp_path / f"{name}.mperl"
    path.write_text(text)
    a = pipeline.analyse(load(str(path)), {})
    return a, import_controller(a, str(tmp_path), f"synth_{name}")


def two_link_tip(l0: float, l1: float, q0: float, q1: float) -> np.ndarray:
    return np.array(
        [
            l0 * math.cos(q0) + l1 * math.cos(q0 + q1),
            l0 * math.sin(q0) + l1 * math.sin(q0 + q1),
            0.0,
        ]
    )


def two_link_conditioning(l0: float, l1: float, r: float) -> float:
    """σmin/σmax of the two-link Jacobian with the tip at distance ``r`` (it depends only on
    the elbow angle, which the distance fixes)."""
    c = (r * r - l0 * l0 - l1 * l1) / (2 * l0 * l1)
    q1 = math.acos(max(-1.0, min(1.0, c)))
    J = np.array(
        [
            [-l0 * 0 - l1 * math.sin(q1), -l1 * math.sin(q1)],
            [l0 + l1 * math.cos(q1), l1 * math.cos(q1)],
        ]
    )
    s = np.linalg.svd(J, compute_uv=False)
    return float(s[-1] / s[0])


# --------------------------------------------------------------------------- the paper's example
PAPER_TARGET = np.array([math.sqrt(2) / 2, math.sqrt(2) / 2, 0.0])


def test_paper_example_design_reaches_the_target():
    a = analysis("synthesis")
    l0, l1 = a.synthesis["B0.length"], a.synthesis["B1.length"]
    assert 0.2 <= l0 <= 2 and l1 > 0
    # Inside the reach annulus, with a margin (not on its edge, where the arm is singular).
    r = float(np.linalg.norm(PAPER_TARGET))
    assert abs(l0 - l1) + 0.05 < r < l0 + l1 - 0.05
    robot = controller_module("synthesis").Robot()
    q = robot.inverse(tuple(PAPER_TARGET))
    assert np.allclose(two_link_tip(l0, l1, q["R0.yaw"], q["R1.yaw"]), PAPER_TARGET, atol=1e-9)
    robot.move(tuple(PAPER_TARGET))
    assert np.allclose(robot.pose[:3, 3], PAPER_TARGET, atol=1e-9)


def test_paper_example_design_is_well_conditioned():
    """The paper's own answer (B0 = 0.765, B1 = 0.999) is one of infinitely many; ours is
    kept for its conditioning at the target and must be at least as good."""
    a = analysis("synthesis")
    l0, l1 = a.synthesis["B0.length"], a.synthesis["B1.length"]
    r = float(np.linalg.norm(PAPER_TARGET))
    paper = two_link_conditioning(0.765, 0.999, r)
    assert abs(0.765 - 0.999) < r < 0.765 + 0.999  # the paper's design reaches it too
    ours = two_link_conditioning(l0, l1, r)
    assert ours >= paper - 1e-6
    # The controller's own measure agrees that the reached configuration is far from singular.
    robot = controller_module("synthesis").Robot()
    q = robot.inverse(tuple(PAPER_TARGET))
    assert robot.min_singular_value(q) > 0.2


def test_mperlc_check_prints_the_solved_lengths():
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "mperl_compiler.cli",
            "check",
            str(ROOT / "examples" / "synthesis.mperl"),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    a = analysis("synthesis")
    for name in ("B0.length", "B1.length"):
        assert f"{name} = {a.synthesis[name]:.3f}" in result.stdout.splitlines()


# --------------------------------------------------------------------------- several targets
def test_two_link_design_reaches_every_target(tmp_path):
    targets = [(1.2, 0.3, 0.0), (0.2, 0.5, 0.0), (-0.6, -0.9, 0.0)]
    text = TWO_LINK + f"Move(Arm, {', '.join(str(t) for t in targets)})\n"
    a, module = compile_source(tmp_path, "two_link", text)
    l0, l1 = a.synthesis["B0.length"], a.synthesis["B1.length"]
    assert 0.2 <= l0 <= 2 and 0.2 <= l1 <= 2
    robot = module.Robot()
    for t in targets:
        r = math.hypot(t[0], t[1])
        assert abs(l0 - l1) < r < l0 + l1
        q = robot.inverse(t)
        assert -2.8 <= q["R1.yaw"] <= 2.8
        assert np.allclose(two_link_tip(l0, l1, q["R0.yaw"], q["R1.yaw"]), t, atol=1e-9)
        robot.move(t)  # and from each reached target to the next
        assert np.allclose(robot.pose[:3, 3], t, atol=1e-9)


def test_five_bar_design_reaches_every_target(tmp_path):
    """A closed loop: the distal beams' lengths (B1 and its clone) chosen for points beyond
    the unit-beam five-bar's reach (|(1, 1.8)| > 2)."""
    text = (ROOT / "examples" / "dual_scara.mperl").read_text()
    text = text.replace("B1 = Beam(length=1)", "B1 = Beam(length in (0.5, 2))")
    targets = [(1.0, 1.8, 0.0), (1.4, 1.5, 0.0)]
    text = re.sub(
        r"Home\(R2, .*\)",
        f"Home(R2, (1.2, 1.4, 0))\nMove(DualScara, {', '.join(str(t) for t in targets)})",
        text,
    )
    assert "Move(DualScara" in text
    a, module = compile_source(tmp_path, "five_bar", text)
    l1, l2 = a.synthesis["B1.length"], a.synthesis["Arm2.B1.length"]
    for t in targets:
        p = np.array(t[:2])
        # Each arm reaches the point: |p - shoulder| within [|1 - l|, 1 + l].
        assert abs(1 - l1) < np.linalg.norm(p) < 1 + l1
        assert abs(1 - l2) < np.linalg.norm(p - (2, 0)) < 1 + l2
        robot = module.Robot()
        robot.move(t)
        assert np.allclose(robot.pose[:3, 3], t, atol=1e-9)


# --------------------------------------------------------------------------- no design
def test_no_design_names_the_unreachable_target(tmp_path):
    text = (
        TWO_LINK.replace("(0.2, 2)", "(0.2, 0.5)")
        + "Move(Arm, (0.5, 0, 0))\n"
        + "Move(Arm, (0, 3, 0))\n"
    )
    path = tmp_path / "short.mperl"
    path.write_text(text)
    with pytest.raises(SourceError) as e:
        pipeline.analyse(load(str(path)), {})
    assert "(0, 3, 0)" in e.value.message
    assert "B0.length" in e.value.message and "B1.length" in e.value.message
    assert e.value.span.line == 10  # the Move that lists it
    assert e.value.span.column == 1


def test_unknown_without_targets_is_an_error(tmp_path):
    path = tmp_path / "open.mperl"
    path.write_text(TWO_LINK.replace("B1 = Beam(length in (0.2, 2))", "B1 = Beam(length=?)"))
    with pytest.raises(SourceError, match=r"B0.length, B1.length have no value") as e:
        pipeline.analyse(load(str(path)), {})
    assert e.value.span.line == 1  # the first of them
    path.write_text(TWO_LINK.replace("B0 = Beam(length in (0.2, 2))", "B0 = Beam(length=1)"))
    with pytest.raises(SourceError, match=r"^B1.length has no value: give it one") as e:
        pipeline.analyse(load(str(path)), {})
    assert e.value.span.line == 2
