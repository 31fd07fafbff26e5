"""Split anchors: every ``Anchor`` statement becomes a vertex of its own, fixed in the world.

Several components fixed to the ground are equivalent to each having its own copy of the
ground, which keeps the serial parts of the graph serial (each leg starts at its own anchor).
"""

from __future__ import annotations

import networkx as nx

from ...ir import Anchor


def split_anchors(g: nx.MultiDiGraph, anchors: list[Anchor]) -> nx.MultiDiGraph:
    out = g.copy()
    for k, anchor in enumerate(anchors):
        vertex = f"@anchor:{k}"
        out.add_node(vertex, anchor=anchor)
        out.add_edge(vertex, anchor.component, order=-1 - k)  # before every written edge
    return out
