"""Whether the cables hold a load (the analysis' cable statics) against statics worked out
here: a point hung from four symmetric winches carries a quarter of its weight along each
cable's slant, a point above its winches cannot be held, and the 8-cable robot's cables
pull against one another (force closure)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog

from mperl_compiler import pipeline
from mperl_compiler.analysis.cables import cable_workspace, statics_at
from mperl_compiler.frontend import load
from tests.robots import analysis
from tests.runtime.test_kinematics import CABLE_CORNERS, cable_end


def _cam(anchors, home) -> str:
    lines = [f"C{i} = Cable(length in (0.1, 5), actuated)" for i in range(1, len(anchors) + 1)]
    lines.append("P = Spherical()")
    lines += [f"L{i} = C{i} -> P" for i in range(1, len(anchors) + 1)]
    lines += [f"Anchor(C{i}, {tuple(a)})" for i, a in enumerate(anchors, 1)]
    lines += ["EndEffector(P)", f"Home(P, {tuple(home)})"]
    return "\n".join(lines) + "\n"


def test_a_point_hung_from_four_winches():
    """Four winches 1 m out along x and y, 2 m up, the point at the centre 1 m up: each
    cable's slant has cos θ = 1/√2, so each pulls W / (4 cos θ) = 0.354 W."""
    anchors = [(1, 0, 2), (0, 1, 2), (-1, 0, 2), (0, -1, 2)]
    a = pipeline.analyse(load("cam4.mperl", _cam(anchors, (0, 0, 1))), {})
    s = a.cables
    assert s is not None and s.cables == [f"C{i}.length" for i in range(1, 5)]
    assert s.holds_weight
    assert s.peak_tension == pytest.approx(1 / (4 * math.cos(math.pi / 4)), rel=1e-7)
    assert not s.force_closure  # all four pull upwards: nothing holds it down
    assert "cables (4): hold its weight" in pipeline.summary_text(a)


def test_a_point_above_its_winches_is_not_held():
    anchors = [(1, 0, 0), (-0.5, 0.8, 0), (-0.5, -0.8, 0)]
    a = pipeline.analyse(load("up.mperl", _cam(anchors, (0, 0, 1))), {})
    assert not a.cables.holds_weight and a.cables.peak_tension is None
    assert "cannot hold its weight" in pipeline.summary_text(a)
    assert [w.span.line for w in a.warnings if "cannot hold" in w.message] == [1]


def test_the_cable_robot_is_force_closed():
    """The example's geometry, written here: positive tensions that cancel exist (a strictly
    positive null vector of Aᵀ), and its weight is held with the peak tension reported."""
    s = analysis("cable_robot").cables
    p = np.array([0, 0, 1.0])
    A = []
    for c in CABLE_CORNERS:
        u = p + cable_end(c) - np.array(c)
        u /= np.linalg.norm(u)
        A.append(np.concatenate([u, np.cross(cable_end(c), u)]))
    A = np.array(A)
    taut = linprog(np.ones(8), A_eq=A.T, b_eq=np.zeros(6), bounds=[(1, None)] * 8)
    assert taut.status == 0 and np.all(taut.x >= 1 - 1e-9)
    assert np.abs(A.T @ taut.x).max() < 1e-9
    assert s.force_closure and s.holds_weight
    # The reported peak is the least: a distribution with every tension below it exists,
    # none 1 % below.
    for bound, feasible in ((s.peak_tension * (1 + 1e-6), True), (s.peak_tension * 0.99, False)):
        res = linprog(np.zeros(8), A_eq=A.T, b_eq=[0, 0, -1, 0, 0, 0], bounds=[(0, bound)] * 8)
        assert (res.status == 0) == feasible


def test_robots_without_cables_say_nothing_of_them():
    a = analysis("gough_stewart")
    assert a.cables is None and "cables" not in pipeline.summary_text(a)


def test_over_the_workspace_a_hung_point_is_held_inside_its_winches():
    """Across the mapped workspace of a point hung from four winches at one height, its
    weight is held exactly where the point is below them and inside their square (strictly:
    positive tensions along cables that all slant up from it); the build's report gives the
    share over a sample of the reached map points."""
    from mperl_compiler.analysis import workspace

    anchors = [(1, 0, 2), (0, 1, 2), (-1, 0, 2), (0, -1, 2)]
    a = pipeline.analyse(load("cam4.mperl", _cam(anchors, (0, 0, 1))), {})
    configurations: list = []
    smap = workspace.singularity_map(a, 1, configurations)
    kin = a.kinematics()
    checked = 0
    for p, x in zip(smap["points"], configurations):
        if x is None:
            continue
        x_, y_, z_ = p
        inside = abs(x_) + abs(y_) < 1 - 1e-6 and z_ < 2 - 1e-6  # the square |x|+|y| < 1
        on_edge = abs(abs(x_) + abs(y_) - 1) < 1e-6
        if on_edge:
            continue
        assert statics_at(kin, x, a.cables.cables).holds_weight == inside, p
        checked += 1
    assert checked > 50
    share = cable_workspace(kin, a.cables.cables, configurations)
    assert 0 < share["holds_weight"] <= 1 and share["force_closure"] == 0


def test_two_opposed_cables_are_not_force_closed():
    """Two cables pulling against each other cancel with positive tensions, but hold the
    point along their line only: it swings freely across it, so no force closure."""
    anchors = [(1, 0, 1), (-1, 0, 1)]
    a = pipeline.analyse(load("two.mperl", _cam(anchors, (0, 0, 1))), {"allow_underactuated": True})
    assert not a.cables.force_closure and not a.cables.holds_weight
