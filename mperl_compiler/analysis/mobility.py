"""Degrees of freedom: the Grübler–Kutzbach count, checked against the mechanism itself.

The Grübler–Kutzbach criterion ``M = Σf − λ·L`` (``L`` independent loops, ``λ`` = 6, or 3
for a planar mechanism) counts freedoms from the graph alone.  It is fooled by idle freedoms
(an S-P-S cable that can spin about itself) and by redundant constraints
(a delta's parallelograms keep the platform level three times over).  So we also measure the
mechanism at its home configuration: the null space of the closure Jacobian gives the
instantaneous mobility; with every actuator locked, what is left either moves the end
effector (under-actuated: an error) or not (idle freedoms); the rank of the actuators over
the mobility tells redundant actuation (8 cables for 6 freedoms).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import networkx as nx
import numpy as np

from ..diagnostics import SourceError
from ..graph.ir import induced
from ..graph.passes import meetings
from ..ir import Program
from ..model.build import KinematicModel
from ..model.controller_model import KinematicCore
from ..runtime.kinematics import Kinematics
from ..runtime.se3 import ROT
from .home import assembled_near

AGREEMENT_FREEDOMS = {"pose": 0, "position": 3, "position+axis": 1}


@dataclass(frozen=True)
class Mobility:
    gk: int  # Grübler–Kutzbach count
    planar: bool
    loops: int
    joint_freedoms: int
    instantaneous: int  # motions the closed mechanism has at home
    idle: int  # of those, motions that move neither an actuator nor the end effector's task
    dof: int  # end-effector freedoms (task space)
    actuators: int
    independent_actuators: int  # actuators that can move independently
    task: str  # "position" or "pose"
    free_motions: list[str] = field(default_factory=list)  # EE motions with motors locked
    msv_idle: int = 0  # idle passive motions (for the direct-singularity measure)

    @property
    def underactuated(self) -> bool:
        return bool(self.free_motions)

    @property
    def redundantly_actuated(self) -> bool:
        return self.independent_actuators < self.actuators

    @property
    def status(self) -> str:
        if self.underactuated:
            return "under-actuated"
        if self.dof == 0:
            return "immobile"
        if self.redundantly_actuated:
            return "redundantly actuated"
        if self.independent_actuators > self.dof:
            return "kinematically redundant"
        return "fully actuated"


def _null(A: np.ndarray, n: int) -> np.ndarray:
    if A.shape[0] == 0:
        return np.eye(n)
    _, s, vt = np.linalg.svd(A)
    tol = 1e-8 * max(1.0, s[0] if s.size else 1.0)
    rank = int(np.sum(s > tol))
    return vt[rank:].T


def _rank(A: np.ndarray) -> int:
    if A.size == 0:
        return 0
    s = np.linalg.svd(A, compute_uv=False)
    return int(np.sum(s > 1e-8 * max(1.0, s[0])))


def _nullity(A: np.ndarray, n: int) -> int:
    """``_null(A, n).shape[1]`` from the singular values alone: no ``n × n`` basis (a
    long chain's was most of the mobility's time)."""
    return n - _rank(A)


def _over(M: np.ndarray, N: np.ndarray | None) -> np.ndarray:
    """``M`` over the mobility's basis ``N``; ``None``: no closure, every motion is free
    (``M @ I``, a product of ``n × n`` for nothing)."""
    return M if N is None else M @ N


def _describe(v: np.ndarray) -> str:
    lin, ang = v[:3], v[3:]
    parts = []
    for label, w in (("translation along", lin), ("rotation about", ang)):
        if np.linalg.norm(w) > 1e-6:
            u = w / np.linalg.norm(w)
            parts.append(f"{label} ({u[0]:.2f}, {u[1]:.2f}, {u[2]:.2f})")
    return " with ".join(parts)


def _turn(axis: int, angle: float) -> np.ndarray:
    """The 3x3 rotation by ``angle`` about local axis ``axis`` (``axis_rotation``'s, for one
    angle: its array machinery cost more than the product)."""
    c, s = math.cos(angle), math.sin(angle)
    R = _EYE3.copy()  # (np.eye costs ~5x more: one a motion of a long chain)
    a, b = (axis + 1) % 3, (axis + 2) % 3
    R[a, a], R[a, b], R[b, a], R[b, b] = c, -s, s, c
    return R


_EYE3 = np.eye(3)


def _planar(core: KinematicCore, x: np.ndarray) -> bool:
    """All joint axes parallel and all slides perpendicular to them (at home)."""
    axes, slides = [], []
    for frame in core.frames:
        # Walk the frame op by op: the world axis of each op.  Only the rotation matters (a
        # slide turns nothing): 3x3 products, one rotation built from two floats per turn.
        R = frame.consts[0][:3, :3]
        for k, (kind, axis, var, coeff, offset) in enumerate(frame.ops):
            (axes if kind == ROT else slides).append(R[:, axis])
            if kind == ROT:
                R = R @ _turn(axis, coeff * x[var] + offset)
            R = R @ frame.consts[k + 1][:3, :3]
    if not axes:
        return False
    n = axes[0]
    # All at once (one np.cross per axis was most of the time of a long chain).
    parallel = np.all(np.linalg.norm(np.cross(np.array(axes), n), axis=1) < 1e-9)
    return bool(parallel and (not slides or np.all(np.abs(np.array(slides) @ n) < 1e-9)))


def grubler_kutzbach(
    model: KinematicModel, g: nx.MultiDiGraph, planar: bool
) -> tuple[int, int, int]:
    """``(M, Σf, L)`` on the robot's graph with all anchors as one ground."""
    robot = set(model.components)
    anchors = {v for v, data in g.nodes(data=True) if "anchor" in data}  # once, not per edge
    loops = _loops(g, robot, anchors)
    freedoms = sum(1 for p in model.variables if p.role != "measured" and ".meet" not in p.name)
    freedoms += _meeting_freedoms(g, robot, anchors)
    lam = 3 if planar else 6
    return freedoms - lam * loops, freedoms, loops


def _loops(g: nx.MultiDiGraph, robot: set[str], anchors: set[str]) -> int:
    """Independent loops of the robot's graph, every anchor merged into one ground."""
    u = nx.MultiGraph()
    u.add_nodes_from(robot)
    u.add_edges_from(
        ("ground" if a in anchors else a, b)
        for a, b in g.edges()
        if b in robot and (a in anchors or a in robot)
    )
    return u.number_of_edges() - u.number_of_nodes() + nx.number_connected_components(u)


def _meeting_freedoms(g: nx.MultiDiGraph, robot: set[str], anchors: set[str]) -> int:
    """The freedoms a meeting of several arrivals adds: its agreement's, or (generic) the
    joint's own, once per arrival after the first."""
    freedoms = 0
    for m in meetings(induced(g, robot | anchors)):
        per = AGREEMENT_FREEDOMS.get(m.agreement)
        if per is None:  # generic: the joint's own freedoms between the arrivals
            component = g.nodes[m.vertex]["component"]
            per = sum(1 for p in component.params if p.dynamic)
        freedoms += per * len(m.others)
    return freedoms


def analyse_mobility(
    model: KinematicModel,
    g: nx.MultiDiGraph,
    kin: Kinematics,
    core: KinematicCore,
    x: np.ndarray,
    counts: dict | None = None,
    jacobians: tuple | None = None,
) -> Mobility:
    """The mobility at ``x``.  ``counts`` memoises the Grübler–Kutzbach count, which depends on
    the graph alone (and whether the robot is planar), across calls at several configurations;
    ``jacobians`` are ``_jacobians``' at ``x`` when already evaluated (in a batch)."""
    E, G, A, column = _jacobians(kin, x[None, :])[0] if jacobians is None else jacobians
    n = kin.solvable.size
    N = _null(G, n) if G.shape[0] else None  # None: no closure, the identity
    locked = _null(np.vstack([G, A]), n)
    task = _task(E, N, locked)
    rows = [0, 1, 2] if task == "position" else [0, 1, 2, 3, 4, 5]
    Et = E[rows]
    planar = _planar(core, x)
    counts = {} if counts is None else counts
    if planar not in counts:
        counts[planar] = grubler_kutzbach(model, g, planar)
    gk, freedoms, loops = counts[planar]
    return Mobility(
        gk=gk,
        planar=planar,
        loops=loops,
        joint_freedoms=freedoms,
        instantaneous=n if N is None else N.shape[1],
        idle=_nullity(np.vstack([G, A, Et]), n),
        dof=_rank(_over(Et, N)),
        actuators=A.shape[0],
        independent_actuators=_rank(_over(A, N)),
        task=task,
        free_motions=_free_motions(Et, locked, rows),
        msv_idle=_msv_idle(kin, G, Et, column),
    )


def _jacobians(kin: Kinematics, X: np.ndarray) -> list[tuple]:
    """At each configuration of ``X`` ``(B, n)``, over the solvable variables: the end
    effector's Jacobian ``E``, the closures' ``G``, the motors' selection ``A`` (a tool's
    beyond the end effector moves nothing), and each variable's column.  The frames are
    evaluated for the whole batch at once (their loop over a long chain's motions is most of
    the cost, and a batch of two costs about what one does)."""
    S = kin.solvable
    n = S.size
    poses, jacs = kin.evaluate(X)
    closures = [c.residual(poses, jacs)[1] for c in kin.closures]
    motors = kin.actuated[kin.task_actuators]
    column = {int(i): k for k, i in enumerate(S)}  # variable -> its column (a list's index()
    # per variable was quadratic)
    act = np.array([column[int(i)] for i in motors], dtype=int)
    A = np.zeros((act.size, n))
    A[np.arange(act.size), act] = 1.0
    out = []
    for b in range(X.shape[0]):
        E = jacs[kin.ee][b][:, S]
        G = np.concatenate([J[b] for J in closures])[:, S] if closures else np.zeros((0, n))
        out.append((E, G, A, column))
    return out


def _task(E: np.ndarray, N: np.ndarray | None, locked: np.ndarray) -> str:
    """A positioning robot: its orientation never changes independently of the position, or
    only through joints that move nothing else (a free tip joint) when the motors are
    locked."""
    only_orientation_free = (
        locked.size > 0 and _rank(E[3:] @ locked) > 0 and _rank(E[:3] @ locked) == 0
    )
    same = _rank(_over(E[:3], N)) == _rank(_over(E, N))
    return "position" if (only_orientation_free or same) else "pose"


def _free_motions(Et: np.ndarray, locked: np.ndarray, rows: list[int]) -> list[str]:
    """The end effector's motions with every motor locked, described."""
    free = Et @ locked if locked.size else np.zeros((len(rows), 0))
    if _rank(free) == 0:
        return []
    u, s, _ = np.linalg.svd(free)
    out = []
    for k in range(int(np.sum(s > 1e-8))):
        full = np.zeros(6)
        full[rows] = u[:, k]
        out.append(_describe(full))
    return out


def _msv_idle(kin: Kinematics, G: np.ndarray, Et: np.ndarray, column: dict) -> int:
    """Idle motions of the passive parameters alone (actuators fixed), for the MSV measure."""
    P = np.array([column[int(i)] for i in kin.passive], dtype=int)
    if not P.size:
        return 0
    return _nullity(np.vstack([G[:, P], Et[:, P]]), P.size)


def generic_mobility(
    model: KinematicModel, g, kin: Kinematics, home: np.ndarray, core: KinematicCore
) -> Mobility:
    """Mobility at a generic configuration: home may sit on a singularity (a UR5 at zero
    has its wrist axes aligned), which would under-count freedoms; a few assembled
    configurations near it are measured too and the most mobile one is kept."""
    counts: dict = {}  # the Grübler–Kutzbach count, once

    def rank(m: Mobility) -> tuple:
        return (m.dof, m.independent_actuators, -len(m.free_motions))

    # Singular configurations are rare (measure zero): a large robot is measured at one
    # more, a small one at three (each measure is linear in the robot's size, but not cheap).
    count = 3 if kin.lo.size <= 100 else 1
    candidates = assembled_near(kin, home, count=count, spread=0.05, seed=1)
    candidates.append(home)  # last: among equals, a generic configuration wins
    jacobians = _jacobians(kin, np.array(candidates))
    results = [
        analyse_mobility(model, g, kin, core, x, counts, j) for x, j in zip(candidates, jacobians)
    ]
    return max(results, key=rank)


def check_mobility(program: Program, m: Mobility, options: dict) -> SourceError | None:
    """An error for a mechanism that cannot move, or whose motors leave it free to move (a
    warning instead, returned, with ``allow_underactuated``)."""
    if m.dof == 0:
        raise SourceError(
            "the mechanism cannot move: with these joints and closures it has no degree of"
            " freedom at its home configuration",
            program.end_effector_span,
        )
    if not m.underactuated:
        return None
    controlled = m.dof - len(m.free_motions)
    message = (
        f"the end effector has {m.dof} degree{'s' if m.dof != 1 else ''} of freedom but the"
        f" {m.actuators} actuator{'s' if m.actuators != 1 else ''} control only {controlled}"
        f" of them: with every motor locked it can still move ({'; '.join(m.free_motions)});"
        " mark more joints 'actuated'"
    )
    if options.get("allow_underactuated"):
        return SourceError(message, program.end_effector_span, severity="warning")
    raise SourceError(
        message,
        program.end_effector_span,
        notes=("pass --allow-underactuated to compile it anyway",),
    )
