"""The graph IR and each normalising pass, on small graphs written in the language."""

from __future__ import annotations

import pytest

from mperl_compiler.diagnostics import SourceError, SourceErrors
from mperl_compiler.frontend import load
from mperl_compiler.graph.ir import build_graph, primary_predecessor
from mperl_compiler.graph.passes import collapse_chains, meetings, path_cover, split_anchors

FIVE_BAR = """
B0 = Beam(length=1)
B1 = Beam(length=1)
R0 = Revolute(yaw in (-pi/2, pi/2), actuated)
R1 = Revolute()
R2 = Revolute()
Arm1 = R0 -> B0 -> R1 -> B1 -> R2
Arm2 = Clone(Arm1, preserve=R2)
Anchor(R0, (0, 0, 0))
Anchor(Arm2.head, (2, 0, 0))
EndEffector(R2)
"""


def program(text: str):
    return load("test.mperl", text)


def test_graph_has_a_vertex_per_component_and_ordered_edges():
    p = program(FIVE_BAR)
    g = build_graph(p)
    assert set(g.nodes) == set(p.components)
    assert g.number_of_edges() == 8
    assert primary_predecessor(g, "R2") == "B1"  # the first chain written through R2


def test_cycle_is_an_error_with_a_position():
    """The checker already refuses a cycle; the graph builder refuses one too (defence in
    depth, for programs built by other means)."""
    import dataclasses

    text = "A = Revolute()\nB = Beam()\nX = A -> B\nAnchor(A, (0,0,0))\n"
    p = program(text)
    with pytest.raises(SourceErrors) as info:
        program(text + "Y = B -> A\n")
    assert "cycle" in str(info.value)
    looped = dataclasses.replace(p, edges=p.edges + [("B", "A")])
    with pytest.raises(SourceError) as info:
        build_graph(looped)
    assert "cycle" in info.value.message and info.value.span is not None


def test_split_anchors_gives_each_anchor_its_own_vertex_and_keeps_the_input():
    p = program(FIVE_BAR)
    g = build_graph(p)
    before = set(g.nodes)
    out = split_anchors(g, p.anchors)
    assert set(g.nodes) == before  # not mutated
    anchors = [v for v in out if "anchor" in out.nodes[v]]
    assert len(anchors) == 2
    assert {next(iter(out.successors(a))) for a in anchors} == {"R0", "Arm2.R0"}


def test_collapse_chains_makes_one_edge_per_serial_run():
    p = program(FIVE_BAR)
    g = split_anchors(build_graph(p), p.anchors)
    collapsed, segments = collapse_chains(g)
    runs = sorted(s.components for s in segments)
    assert runs == [("Arm2.R0", "Arm2.B0", "Arm2.R1", "Arm2.B1"), ("R0", "B0", "R1", "B1")]
    assert all(s.end == "R2" for s in segments)
    assert collapsed.number_of_nodes() == 3  # two grounds and the meeting vertex


def test_collapse_keeps_a_branch_point():
    text = (
        "A = Revolute(actuated)\nB = Beam()\nC = Revolute(actuated)\nD = Revolute(actuated)\n"
        "X = A -> B -> C\nY = B -> D\nAnchor(A, (0,0,0))\nEndEffector(C)\n"
    )
    p = program(text)
    _, segments = collapse_chains(split_anchors(build_graph(p), p.anchors))
    assert {(s.start, s.end) for s in segments} >= {("B", "C"), ("B", "D")}


def test_path_cover_uses_every_edge_once_in_few_paths():
    p = program(FIVE_BAR)
    g = split_anchors(build_graph(p), p.anchors)
    paths = path_cover(g)
    assert len(paths) == 2
    used = [(a, b) for path in paths for a, b in zip(path, path[1:])]
    assert sorted(used) == sorted((a, b) for a, b in g.edges())


@pytest.mark.parametrize(
    ("kind", "agreement"),
    [
        ("Revolute()", "position+axis"),
        ("Spherical()", "position"),
        ("Link()", "pose"),
        ("Prismatic()", "generic"),
        ("Universal()", "generic"),
    ],
)
def test_meeting_agreement_follows_the_joint_kind(kind, agreement):
    text = (
        f"M = {kind}\nA = Revolute(actuated)\nB = Revolute(actuated)\n"
        "L1 = A -> Beam() -> M\nL2 = B -> Beam() -> M\n"
        "Anchor(A, (0,0,0))\nAnchor(B, (1,0,0))\nEndEffector(M)\n"
    )
    p = program(text)
    (m,) = meetings(split_anchors(build_graph(p), p.anchors))
    assert (m.vertex, m.agreement) == ("M", agreement)
    assert m.primary == "L1.Beam1" and m.others == ("L2.Beam1",)


def test_anchor_on_a_joined_vertex_fixes_its_whole_pose():
    text = "A = Revolute(actuated)\nB = Revolute()\nX = A -> Beam() -> B\nAnchor(A, (0,0,0))\nAnchor(B, (1,0,0))\nEndEffector(B)\n"
    p = program(text)
    (m,) = meetings(split_anchors(build_graph(p), p.anchors))
    assert m.agreement == "pose" and m.primary.startswith("@anchor")
