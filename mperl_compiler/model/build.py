"""The kinematic model: frames as products of ops, closure constraints, and the IK plan.

From the normalised graph: every vertex's input frame is the output frame of its *primary*
predecessor (the first chain written through it), back to an anchor; so every frame of
interest -- the end effector, each arrival at a meeting vertex -- is an anchor pose times the
ops of the components along that path.  Each further arrival at a meeting vertex is one
closure constraint, of the agreement the vertex's joint requires (graph.passes.meet).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Generic, TypeVar

import numpy as np

from ..diagnostics import SourceError, Span
from ..graph.ir import all_in_edges_ordered, induced, is_anchor
from ..graph.passes import Meeting, meetings
from ..ir import Component, Op, Param, Program
from ..runtime.se3 import ROT, TRANS, motion_matrix, pose_matrix
from .controller_model import (
    KinematicCore,
    MotionOp,
    RuntimeClosure,
    RuntimeFrame,
    Variable,
)

if TYPE_CHECKING:  # networkx is imported by the graph stage that makes ``g``
    import networkx as nx

T = TypeVar("T")


class Shared(Sequence, Generic[T]):
    """A read-only sequence that is its predecessor's plus a few items, sharing the prefix
    instead of copying it: every component's path and ops from its anchor cost O(1) each,
    not O(depth) (copies made a 1,000-joint chain's model quadratic, ~80 MB).  ``len`` and
    the last items are O(1); iteration O(length)."""

    __slots__ = ("_prefix", "_items", "_length")

    def __init__(self, prefix: Shared[T] | None, items: Sequence[T]):
        self._prefix = prefix
        self._items = tuple(items)
        self._length = (len(prefix) if prefix is not None else 0) + len(self._items)

    def __len__(self) -> int:
        return self._length

    def __getitem__(self, i):
        if isinstance(i, slice):
            return list(self)[i]
        k = i + self._length if i < 0 else i
        if not 0 <= k < self._length:
            raise IndexError(i)
        node = self
        while k < node._length - len(node._items):  # in an earlier node
            node = node._prefix
        return node._items[k - (node._length - len(node._items))]

    def __iter__(self) -> Iterator[T]:
        nodes, node = [], self
        while node is not None:
            nodes.append(node._items)
            node = node._prefix
        for items in reversed(nodes):
            yield from items

    def __add__(self, other: Sequence[T]) -> list[T]:
        return [*self, *other]

    def __eq__(self, other) -> bool:
        return isinstance(other, Sequence) and list(self) == list(other)

    def __repr__(self) -> str:
        return f"Shared({list(self)!r})"


@dataclass
class FrameDef:
    """``base · op1 · op2 ...``: a world pose as the product of a fixed pose and ops."""

    name: str
    base: np.ndarray
    ops: Sequence[Op]  # a list, or (component inputs) a ``Shared`` one
    path: Sequence[str]  # components along the way, anchor first


@dataclass
class ClosureDef:
    kind: str  # "pose" | "position" | "position+axis"
    a: int  # frame index (the primary arrival)
    b: int  # frame index (the other arrival)
    vertex: str
    axis: int = 2
    span: Span | None = None


@dataclass
class KinematicModel:
    variables: list[Param]  # every dynamic parameter, then generic meetings' extra ones
    statics: dict[str, float | None]
    frames: list[FrameDef]
    closures: list[ClosureDef]
    end_effector: int  # frame index
    end_effector_component: str
    components: list[str] = field(default_factory=list)  # those in the robot, source order
    # Every component's input frame along its primary path (for parts and the assembly).
    inputs: dict[str, FrameDef] = field(default_factory=dict)
    component_ops: dict[str, list[Op]] = field(default_factory=dict)
    # Ball joints (three turns about one point), as the full names of their variables.
    balls: list[list[str]] = field(default_factory=list)

    @property
    def actuators(self) -> list[str]:
        return [p.name for p in self.variables if p.role == "actuated"]


def _anchor_pose(anchor) -> np.ndarray:
    return pose_matrix(anchor.position, anchor.rpy)


def _end_effector(program: Program, g: nx.MultiDiGraph) -> str:
    if program.end_effector is not None:
        return program.end_effector
    sinks = [v for v in g.nodes if not is_anchor(g, v) and g.out_degree(v) == 0]
    if len(sinks) == 1:
        return sinks[0]
    raise SourceError(
        "no EndEffector(...) given and the structure has "
        + (f"{len(sinks)} ends ({', '.join(sinks[:4])})" if sinks else "no end")
        + "; say which component carries the tool",
        Span(1, 1),
    )


class _Outputs:
    """World pose of each vertex's output frame along primary predecessors, as
    ``(base, ops, path)``; memoised, iterative (deep chains); ops and path are ``Shared``
    with the predecessor's."""

    def __init__(self, sub: nx.MultiDiGraph, incoming: dict):
        self.sub, self.incoming = sub, incoming
        self.known: dict[str, tuple[np.ndarray, Shared[Op], Shared[str]]] = {}

    def __call__(self, u: str) -> tuple[np.ndarray, Shared[Op], Shared[str]]:
        stack = [u]
        while stack:
            v = stack[-1]
            if v not in self.known:
                pred = self._step(v)
                if pred is not None:
                    stack.append(pred)
                    continue
            stack.pop()
        return self.known[u]

    def _step(self, v: str) -> str | None:
        """Settle ``v`` if its predecessor is known; else the predecessor to settle first."""
        sub = self.sub
        if is_anchor(sub, v):
            self.known[v] = (
                _anchor_pose(sub.nodes[v]["anchor"]),
                Shared(None, ()),
                Shared(None, ()),
            )
            return None
        edges = self.incoming[v]
        component: Component = sub.nodes[v]["component"]
        if not edges:
            raise SourceError(
                f"'{v}' starts a chain but is not anchored: its position in the world is"
                f" unknown; add Anchor({v}, (x, y, z)) or attach it to the structure",
                component.span,
            )
        pred = edges[0][0]
        if pred not in self.known:
            return pred
        base, ops, path = self.known[pred]
        self.known[v] = (base, Shared(ops, component.ops), Shared(path, (v,)))
        return None


def build_model(program: Program, g: nx.MultiDiGraph) -> KinematicModel:
    """``g`` is the graph after ``split_anchors``."""
    ee = _end_effector(program, g)
    # The robot is what is connected to the end effector; the rest is not part of it.
    import networkx as nx  # (the caller's graph: already imported)

    robot = nx.node_connected_component(g.to_undirected(as_view=True), ee)
    sub = induced(g, robot)  # a graph of its own: lookups on a view are slow
    order = [c for c in program.components if c in robot]
    incoming = all_in_edges_ordered(sub)  # once: a lookup per vertex on the view is slow
    output = _Outputs(sub, incoming)

    frames: list[FrameDef] = []

    def add_frame(name: str, base, ops, path) -> int:
        frames.append(FrameDef(name, base, list(ops), list(path)))
        return len(frames) - 1

    params = [p for c in order for p in program.components[c].params]
    variables = [p for p in params if p.dynamic]
    statics = {p.name: p.value for p in params if not p.dynamic}
    ee_frame = add_frame(ee, *output(ee))

    closures: list[ClosureDef] = []
    for meeting in meetings(sub):
        closures.extend(_closures(meeting, sub, output, add_frame, variables))
    # Each component's input frame: its primary predecessor's output (anchored ones have none).
    inputs = {v: FrameDef(f"{v}.input", *output(incoming[v][0][0])) for v in order if incoming[v]}
    return KinematicModel(
        variables,
        statics,
        frames,
        closures,
        ee_frame,
        ee,
        components=order,
        inputs=inputs,
        component_ops={v: program.components[v].ops for v in order},
        balls=_balls(program, order, {p.name for p in variables}),
    )


def _balls(program: Program, order: list[str], names: set[str]) -> list[list[str]]:
    """Ball joints (three turns about one point) as the full names of their variables: each
    joint's own, and its copies where it is a generic meeting (``V.meetK.param``)."""
    # The copies by joint: looked up, not searched for among all names per joint (that was
    # quadratic).
    meet_copies: dict[str, set[str]] = {}
    for n in names:
        head, sep, rest = n.rpartition(".meet")
        if sep and head in program.components:
            meet_copies.setdefault(head, set()).add("meet" + rest.split(".")[0])
    balls = []
    for v in order:
        component = program.components[v]
        prefixes = [""] + [f"{c}." for c in sorted(meet_copies.get(v, set()))]
        for trio in component.attrs.get("balls", ()):
            for prefix in prefixes:
                full = [
                    component.param(local).name if not prefix else f"{v}.{prefix}{local}"
                    for local in trio
                ]
                if all(n in names for n in full):
                    balls.append(full)
    return balls


def _closures(meeting: Meeting, g, output, add_frame, variables: list[Param]) -> list[ClosureDef]:
    v = meeting.vertex
    component: Component = g.nodes[v]["component"]
    primary = add_frame(f"{v}<-{meeting.primary}", *output(meeting.primary))
    out = []
    for k, other in enumerate(meeting.others, start=2):
        b = add_frame(f"{v}<-{other}", *output(other))
        kind, axis, a = meeting.agreement, 2, primary
        if kind == "position+axis":
            axis = component.ops[0].axis
        elif kind == "generic":
            # The arrivals may differ by a motion of this joint: fresh passive copies of its
            # parameters, so  F_primary · S(q') = F_other.
            rename = {}
            for p in component.params:
                if p.dynamic:
                    copy = Param(
                        f"{v}.meet{k}.{p.local}",
                        p.local,
                        "passive",
                        p.lo,
                        p.hi,
                        None,
                        p.unit,
                        p.span,
                        p.periodic,
                    )
                    variables.append(copy)
                    rename[p.name] = copy.name
            ops = [o.renamed(rename) for o in component.ops]
            base, prim_ops, path = output(meeting.primary)
            a = add_frame(f"{v}<-{meeting.primary}#{k}", base, prim_ops + ops, path + [v])
            kind = "pose"
        out.append(ClosureDef(kind, a, b, v, axis, component.span))
    return out


# --------------------------------------------------------------------------- runtime data
def op_matrix(op: Op, value: float) -> np.ndarray:
    """The 4x4 of ``op``'s motion by ``value`` (a turn about, or a slide along, its axis)."""
    return motion_matrix(ROT if op.kind == "rot" else TRANS, op.axis, value)


IDENTITY = np.eye(4)
IDENTITY.flags.writeable = False  # a shared base (``FrameDef.base``): never modified


def runtime_frames(
    model: KinematicModel, statics: dict[str, float], frames=None, parents=None
) -> list[RuntimeFrame]:
    """Frames in the runtime's form: constants folded, one op per variable motion;
    ``parents`` (component frames): each frame's ``RuntimeFrame.parent``."""
    index = {p.name: i for i, p in enumerate(model.variables)}
    frames = model.frames if frames is None else frames
    parents = [None] * len(frames) if parents is None else parents
    return [_runtime_frame(f, statics, index, parent) for f, parent in zip(frames, parents)]


def _runtime_frame(frame: FrameDef, statics, index: dict[str, int], parent) -> RuntimeFrame:
    consts = [frame.base.copy()]
    # The constants still exactly the identity need no rounding (most of a long chain's
    # component frames: 5,000 roundings were a third of their cost).
    plain = [frame.base is IDENTITY]
    ops = []
    for op in frame.ops:
        if op.param is None or op.param in statics:
            value = op.value(statics[op.param], statics) if op.param else op.const
            if value != 0.0:
                consts[-1] = consts[-1] @ op_matrix(op, value)
                plain[-1] = False
        else:  # a static scale (a helical joint's lead) folded into the coefficient
            kind = ROT if op.kind == "rot" else TRANS
            coeff = op.coefficient(statics)
            ops.append(MotionOp(kind, op.axis, index[op.param], coeff, op.const))
            consts.append(IDENTITY.copy())  # (a copy: np.eye costs ~5x more, per motion)
            plain.append(True)
    rounded = tuple(c if same else np.round(c, 15) for c, same in zip(consts, plain))
    return RuntimeFrame(frame.name, rounded, tuple(ops), parent)


def kinematic_core(
    model: KinematicModel, statics: dict[str, float], plan: list[dict] | tuple = ()
) -> KinematicCore:
    """The kinematic part of the controller's model (``controller_model.KinematicCore``)."""
    index = {p.name: i for i, p in enumerate(model.variables)}
    return KinematicCore(
        variables=tuple(
            Variable(p.name, p.role, p.lo, p.hi, p.unit, p.periodic) for p in model.variables
        ),
        frames=tuple(runtime_frames(model, statics)),
        closures=tuple(RuntimeClosure(c.kind, c.a, c.b, c.axis, c.vertex) for c in model.closures),
        end_effector=model.end_effector,
        balls=tuple(
            tuple(index[n] for n in trio) for trio in model.balls if all(n in index for n in trio)
        ),
        plan=tuple(plan),
    )


def component_poses(model: KinematicModel, statics: dict[str, float], x: np.ndarray):
    """World poses ``{component: (input 4x4, output 4x4)}`` at the configuration ``x``.

    Linear in the robot's size: a component's input is its primary predecessor's output (the
    last component of its path; an anchor's pose where the path is empty), so each pose is
    one product of the component's own motions with one already known.  (Evaluating every
    input frame from its anchor was quadratic: 4 s for a 200-joint chain.)"""
    index = {p.name: i for i, p in enumerate(model.variables)}

    def motions(v: str, T: np.ndarray) -> np.ndarray:
        for op in model.component_ops[v]:
            if op.param is None:
                value = op.const
            else:
                q = statics[op.param] if op.param in statics else x[index[op.param]]
                value = op.value(float(q), statics)
            if value != 0.0:
                T = T @ op_matrix(op, value)
        return T

    poses: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    # A predecessor's path is one shorter than its successor's: shorter paths first.
    for v, d in sorted(model.inputs.items(), key=lambda item: len(item[1].path)):
        T_in = poses[d.path[-1]][1] if d.path else np.array(d.base, dtype=float)
        poses[v] = (T_in, motions(v, T_in))
    return {v: poses[v] for v in model.inputs}
