"""The graph IR: a networkx multigraph of components (and, after ``split_anchors``, anchors).

Vertices are component names (attribute ``component``: the :class:`~mperl_compiler.ir.Component`)
and anchor vertices ``"@anchor:k"`` (attribute ``anchor``).  An edge ``A -> B`` says B's input
frame sits on A's output frame; its ``order`` is the position of the edge in the source, so
the first chain written through a vertex stays identifiable (it defines that vertex's frame).
"""

from __future__ import annotations

import networkx as nx

from ..diagnostics import SourceError
from ..ir import Program
from .cycles import first_cycle


def build_graph(program: Program) -> nx.MultiDiGraph:
    """One vertex per component, one edge per ``->`` written (duplicates collapse)."""
    g = nx.MultiDiGraph()
    for name, component in program.components.items():
        g.add_node(name, component=component)
    seen: set[tuple[str, str]] = set()
    for order, (a, b) in enumerate(program.edges):
        if (a, b) in seen:
            continue
        seen.add((a, b))
        g.add_edge(a, b, order=order)
    cycle = first_cycle(program.components, program.edges)  # the front end's search
    if cycle is not None:
        component = program.components[cycle[0]]
        raise SourceError(
            f"the chains form a cycle ({' -> '.join(cycle)}); frames must flow one way",
            component.span,
        )
    return g


def induced(g: nx.MultiDiGraph, nodes) -> nx.MultiDiGraph:
    """The subgraph of ``g`` on ``nodes`` as a graph of its own (attributes shared, as a view
    shares them), built from ``g``'s own adjacency: copying ``g.subgraph(nodes)`` filters
    every lookup and cost a second for a 1,000-joint chain."""
    keep = set(nodes)
    out = nx.MultiDiGraph()
    out.add_nodes_from((v, g.nodes[v]) for v in g.nodes if v in keep)
    out.add_edges_from(
        (u, v, k, d) for u, v, k, d in g.edges(keys=True, data=True) if u in keep and v in keep
    )
    return out


def is_anchor(g: nx.MultiDiGraph, v: str) -> bool:
    return "anchor" in g.nodes[v]


def in_edges_ordered(g: nx.MultiDiGraph, v: str) -> list[tuple[str, str, dict]]:
    """Incoming edges of ``v`` in source order: the first one defines v's frame."""
    # Straight from the predecessor adjacency: ``g.in_edges(v)`` on a subgraph view costs
    # time in the size of the whole graph.
    edges = [(u, v, data) for u, keyed in g.pred[v].items() for data in keyed.values()]
    return sorted(edges, key=lambda e: e[2].get("order", -1))


def all_in_edges_ordered(g: nx.MultiDiGraph) -> dict[str, list[tuple[str, str, dict]]]:
    """``in_edges_ordered`` of every vertex at once, in one pass over the edges (a lookup per
    vertex on a networkx view costs a hundred microseconds: seconds for a long chain)."""
    out: dict[str, list[tuple[str, str, dict]]] = {v: [] for v in g.nodes}
    for u, v, data in g.edges(data=True):
        out[v].append((u, v, data))
    for edges in out.values():
        if len(edges) > 1:
            edges.sort(key=lambda e: e[2].get("order", -1))
    return out


def primary_predecessor(g: nx.MultiDiGraph, v: str) -> str | None:
    edges = in_edges_ordered(g, v)
    return edges[0][0] if edges else None
