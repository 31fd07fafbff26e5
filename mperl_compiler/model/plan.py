"""The inverse-kinematics plan: which block of equations to solve for which unknowns, in order.

With the end effector fixed at its target, the chain that reaches it is solved first (the
task).  Every closure then involves variables already known and new ones; closures that share
new variables form one block, and blocks that share none are independent (each leg of a
Stewart platform, each cable, each arm of a five-bar).  This is the paper's observation that
fixing the end effector splits many parallel robots into serial chains, found on the graph of
equations and unknowns rather than by recognising robot types.
"""

from __future__ import annotations

import networkx as nx

from .build import KinematicModel


def frame_variables(model: KinematicModel, frame: int) -> set[int]:
    index = {p.name: i for i, p in enumerate(model.variables)}
    measured = {i for i, p in enumerate(model.variables) if p.role == "measured"}
    return {index[op.param] for op in model.frames[frame].ops if op.param in index} - measured


def ik_plan(model: KinematicModel) -> list[dict]:
    known = frame_variables(model, model.end_effector)
    plan = [{"task": True, "closures": [], "unknowns": sorted(known)}]
    needs = {
        k: (frame_variables(model, c.a) | frame_variables(model, c.b))
        for k, c in enumerate(model.closures)
    }
    # Bipartite graph of closures and their not-yet-known variables.
    g = nx.Graph()
    for k, variables in needs.items():
        g.add_node(("c", k))
        for v in variables - known:
            g.add_edge(("c", k), ("v", v))
    blocks = []
    for part in nx.connected_components(g):
        closures = sorted(k for kind, k in part if kind == "c")
        unknowns = sorted(v for kind, v in part if kind == "v")
        blocks.append({"task": False, "closures": closures, "unknowns": unknowns})
    blocks.sort(key=lambda b: b["closures"][0])
    # Closures whose variables are all known after the task are checked, not solved.
    return plan + [b for b in blocks if b["unknowns"]]
