"""Meeting vertices: where several paths arrive at one component, what must they agree on?

At a Spherical the position, at a Revolute the position and its axis, at a rigid component
the whole pose; any other joint kind lets the arrivals differ by a motion of that joint (fresh
passive parameters, ``generic``).  The first arrival in source order defines the frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx

from ..ir import all_in_edges_ordered


@dataclass(frozen=True)
class Meeting:
    vertex: str
    primary: str  # predecessor whose path defines the vertex's frame
    others: tuple[str, ...]  # the other predecessors, each one closure constraint
    agreement: str  # "pose" | "position" | "position+axis" | "generic"


def meetings(g: nx.MultiDiGraph) -> list[Meeting]:
    out = []
    incoming = all_in_edges_ordered(g)
    for v, attrs in g.nodes(data=True):
        if "component" not in attrs:
            continue
        preds = [e[0] for e in incoming[v]]
        if len(preds) > 1:
            component = g.nodes[v]["component"]
            # An anchor fixes the input frame itself (CONTRACT §2): the whole pose must agree.
            agreement = "pose" if "anchor" in g.nodes[preds[0]] else component.transmits
            out.append(Meeting(v, preds[0], tuple(preds[1:]), agreement))
    return out
