"""The one cycle check of the connection graph: a directed cycle (A -> B -> A) has no
consistent frames.  Iterative depth-first search, linear in vertices and edges; the front end
reports a cycle at the edge that closes it, ``graph.ir.build_graph`` (for programs made by
other means) at its first component."""

from __future__ import annotations

from collections.abc import Iterable

from ...diagnostics import SourceError, Span

Edge = tuple[str, str]


def first_cycle(vertices: Iterable[str], edges: Iterable[Edge]) -> list[str] | None:
    """The first directed cycle found, as ``[A, B, ..., A]`` (its last edge closes it), or
    None when the graph has none."""
    succ: dict[str, list[str]] = {}
    for u, v in edges:
        succ.setdefault(u, []).append(v)
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    for root in [*vertices, *succ]:
        if root not in state:
            loop = _search(root, succ, state)
            if loop is not None:
                return loop
    return None


def _search(root: str, succ: dict[str, list[str]], state: dict[str, int]) -> list[str] | None:
    path = [root]
    state[root] = 1
    stack = [iter(succ.get(root, ()))]
    while stack:
        nxt = next(stack[-1], None)
        if nxt is None:
            stack.pop()
            state[path.pop()] = 2
        elif state.get(nxt) == 1:
            return path[path.index(nxt) :] + [nxt]
        elif nxt not in state:
            state[nxt] = 1
            path.append(nxt)
            stack.append(iter(succ.get(nxt, ())))
    return None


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
