"""The controller's model, typed: what the generated ``MODEL`` dict holds, filled once.

Three layers, each a frozen dataclass:

- :class:`KinematicCore` -- the variables, the frames folded into the runtime's form
  (constant 4x4 matrices between one motion per variable), the closures and the IK plan.  It
  is what ``model/closed_form.py`` and ``model/analytic6r.py`` recognise closed forms on, and
  what a runtime ``Kinematics`` is built from before the analysis is done (``to_dict``).
- the closed-form specs of ``closed_form.py`` / ``analytic6r.py`` (each with ``to_dict``);
- :class:`ControllerModel` -- the core, the solver settings the analysis found (task rows,
  idle motions, degrees of freedom), home, the bus nodes, the motor loads and (build only)
  the singularity map.

``ControllerModel.to_dict()`` is the only thing the generated code reads: the dict, key for
key and in the same order, that the controller's ``MODEL`` literal is written from.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np


class Spec(Protocol):
    """A closed-form solver's data (``closed_form.py``, ``analytic6r.py``)."""

    def to_dict(self) -> dict: ...


class MotionOp(NamedTuple):
    """One variable motion of a runtime frame: ``kind`` (ROT/TRANS) about/along ``axis`` by
    ``coeff · x[var] + offset``."""

    kind: int
    axis: int
    var: int
    coeff: float
    offset: float


@dataclass(frozen=True)
class RuntimeFrame:
    """``consts[0] · m(ops[0]) · consts[1] · ...``; ``parent`` (component frames only): the
    index of the frame this one is relative to (-1: the world)."""

    name: str
    consts: tuple[np.ndarray, ...]  # 4x4, rounded to 15 decimals as written
    ops: tuple[MotionOp, ...]
    parent: int | None = None

    def to_dict(self) -> dict:
        out = {
            "name": self.name,
            "consts": [c.tolist() for c in self.consts],
            "ops": [list(op) for op in self.ops],
        }
        if self.parent is not None:
            out["parent"] = self.parent
        return out


@dataclass(frozen=True)
class Variable:
    name: str
    role: str
    lo: float
    hi: float
    unit: str | None
    periodic: bool = True  # False: an angle that must not wrap (a screw's)

    def to_dict(self) -> dict:
        out = asdict(self)  # the fields, in their order
        if self.periodic:  # said only where an angle must not wrap: other models unchanged
            del out["periodic"]
        return out


@dataclass(frozen=True)
class RuntimeClosure:
    kind: str  # "pose" | "position" | "position+axis"
    a: int
    b: int
    axis: int
    vertex: str

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class KinematicCore:
    """The kinematic part of the controller's model (see the module doc)."""

    variables: tuple[Variable, ...]
    frames: tuple[RuntimeFrame, ...]
    closures: tuple[RuntimeClosure, ...]
    end_effector: int
    balls: tuple[tuple[int, ...], ...]
    plan: tuple[dict, ...]

    @property
    def roles(self) -> list[str]:
        return [v.role for v in self.variables]

    def to_dict(self, **solver: Any) -> dict:
        """The ``MODEL`` keys of the core, then ``solver`` (closed forms, task rows ...): the
        dict a runtime ``Kinematics`` is built from."""
        return {
            "variables": [v.to_dict() for v in self.variables],
            "frames": [f.to_dict() for f in self.frames],
            "closures": [c.to_dict() for c in self.closures],
            "end_effector": self.end_effector,
            "balls": [list(b) for b in self.balls],
            "plan": [dict(step) for step in self.plan],
            "task_rows": solver.pop("task_rows", [0, 1, 2, 3, 4, 5]),
            "idle": solver.pop("idle", 0),
            **solver,
        }


@dataclass(frozen=True)
class ClosedForms:
    """The closed-form solvers recognised for a robot (at most one of the leg kinds)."""

    legs: Spec | None = None
    points: Spec | None = None
    ur_arm: Spec | None = None
    cranks: Spec | None = None
    rods: Spec | None = None  # (runtime/legs/rod.py)
    carriage: Spec | None = None  # (runtime/legs/carriage.py)

    def items(self) -> list[tuple[str, Spec]]:
        pairs = (("legs", self.legs), ("points", self.points), ("ur_arm", self.ur_arm))
        pairs += (("carriage", self.carriage),)
        return [(k, v) for k, v in pairs if v is not None]


@dataclass(frozen=True)
class NodeEntry:
    """One bus node as the controller sees it."""

    name: str
    address: int
    kind: str
    unit: str
    steps_per_unit: float  # the controller's arrival check: one step

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class TaskSettings:
    """What the mobility analysis tells the solvers."""

    task_rows: tuple[int, ...]
    idle: int
    redundant_actuation: bool
    underactuated: bool
    dof: int


@dataclass(frozen=True)
class WorkspaceData:
    """The singularity threshold and a compact copy of the map (``Robot.trajectory``)."""

    threshold: float
    compact_map: dict


@dataclass(frozen=True)
class ControllerModel:
    """Everything the generated controller's ``MODEL`` holds (see the module doc)."""

    core: KinematicCore
    tools: tuple[str, ...]
    component_frames: tuple[RuntimeFrame, ...]
    closed_forms: ClosedForms
    settings: TaskSettings
    home: tuple[float, ...]
    nodes: tuple[NodeEntry, ...]
    loads: dict | None = None
    workspace: WorkspaceData | None = None
    collision: dict | None = None  # the parts' boxes (analysis/collision.py; build only)

    def to_dict(self) -> dict:
        s = self.settings
        out = self.core.to_dict(task_rows=list(s.task_rows), idle=s.idle)
        out["tools"] = list(self.tools)
        out["component_frames"] = [f.to_dict() for f in self.component_frames]
        for key, spec in self.closed_forms.items():
            out[key] = spec.to_dict()
        out["redundant_actuation"] = s.redundant_actuation
        out["underactuated"] = s.underactuated
        out["dof"] = s.dof  # a full pose asks 6: fewer make most poses unreachable
        if self.closed_forms.cranks is not None:
            out["cranks"] = self.closed_forms.cranks.to_dict()
        if self.closed_forms.rods is not None:
            out["rods"] = self.closed_forms.rods.to_dict()
        out["home"] = list(self.home)
        out["nodes"] = [n.to_dict() for n in self.nodes]
        if self.loads is not None:
            out["loads"] = self.loads
        if self.workspace is not None:
            out["singularity_threshold"] = self.workspace.threshold
            out["singularity_map"] = self.workspace.compact_map
        if self.collision is not None:
            out["collision"] = self.collision
        return out
