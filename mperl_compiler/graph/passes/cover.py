"""A minimal path cover: few simple directed paths that together use every edge once.

For a DAG, the minimum number of paths covering every edge is the maximum over vertices of
the imbalance ``max(0, out - in)`` summed — found greedily by walking from sources and
preferring untaken edges; each path is a serial chain (``Decompose``), in source order.
"""

from __future__ import annotations

import networkx as nx


def path_cover(g: nx.MultiDiGraph) -> list[list[str]]:
    remaining = {(u, v, k): d.get("order", 0) for u, v, k, d in g.edges(keys=True, data=True)}
    paths: list[list[str]] = []
    while remaining:
        # Start where more edges leave than arrive among the remaining ones (or anywhere).
        out_deg: dict[str, int] = {}
        in_deg: dict[str, int] = {}
        for u, v, _ in remaining:
            out_deg[u] = out_deg.get(u, 0) + 1
            in_deg[v] = in_deg.get(v, 0) + 1
        first = min(remaining, key=lambda e: (in_deg.get(e[0], 0) > 0, remaining[e]))
        path = [first[0]]
        edge = first
        while edge is not None:
            del remaining[edge]
            path.append(edge[1])
            options = [e for e in remaining if e[0] == edge[1]]
            edge = min(options, key=lambda e: remaining[e]) if options else None
        paths.append(path)
    return paths
