"""The one cycle check of the connection graph: a directed cycle (A -> B -> A) has no
consistent frames.  networkx's depth-first search, linear in vertices and edges; the front end
reports a cycle at the edge that closes it, ``graph.ir.build_graph`` (for programs made by
other means) at its first component."""

from __future__ import annotations

from collections.abc import Iterable

from ..diagnostics import SourceError, Span

Edge = tuple[str, str]


def first_cycle(vertices: Iterable[str], edges: Iterable[Edge]) -> list[str] | None:
    """The first directed cycle found (depth first, in the order given), as ``[A, B, ..., A]``
    (its last edge closes it), or None when the graph has none."""
    vertices, edges = list(vertices), list(edges)
    if _acyclic(vertices, edges):  # the usual case, without importing networkx (0.3 s)
        return None
    import networkx as nx  # here: the front end, which calls this, imports nothing heavy

    graph = nx.DiGraph()
    graph.add_nodes_from(vertices)
    graph.add_edges_from(edges)
    try:
        loop = nx.find_cycle(graph)
    except nx.NetworkXNoCycle:
        return None
    return [u for u, _ in loop] + [loop[0][0]]


def _acyclic(vertices: list[str], edges: list[Edge]) -> bool:
    """Whether the graph has no directed cycle (the standard library's topological sorter,
    linear; networkx is imported only to name a cycle once one is known to exist)."""
    from graphlib import CycleError, TopologicalSorter

    order: TopologicalSorter[str] = TopologicalSorter({v: () for v in vertices})
    for u, v in edges:
        order.add(v, u)
    try:
        order.prepare()
    except CycleError:
        return False
    return True


def check_cycles(components: list[str], edges: dict[Edge, Span | None]) -> None:
    """Raise at the edge that closes the first cycle found, naming the cycle."""
    loop = first_cycle(components, edges)
    if loop is not None:
        raise SourceError(
            "this makes a cycle: "
            + " -> ".join(loop)
            + "; frames must run one way along the graph",
            edges[(loop[-2], loop[-1])],
        )
