"""A path cover: few simple directed paths that together use every edge once.

It is the front end's one chain decomposition (``Decompose``: chains from a base to a tip in
source order, :func:`~mperl_compiler.frontend.check.decompose.serial_chains`), with each
edge kept on the first chain through it only (a delta's second and third legs end at the
platform).  Linear in the edges for chains and trees.
"""

from __future__ import annotations

import networkx as nx

from ..decompose import edge_disjoint, serial_chains


def path_cover(g: nx.MultiDiGraph) -> list[list[str]]:
    edges = sorted(g.edges(data=True), key=lambda e: e[2].get("order", 0))  # source order
    return edge_disjoint(serial_chains(list(g.nodes), [(u, v) for u, v, _ in edges]))
