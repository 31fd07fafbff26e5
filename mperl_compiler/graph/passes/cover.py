"""A minimal path cover: few simple directed paths that together use every edge once.

For a DAG, the minimum number of paths covering every edge is the maximum over vertices of
the imbalance ``max(0, out - in)`` summed — found greedily by walking from sources and
preferring untaken edges; each path is a serial chain (``Decompose``), in source order.
"""

from __future__ import annotations

import networkx as nx


def path_cover(g: nx.MultiDiGraph) -> list[list[str]]:
    remaining = {(u, v, k): d.get("order", 0) for u, v, k, d in g.edges(keys=True, data=True)}
    # Each vertex's leaving edges, the earliest written last (popped first); and how many
    # remaining edges arrive at each vertex.  (Searching all remaining edges at every step
    # was quadratic: 0.6 s for a 1,000-joint chain.)
    leaving: dict[str, list[tuple[int, int, tuple]]] = {}
    in_deg: dict[str, int] = {}
    for i, (e, order) in enumerate(remaining.items()):
        leaving.setdefault(e[0], []).append((order, i, e))
        in_deg[e[1]] = in_deg.get(e[1], 0) + 1
    for edges in leaving.values():
        edges.sort(reverse=True)

    def next_edge(u: str):
        edges = leaving.get(u, [])
        while edges and edges[-1][2] not in remaining:
            edges.pop()
        return edges[-1][2] if edges else None

    paths: list[list[str]] = []
    while remaining:
        # Start where more edges leave than arrive among the remaining ones (or anywhere).
        first = min(remaining, key=lambda e: (in_deg.get(e[0], 0) > 0, remaining[e]))
        path = [first[0]]
        edge = first
        while edge is not None:
            del remaining[edge]
            in_deg[edge[1]] -= 1
            path.append(edge[1])
            edge = next_edge(edge[1])
        paths.append(path)
    return paths
