"""What the analysis stages add up to: :class:`Analysis`, frozen; the build adds the map and
the mesh placements by making a new one (``dataclasses.replace``), never by writing into it."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import networkx as nx
import numpy as np

from ..diagnostics import SourceError
from ..graph.passes import Segment
from ..ir import Program
from ..model.build import KinematicModel
from ..model.controller_model import ControllerModel
from ..nodes import Node
from ..runtime.kinematics import Kinematics
from .cables import CableStatics
from .mobility import Mobility


@dataclass(frozen=True)
class Analysis:
    program: Program
    graph: nx.MultiDiGraph  # after split_anchors
    segments: list[Segment]  # chains after collapsing
    cover: list[list[str]]  # minimal path cover (Decompose)
    model: KinematicModel
    controller: ControllerModel  # the controller's MODEL, typed (``runtime``: its dict)
    statics: dict[str, float]
    home: np.ndarray  # every variable at start-up
    mobility: Mobility
    warnings: tuple[SourceError, ...] = ()
    synthesis: dict[str, float] = field(default_factory=dict)
    synthesis_note: str = ""
    nodes: tuple[Node, ...] = ()
    cables: CableStatics | None = None  # whether the cables hold a load at home
    cable_workspace: dict | None = None  # and across the mapped workspace (build only)
    motor_loads: dict | None = None  # at home, and over the map (build)
    singularity_map: dict | None = None  # the workspace map (build only)
    parts: list | None = None  # the STLs' placements (build only: the mesh backend)
    bought: list | None = None  # the motors' boxes (build only)
    home_frames: dict | None = None  # every component frame at home (build: the meshes')
    map_configurations: tuple | None = None  # the configuration of each map point (build)

    @cached_property
    def runtime(self) -> dict:
        """The controller's ``MODEL`` data (``ControllerModel.to_dict``, made once)."""
        return self.controller.to_dict()

    def kinematics(self) -> Kinematics:
        from ..model.straight import compiled  # the straight-line frames (at first use)

        return Kinematics(self.runtime, compiled(self.runtime))

    def robot_edges(self) -> list[tuple[str, str]]:
        """The graph's edges into the robot's components: between them, and from anchors
        (``@anchor:k``)."""
        robot = set(self.model.components)
        return [
            (u, v)
            for u, v in self.graph.edges()
            if v in robot and (u in robot or u.startswith("@anchor"))
        ]
