"""Collapse chains: compose runs of components into single edges between junctions.

A junction is an anchor, a vertex where paths meet (in-degree > 1), a vertex where the
structure branches (out-degree > 1), a source or a sink, or the end effector.  Between two
junctions the components form a serial run whose states compose into one transform (their
ops concatenated): ``(P1 ⊎ P2, C1 ∧ C2, S1·S2)``.  The result is a multigraph on junctions
whose edges carry the run (``components``: the vertices strictly between, in order).
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx


@dataclass(frozen=True)
class Segment:
    start: str
    end: str
    components: tuple[str, ...]


def junctions(g: nx.MultiDiGraph, keep: set[str] = frozenset()) -> set[str]:
    return {
        v
        for v in g.nodes
        if v in keep or g.in_degree(v) != 1 or g.out_degree(v) != 1 or "anchor" in g.nodes[v]
    }


def collapse_chains(
    g: nx.MultiDiGraph, keep: set[str] = frozenset()
) -> tuple[nx.MultiDiGraph, list[Segment]]:
    """The collapsed multigraph and its segments (deterministic order: by source order)."""
    js = junctions(g, keep)
    out = nx.MultiDiGraph()
    for v in js:
        out.add_node(v, **g.nodes[v])
    segments: list[Segment] = []
    starts = sorted(
        ((u, v, d.get("order", 0)) for u, v, d in g.edges(data=True) if u in js),
        key=lambda e: e[2],
    )
    for u, v, order in starts:
        inner: list[str] = []
        while v not in js:
            inner.append(v)
            (v,) = list(g.successors(v))
        segment = Segment(u, v, tuple(inner))
        segments.append(segment)
        out.add_edge(u, v, segment=segment, order=order)
    return out, segments
