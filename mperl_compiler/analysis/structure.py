"""The robot's structure: what takes part in it, its chains after collapsing, its path
cover, the motors beyond the end effector (tools), and warnings about components that move
nothing.  Linear in the size of the graph."""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx

from ..diagnostics import SourceError
from ..frontend.limits import MAX_WARNINGS
from ..graph.ir import induced
from ..graph.passes import Segment, beyond_end_effector, collapse_chains, path_cover
from ..ir import Program
from ..model.build import KinematicModel


@dataclass(frozen=True)
class Structure:
    segments: list[Segment]  # chains after collapsing
    cover: list[list[str]]  # minimal path cover (Decompose)
    tools: tuple[str, ...]  # motors beyond the end effector: driven by ``actuate`` alone
    warnings: tuple[SourceError, ...]


def structure(program: Program, g: nx.MultiDiGraph, model: KinematicModel) -> Structure:
    """``g``: the graph after ``split_anchors``."""
    robot_vertices = set(model.components) | {v for v in g if "anchor" in g.nodes[v]}
    # One copy, not a networkx view: every lookup on a view filters, which cost seconds on a
    # 1,000-joint chain.
    robot_graph = induced(g, robot_vertices)
    _, segments = collapse_chains(robot_graph, keep={model.end_effector_component})
    cover = path_cover(robot_graph)
    unused = [name for name in program.components if name not in robot_vertices]
    tools, beyond = _beyond(program, robot_graph, model.end_effector_component)
    return Structure(segments, cover, tools, (*_unused_warnings(program, unused), *beyond))


def _unused_warnings(program: Program, unused: list[str]) -> list[SourceError]:
    warnings = [
        SourceError(
            f"'{name}' is not connected to the end effector and takes no part in the robot",
            program.components[name].span,
            severity="warning",
        )
        for name in unused[:MAX_WARNINGS]
    ]
    if len(unused) > MAX_WARNINGS:  # one line for the rest, not thousands
        rest = unused[MAX_WARNINGS:]
        warnings.append(
            SourceError(
                f"and {len(rest):,} more components from here on ('{rest[0]}', ...) are not"
                " connected to the end effector either",
                program.components[rest[0]].span,
                severity="warning",
            )
        )
    return warnings


def _beyond(program: Program, robot_graph, ee: str) -> tuple[tuple[str, ...], list]:
    """The tools' motors, and a warning per motor or encoder after the end effector."""
    beyond = beyond_end_effector(robot_graph, ee)
    tools: list[str] = []
    warnings = []
    for name, c in program.components.items():
        flag = c.attrs.get("flag")
        if name not in beyond or flag not in ("actuated", "sensed"):
            continue
        if flag == "actuated":
            tools += [p.name for p in c.params if p.role == "actuated"]
        what = (
            "its motor is a tool's (a gripper's): actuate() drives it, inverse kinematics"
            " leaves it where it is"
            if flag == "actuated"
            else "its encoder reads nothing the end effector's pose depends on"
        )
        warnings.append(
            SourceError(
                f"'{name}' comes after the end effector '{ee}' and cannot move it: {what}",
                c.span,
                severity="warning",
            )
        )
    return tuple(tools), warnings
