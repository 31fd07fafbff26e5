"""The robot as a tree of rigid bodies, for the simulator formats (``mjcf.py``, ``urdf.py``).

Every component's primary path (the first chain written through it) is a branch of the
tree: its bodies are named as ``robot.frames()`` names its frames -- ``C`` (the input frame),
one body per joint motion (``C:<param>`` where that stage is named, else ``C:<k>``, the
frame after the component's first k ops) and ``C:out`` (the output frame).  A body's
``offset`` is its pose in its parent's frame when its joint is at zero; the joint turns (or
slides) the body about (along) ``axis`` at its origin, so a body's frame is exactly the
kinematic frame of the same name.

Where two paths meet (a closed loop), the other arrival is a body on its own branch, and
``Closure`` says what must agree: position, position and axis, or the whole pose.  A joint
variable used twice (a Parallelogram turns back by ``-pitch``, a Helical slides by
``lead/2π`` times its turn) gets a second joint, ``C.pitch~2``, coupled to the first at that
ratio.  A FlexBeam's sensed bend is not a joint (the beam is
rigid here, as unloaded).

The printed parts' masses come from their STL volumes (PLA, solid), spread as the meshes are
(inertia from the triangles, scaled to the model's metres); see ``body_inertia``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..diagnostics import SourceError
from ..model.build import op_matrix
from ..model.frames import stage_names
from ..runtime.frames import KinematicFrame

PLA_DENSITY = 1240.0  # kg/m^3, printed solid (the infill is not modelled)
MIN_MASS = 1e-3  # kg: a body with a joint but no printed part (simulators need some mass)
MIN_INERTIA = 1e-7  # kg m^2, the same body's (a 1 g point 1 cm off its axes)


@dataclass
class Joint:
    name: str
    kind: str  # "hinge" | "slide"
    axis: tuple[float, float, float]
    lo: float | None  # None: unlimited (a loop's closing hinge)
    hi: float | None
    home: float
    role: str  # "actuated" | "sensed" | "passive" | "closing"
    coupled_to: str | None = None  # this joint's value is ``ratio`` times that joint's
    ratio: float = 1.0


@dataclass
class Body:
    name: str
    parent: str | None  # None: the world
    offset: np.ndarray  # 4x4 in the parent's frame, joint at zero
    joint: Joint | None = None
    mass: float = 0.0
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))  # about com
    meshes: list[dict] = field(default_factory=list)  # {"stl", "mesh_to_frame"}
    boxes: list[dict] = field(default_factory=list)  # bought motors: {"item", "size", "pose"}


@dataclass
class Closure:
    kind: str  # "position" | "pose" (a position+axis closure gets a closing hinge first)
    name_a: str  # site names: the frames' names in the kinematic model
    name_b: str
    body_a: str  # bodies whose frames must agree (a site at each one's origin)
    body_b: str
    origin_a: np.ndarray  # the site's pose in its body (identity but in the world body)
    origin_b: np.ndarray


@dataclass
class BodyTree:
    bodies: list[Body]  # parents before children
    closures: list[Closure]
    end_effector: str  # the body whose frame is the end effector
    actuators: list[Joint]

    def joints(self) -> list[Joint]:
        return [b.joint for b in self.bodies if b.joint is not None]

    def children(self) -> dict[str | None, list[Body]]:
        out: dict[str | None, list[Body]] = {}
        for b in self.bodies:
            out.setdefault(b.parent, []).append(b)
        return out


def body_tree(analysis) -> BodyTree:
    """The analysis's robot as a :class:`BodyTree` at home (masses added by
    ``add_masses``)."""
    model, statics = analysis.model, analysis.statics
    variables = {p.name: p for p in model.variables}
    roles = {p.name: p.role for p in model.variables}  # once: stage_names per component
    home = {p.name: float(v) for p, v in zip(model.variables, analysis.home)}
    bodies: list[Body] = []
    actuators: dict[str, Joint] = {}

    def chain(v: str, parent: str | None, offset: np.ndarray, ops, prefix: str) -> str:
        """Bodies for component ``v``'s ops under ``parent``; returns the last one's name."""
        stages = {count: name for name, count in stage_names(model, v, roles)} if not prefix else {}
        names = (lambda k: stages.get(k, f"{prefix}{v}:{k}")) if not prefix else None
        first = prefix + v
        bodies.append(Body(first, parent, offset))
        last, pending, seen = first, np.eye(4), {}
        for k, op in enumerate(ops, start=1):
            p = variables.get(op.param) if op.param is not None else None
            if p is None or p.role == "measured":  # fixed: a static, or an unloaded bend
                value = op.value(statics.get(op.param, 0.0), statics) if op.param else op.const
                if op.param is not None and p is None and op.param not in statics:
                    raise SourceError(f"{v}: parameter {op.param} has no value")
                if value != 0.0:
                    pending = pending @ op_matrix(op, value)
                continue
            coeff = op.coefficient(statics)  # a static scale (a helix's lead) folded in
            seen[p.name] = seen.get(p.name, 0) + 1
            copy = seen[p.name] > 1
            # A second motion of one variable is a joint coupled to the first, at any ratio
            # (a Parallelogram's -1, a Helical's lead/2π); the first moves one for one.
            if not copy and abs(abs(coeff) - 1.0) > 1e-12:
                raise SourceError(
                    f"{v}: a joint moving by {coeff:g} times {p.name} has no equivalent in"
                    " a simulator's joints"
                )
            ratio = abs(coeff) if copy else 1.0
            if op.const:
                pending = pending @ op_matrix(op, op.const)
            axis = [0.0, 0.0, 0.0]
            axis[op.axis] = float(np.sign(coeff))
            joint = Joint(
                f"{p.name}~{seen[p.name]}" if copy else p.name,
                "hinge" if op.kind == "rot" else "slide",
                tuple(axis),
                p.lo * ratio if ratio != 1.0 else p.lo,
                p.hi * ratio if ratio != 1.0 else p.hi,
                home[p.name] * ratio,
                p.role,
                coupled_to=p.name if copy else None,
                ratio=ratio,
            )
            if p.role == "actuated" and not copy:
                actuators[p.name] = joint
            name = names(k) if names else f"{first}:{k}"
            if name == f"{v}:out":  # a joint last: the output body comes after it
                name = f"{v}:{k}"
            bodies.append(Body(name, last, pending, joint))
            last, pending = name, np.eye(4)
        out = f"{first}:out"
        if last != first and np.array_equal(pending, np.eye(4)):
            bodies[-1].name = out  # the last joint's body is the output frame
        else:
            bodies.append(Body(out, last, pending))
        return out

    out_body: dict[str, str] = {}
    placed = [v for v in model.components if v in model.inputs]
    for v in sorted(placed, key=lambda v: len(model.inputs[v].path)):  # parents first
        frame = model.inputs[v]
        if frame.path:
            parent, offset = out_body[frame.path[-1]], np.eye(4)
        else:
            parent, offset = None, np.asarray(frame.base, dtype=float)
        out_body[v] = chain(v, parent, offset, model.component_ops[v], "")

    closures = []
    kin_frames = {f["name"]: f for f in analysis.runtime["frames"]}
    n = len(model.variables)
    X = np.asarray(analysis.home, dtype=float)[None, :]

    def at_home(frame_name: str) -> np.ndarray:
        return KinematicFrame(kin_frames[frame_name], n).evaluate(X, jacobian=False)[0][0]

    for c in model.closures:
        ends = []
        for frame in (model.frames[c.a], model.frames[c.b]):
            if not frame.path:  # a fixed world pose (an anchor)
                ends.append((None, np.asarray(frame.base, dtype=float)))
            elif frame.path[-1] == c.vertex:  # the meeting joint again, with its own copies
                pred = frame.path[-2] if len(frame.path) > 1 else None
                parent = out_body[pred] if pred else None
                own = len(model.component_ops[c.vertex])
                base = np.eye(4) if pred else np.asarray(frame.base, dtype=float)
                last = chain(c.vertex, parent, base, frame.ops[-own:], f"{frame.name}/")
                ends.append((last, np.eye(4)))
            else:
                ends.append((out_body[frame.path[-1]], np.eye(4)))
        (body_a, origin_a), (body_b, origin_b) = ends
        name_a, name_b = model.frames[c.a].name, model.frames[c.b].name
        kind = c.kind
        if kind == "position+axis":
            # A hinge about the shared axis on the other arrival, then the whole pose welded:
            # six independent equations for the five the axis and position fix, and the
            # closing hinge's angle is known (two connects would repeat one equation).
            rel = np.linalg.inv(at_home(name_b)) @ at_home(name_a)
            i, j = (c.axis + 1) % 3, (c.axis + 2) % 3
            axis = [0.0, 0.0, 0.0]
            axis[c.axis] = 1.0
            closing = Joint(
                f"{name_b}~turn", "hinge", tuple(axis), None, None,
                float(math.atan2(rel[j, i], rel[i, i])), "closing",
            )  # fmt: skip
            bodies.append(Body(f"{name_b}~turn", body_b, origin_b, closing))
            body_b, origin_b, kind = f"{name_b}~turn", np.eye(4), "pose"
            name_b = f"{name_b}~turn"
        closures.append(Closure(kind, name_a, name_b, body_a, body_b, origin_a, origin_b))
    ee = model.end_effector_component
    return BodyTree(bodies, closures, out_body[ee], [actuators[a] for a in model.actuators])


# --------------------------------------------------------------------------- masses
_RECORD = np.dtype([("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attr", "<u2")])


def stl_corners(data: bytes) -> np.ndarray:
    """A binary STL's triangles as ``(m, 3, 3)`` float64."""
    (count,) = np.frombuffer(data[80:84], dtype="<u4")
    return np.frombuffer(data[84:], dtype=_RECORD, count=int(count))["vertices"].astype(float)


def add_masses(
    tree: BodyTree, parts: list[dict], files: dict, per_mm: float, bought: list[dict] = ()
) -> None:
    """Each part's mesh on the body of its frame, and its mass (printed volume × PLA) and
    inertia (the mesh's, in the body frame, metres) added to the body's; each bought motor a
    solid box of its mass there too."""
    by_name = {b.name: b for b in tree.bodies}
    for part in parts:
        body = by_name.get(part["frame"])
        if body is None:
            continue
        body.meshes.append(part)
        tris = stl_corners(files[part["stl"]])
        printed = abs(float(mass_properties(tris)[0]))
        mass = printed / per_mm**3 * 1e-9 * PLA_DENSITY  # STL units^3 -> m^3 printed
        M = np.asarray(part["mesh_to_frame"], dtype=float)
        placed = tris @ M[:3, :3].T + M[:3, 3]
        volume, com, inertia = mass_properties(placed)
        if not volume > 0:
            continue
        inertia = inertia * (mass / volume)
        _combine(body, mass, com, inertia)
    for box in bought:
        body = by_name.get(box["frame"])
        if body is None:
            continue
        body.boxes.append(box)
        R, (a, b, c) = np.asarray(box["pose"])[:3, :3], box["size"]
        own = box["mass"] / 12 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
        _combine(body, box["mass"], np.asarray(box["pose"])[:3, 3], R @ own @ R.T)
    for body in tree.bodies:
        if body.joint is not None and body.mass < MIN_MASS:
            _combine(body, MIN_MASS, np.zeros(3), np.eye(3) * MIN_INERTIA)


_INTEGRAL_DIVISORS = np.array([6, 24, 24, 24, 60, 60, 60, 120, 120, 120], dtype=np.float64)


def mass_properties(triangles: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Volume, centre of mass and inertia (about the centre, density 1) of a closed mesh's
    ``(n, 3, 3)`` triangles: the divergence-theorem integrals of Eberly's "Polyhedral Mass
    Properties", written as ``trimesh.triangles.mass_properties`` writes them (same operations
    in the same order, so the same floats) without importing trimesh (~0.7 s)."""
    if len(triangles) == 0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    sample = triangles[:: len(triangles) // 10 + 1].reshape((-1, 3))
    offset = (sample.min(axis=0) + sample.max(axis=0)) / 2.0  # against cancellation far out
    t = triangles - offset
    edges = t[:, 1:, :] - t[:, :2, :]
    crosses = np.cross(edges[:, 0], edges[:, 1])
    integrated = _integrals(t, crosses) / _INTEGRAL_DIVISORS
    volume = integrated[0]
    com = integrated[1:4] / volume
    return volume, com + offset, _inertia(integrated, volume, com)


def _integrals(t: np.ndarray, crosses: np.ndarray) -> np.ndarray:
    """The ten surface integrals (volume, first and second moments), summed over triangles."""
    f1 = t[:, 0, :] + t[:, 1, :] + t[:, 2, :]
    squares = t[:, 0, :] ** 2 + t[:, 1, :] ** 2
    f2 = squares + t[:, 0, :] * t[:, 1, :] + t[:, 2, :] * f1
    f3 = (t[:, 0, :] + t[:, 1, :]) * squares + t[:, 2, :] * f2
    g = [f2 + (t[:, k, :] + f1) * t[:, k, :] for k in range(3)]
    integral = np.zeros((10, len(f1)))
    integral[0] = crosses[:, 0] * f1[:, 0]
    integral[1:4] = (crosses * f2).T
    integral[4:7] = (crosses * f3).T
    for i in range(3):
        j = (i + 1) % 3
        integral[i + 7] = crosses[:, i] * (
            (t[:, 0, j] * g[0][:, i]) + (t[:, 1, j] * g[1][:, i]) + (t[:, 2, j] * g[2][:, i])
        )
    return integral.sum(axis=1)


def _inertia(integrated: np.ndarray, volume: float, c: np.ndarray) -> np.ndarray:
    """The inertia tensor about the centre of mass ``c`` from the integrals."""
    inertia = np.zeros((3, 3))
    inertia[0, 0] = integrated[5] + integrated[6] - (volume * (c[[1, 2]] ** 2).sum())
    inertia[1, 1] = integrated[4] + integrated[6] - (volume * (c[[0, 2]] ** 2).sum())
    inertia[2, 2] = integrated[4] + integrated[5] - (volume * (c[[0, 1]] ** 2).sum())
    inertia[0, 1] = -(integrated[7] - (volume * np.prod(c[[0, 1]])))
    inertia[1, 2] = -(integrated[8] - (volume * np.prod(c[[1, 2]])))
    inertia[0, 2] = -(integrated[9] - (volume * np.prod(c[[0, 2]])))
    inertia[2, 0] = inertia[0, 2]
    inertia[2, 1] = inertia[1, 2]
    inertia[1, 0] = inertia[0, 1]
    return inertia


def _combine(body: Body, mass: float, com: np.ndarray, inertia: np.ndarray) -> None:
    """Add a mass (its inertia about its own centre) to a body's (parallel axes)."""
    total = body.mass + mass
    c = (body.mass * body.com + mass * com) / total

    def shifted(inertia: np.ndarray, m: float, p: np.ndarray) -> np.ndarray:
        d = p - c
        return inertia + m * (np.dot(d, d) * np.eye(3) - np.outer(d, d))

    body.inertia = shifted(body.inertia, body.mass, body.com) + shifted(inertia, mass, com)
    body.mass, body.com = total, c


def quaternion(R: np.ndarray) -> np.ndarray:
    """``w x y z`` of a rotation matrix (Shepperd's method: divide by the largest of the
    four, so that a rotation near the identity gives exact zeros, not square roots of
    rounding noise)."""
    t = np.trace(R[:3, :3])
    if t >= max(R[0, 0], R[1, 1], R[2, 2]):
        s = 2.0 * math.sqrt(1.0 + t)
        q = [s / 4, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax([R[0, 0], R[1, 1], R[2, 2]]))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = [0.0] * 4
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = s / 4
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    q = np.array(q) / np.linalg.norm(q)
    return -q if q[0] < 0 else q


def split_scale(M: np.ndarray) -> tuple[float, np.ndarray]:
    """A uniformly scaled rigid transform as (scale, the rigid 4x4)."""
    s = float(np.cbrt(np.linalg.det(M[:3, :3])))
    rigid = np.array(M, dtype=float)
    rigid[:3, :3] /= s
    return s, rigid


def number(value: float, digits: int | None = None) -> str:
    """A float as short as it round-trips (-0 as 0), or to ``digits`` significant digits
    (masses, mesh scales: nothing kinematic)."""
    if value == 0:
        return "0"
    return repr(float(value)) if digits is None else f"{float(value):.{digits}g}"


def numbers(values, digits: int | None = None) -> str:
    return " ".join(number(float(v), digits) for v in np.ravel(values))
