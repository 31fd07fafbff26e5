"""The one chain decomposition (``Decompose``; ``graph.passes.path_cover`` derives from it).

:func:`serial_chains` finds paths in source order: the first edge not yet covered is extended
backwards to a vertex with no incoming edge and forwards to one with no outgoing edge,
preferring edges not yet covered.  So each chain of a parallel robot runs from its base to the
end effector (the dual SCARA gives its two arms), and trees give one chain per branch.  Time
and memory are linear in the edges for a chain or a tree (each extension step looks at one
vertex's neighbours).
"""

from __future__ import annotations

from itertools import pairwise

Edge = tuple[str, str]


def _extend(start: str, nexts: dict[str, list[str]], covered: set[Edge], forward: bool):
    """The path from ``start`` along ``nexts`` (successors or predecessors), not through a
    vertex twice, taking an edge not yet covered where there is one."""
    path, seen, at = [], {start}, start
    while True:
        options = [n for n in nexts[at] if n not in seen]
        if not options:
            return path
        at = _fresh_first(at, options, covered, forward)
        seen.add(at)
        path.append(at)


def _fresh_first(at: str, options: list[str], covered: set[Edge], forward: bool) -> str:
    """The first of ``options`` reached by an edge not yet covered, else the first."""
    edge = (lambda n: (at, n)) if forward else (lambda n: (n, at))
    return next((n for n in options if edge(n) not in covered), options[0])


def _adjacency(components: list[str], edges: list[Edge]):
    """Each vertex's successors and predecessors, in the edges' order."""
    succ: dict[str, list[str]] = {c: [] for c in components}
    pred: dict[str, list[str]] = {c: [] for c in components}
    for u, v in edges:
        succ[u].append(v)
        pred[v].append(u)
    return succ, pred


def serial_chains(components: list[str], edges: list[Edge]) -> list[list[str]]:
    """The serial chains of a system: paths that together cover every edge and vertex (an
    edge may lie on several), each from a vertex nothing enters to one nothing leaves."""
    inside = set(components)
    own = [(u, v) for u, v in edges if u in inside and v in inside]
    succ, pred = _adjacency(components, own)
    covered: set[Edge] = set()
    chains: list[list[str]] = []
    for u, v in own:
        if (u, v) not in covered:
            before = _extend(u, pred, covered, forward=False)
            path = [*reversed(before), u, v, *_extend(v, succ, covered, forward=True)]
            covered.update(pairwise(path))
            chains.append(path)
    return chains + _alone(components, chains)


def _alone(components: list[str], chains: list[list[str]]) -> list[list[str]]:
    """The components on no chain, each a chain of its own."""
    on_a_chain = {c for chain in chains for c in chain}
    return [[c] for c in components if c not in on_a_chain]


def edge_disjoint(chains: list[list[str]]) -> list[list[str]]:
    """The chains cut so that each edge lies on one path only: the first chain keeps an edge,
    later ones lose it (a delta's second and third legs end at the platform).  Single
    vertices are dropped."""
    used: set[Edge] = set()
    paths: list[list[str]] = []
    for chain in chains:
        runs = [[chain[0]]]
        for a, b in pairwise(chain):
            if (a, b) in used:
                runs.append([b])  # a new run after an edge another path has
            else:
                used.add((a, b))
                runs[-1].append(b)
        paths += [run for run in runs if len(run) > 1]
    return paths
