"""Components beyond the end effector: hanging off it, on no path from an anchor to it and in
no loop (``EndEffector(R1)`` on a chain that goes on to ``R2``).  Their joints cannot move the
end effector."""

from __future__ import annotations

import networkx as nx


def beyond_end_effector(g: nx.MultiDiGraph, end_effector: str) -> set[str]:
    """The vertices of ``g`` (after ``split_anchors``) that only the end effector joins to
    the rest: the parts of ``g`` without ``end_effector`` that hold no anchor and touch it."""
    # Built from the adjacency directly: ``nx.Graph`` of an undirected view filters every
    # lookup through the view (a fifth of a second for a 1,000-joint chain).
    rest = nx.Graph()
    rest.add_nodes_from(g)
    rest.add_edges_from((u, v) for u, nbrs in g.adj.items() for v in nbrs)
    neighbours = set(rest.neighbors(end_effector)) if end_effector in rest else set()
    rest.remove_nodes_from([end_effector])
    out: set[str] = set()
    for part in nx.connected_components(rest):
        if part & neighbours and not any("anchor" in g.nodes[v] for v in part):
            out |= part
    return out
