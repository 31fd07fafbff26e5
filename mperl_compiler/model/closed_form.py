"""Recognise robots whose inverse kinematics has a closed form, on the kinematic core.

Two kinds of leg are recognised: *distance legs* (a slide between two multi-axis joints) and
*crank legs* (a motorised crank carrying a rod of fixed length to the platform; see
``crank_legs`` below).

A platform robot qualifies when the end effector and every closure are *distance legs*
(see ``runtime/legs.py``): the chain to the end effector, and every other leg meeting it at
the platform, read ``M0 · rotations · T(d,0,0) · Rz·Ry·Rx · Mk`` (or, for a planar leg,
``M0 · Rz · T(d,0,0) · Rz · Mk``), and the platform side of
each closure is the end-effector frame times a constant.  Nothing here knows robot names:
a Stewart platform, a cable robot, or any U-P-S / S-P-S hexapod of the user's fits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..runtime.se3 import ROT, TRANS
from .controller_model import KinematicCore, RuntimeFrame


def _rounded(M) -> np.ndarray:
    return np.round(np.asarray(M, dtype=float), 15)


# --------------------------------------------------------------------------- typed specs
@dataclass(frozen=True)
class DistanceLeg:
    """``M0 · base rotations · T(length) · end rotations``, the platform at ``·G``."""

    M0: np.ndarray
    G: np.ndarray
    base: tuple[int, ...]
    length: int
    end: tuple[int, ...]

    def to_dict(self) -> dict:
        return {
            "M0": self.M0.tolist(),
            "G": self.G.tolist(),
            "base": list(self.base),
            "length": self.length,
            "end": list(self.end),
        }


@dataclass(frozen=True)
class DistanceLegs:
    """The ``legs`` data of ``runtime/legs.py`` (``DistanceLegs``)."""

    legs: tuple[DistanceLeg, ...]
    actuated_rows: tuple[int, ...]

    def to_dict(self) -> dict:
        return {
            "legs": [leg.to_dict() for leg in self.legs],
            "actuated_rows": list(self.actuated_rows),
        }


@dataclass(frozen=True)
class PointLeg:
    M0: np.ndarray
    base: tuple[int, ...]
    length: int

    def to_dict(self) -> dict:
        return {"M0": self.M0.tolist(), "base": list(self.base), "length": self.length}


@dataclass(frozen=True)
class PointLegs:
    """The ``points`` data of ``runtime/legs.py`` (``PointLegs``)."""

    legs: tuple[PointLeg, ...]

    def to_dict(self) -> dict:
        return {"legs": [leg.to_dict() for leg in self.legs]}


@dataclass(frozen=True)
class CrankLeg:
    M0: np.ndarray
    axis: int
    crank: int
    c1: np.ndarray
    rod: float
    point: np.ndarray
    C1: np.ndarray
    rod_vector: np.ndarray
    Rk: np.ndarray
    G: np.ndarray
    # Whether this leg's whole frame is known from the platform pose (a pose closure, or
    # the end effector of a pose task), not only its rod's end.
    oriented: bool
    shape: dict | None

    def to_dict(self) -> dict:
        return {
            "M0": self.M0.tolist(),
            "axis": self.axis,
            "crank": self.crank,
            "c1": self.c1.tolist(),
            "rod": self.rod,
            "point": self.point.tolist(),
            "C1": self.C1.tolist(),
            "rod_vector": self.rod_vector.tolist(),
            "Rk": self.Rk.tolist(),
            "G": self.G.tolist(),
            "oriented": self.oriented,
            "shape": self.shape,
        }


@dataclass(frozen=True)
class CrankLegs:
    """The ``cranks`` data of ``runtime/legs.py`` (``CrankLegs``)."""

    legs: tuple[CrankLeg, ...]
    point_task: bool

    def to_dict(self) -> dict:
        return {"legs": [leg.to_dict() for leg in self.legs], "point_task": self.point_task}


# --------------------------------------------------------------------------- distance legs
def _slide_chain(frame: RuntimeFrame):
    """``(ops, consts, kinds, s)`` of a frame that is joint motions with nothing between
    them, one of them a slide along x (index ``s``), all with unit scale and no offset; None
    otherwise."""
    ops, consts = list(frame.ops), list(frame.consts)
    if not ops or any(not np.allclose(c, np.eye(4), atol=1e-12) for c in consts[1:-1]):
        return None
    kinds = [(op[0], op[1]) for op in ops]
    slides = [k for k, kind in enumerate(kinds) if kind == (TRANS, 0)]
    if len(slides) != 1 or any(op[3] != 1.0 or op[4] != 0.0 for op in ops):
        return None
    return ops, consts, kinds, slides[0]


def _leg(frame: RuntimeFrame) -> dict | None:
    chain = _slide_chain(frame)
    if chain is None:
        return None
    ops, consts, kinds, s = chain
    base, end = kinds[:s], kinds[s + 1 :]
    planar = base == [(ROT, 2)] and end == [(ROT, 2)]  # R-P-R: hinges about z at both ends
    zy, zyx = [(ROT, 2), (ROT, 1)], [(ROT, 2), (ROT, 1), (ROT, 0)]
    spatial = base in (zy, zyx) and end == zyx  # U-P-S, S-P-S
    ball_universal = base == zyx and end == zy  # S-P-U: the base's roll turns the universal
    if not (planar or spatial or ball_universal):
        return None
    return {
        "M0": consts[0],
        "Mk": consts[-1],
        "base": [int(op[2]) for op in ops[:s]],
        "length": int(ops[s][2]),
        "end": [int(op[2]) for op in ops[s + 1 :]],
        "ops": ops,
    }


def distance_legs(core: KinematicCore) -> DistanceLegs | None:
    """The ``legs`` data for ``runtime/legs.py``, or None if the robot does not qualify."""
    frames = core.frames
    ee_frame = frames[core.end_effector]
    ee = _leg(ee_frame)
    if ee is None:
        return None
    legs = [DistanceLeg(ee["M0"], np.linalg.inv(ee["Mk"]), ee["base"], ee["length"], ee["end"])]
    for closure in core.closures:
        leg = _platform_leg(frames, ee_frame, closure)
        if leg is None:
            return None
        legs.append(leg)
    used = [v for leg in legs for v in (*leg.base, leg.length, *leg.end)]
    lengths = [leg.length for leg in legs]
    if _reaches_back(core, lengths) or not _drives_exactly(core, used, lengths):
        return None
    actuated = [i for i, r in enumerate(core.roles) if r == "actuated"]
    return DistanceLegs(
        tuple(
            DistanceLeg(
                _rounded(leg.M0), _rounded(leg.G), tuple(leg.base), leg.length, tuple(leg.end)
            )
            for leg in legs
        ),
        tuple(lengths.index(i) for i in actuated),
    )


def _platform_leg(frames, ee_frame: RuntimeFrame, closure) -> DistanceLeg | None:
    """The distance leg closing on the platform at ``closure`` (frame a = EE · C), or None."""
    if closure.kind != "pose":
        return None
    other = _leg(frames[closure.b])
    C = _platform_offset(ee_frame, frames[closure.a], pose=True)
    if other is None or C is None:
        return None
    G = C @ np.linalg.inv(other["Mk"])
    return DistanceLeg(other["M0"], G, other["base"], other["length"], other["end"])


# --------------------------------------------------------------------------- point legs
# A *point leg* is a slide from a base point that turns about it (Z-Y or Z-Y-X rotations)
# to a point where every leg ends, whatever turns there after the slide (the cable's own
# end joint, a shared spherical joint): ``M0 · rotations · T(d,0,0) · rotations · Mk`` with
# ``Mk`` a pure rotation.  The end effector is that point (a cable cam, a tripod of slides
# meeting in a ball joint), so its position is all the task can ask for, the lengths are the
# distances from the base points, and the turns at the point are left as they are.


def _point_leg(frame: RuntimeFrame) -> dict | None:
    chain = _slide_chain(frame)
    if chain is None:
        return None
    ops, consts, kinds, s = chain
    if np.any(np.abs(consts[-1][:3, 3]) > 1e-12):
        return None  # the point is not where the slide ends
    if kinds[:s] not in ([(ROT, 2), (ROT, 1)], [(ROT, 2), (ROT, 1), (ROT, 0)]):
        return None
    if any(kind[0] != ROT for kind in kinds[s + 1 :]):
        return None
    return {"M0": consts[0], "base": [int(op[2]) for op in ops[:s]], "length": int(ops[s][2])}


def point_legs(core: KinematicCore) -> PointLegs | None:
    """The ``points`` data for ``runtime/legs.py`` (``PointLegs``), or None if the robot
    is not a point held by point legs (every closure ties two of their ends together, all
    of them one point with the end effector's, and the slides are exactly the actuators)."""
    ee = _point_leg(core.frames[core.end_effector])
    legs = None if ee is None else _one_point(core, ee)
    if legs is None or _reaches_back(core, list(legs)):
        return None
    used = [v for leg in legs.values() for v in (*leg["base"], leg["length"])]
    if not _drives_exactly(core, used, list(legs)):
        return None
    return PointLegs(
        tuple(
            PointLeg(_rounded(leg["M0"]), tuple(leg["base"]), k) for k, leg in sorted(legs.items())
        )
    )


def _one_point(core: KinematicCore, ee: dict) -> dict[int, dict] | None:
    """The point legs by their slide, where every closure ties two of their ends together
    and all of them end in one point; None otherwise."""
    legs = {ee["length"]: ee}
    joined = {ee["length"]: ee["length"]}  # each leg's group: all must end in one point

    def group(k: int) -> int:
        while joined[k] != k:
            k = joined[k]
        return k

    for closure in core.closures:
        ends = [_point_leg(core.frames[closure.a]), _point_leg(core.frames[closure.b])]
        if closure.kind != "position" or None in ends:
            return None
        for leg in ends:
            known = legs.setdefault(leg["length"], leg)
            if known["base"] != leg["base"] or not np.allclose(known["M0"], leg["M0"]):
                return None  # one slide reached along two different paths
            joined.setdefault(leg["length"], leg["length"])
        joined[group(ends[0]["length"])] = group(ends[1]["length"])
    return legs if len({group(k) for k in legs}) == 1 else None


def _reaches_back(core: KinematicCore, slides: list[int]) -> bool:
    """A slide reaching backwards: its length is not the distance."""
    return any(core.variables[k].lo < 0 for k in slides)


def _drives_exactly(core: KinematicCore, used: list[int], drivers: list[int]) -> bool:
    """Every leg its own variables, and ``drivers`` (the slides, the cranks) exactly the
    actuators."""
    actuated = sorted(i for i, r in enumerate(core.roles) if r == "actuated")
    return len(used) == len(set(used)) and actuated == sorted(drivers)


# --------------------------------------------------------------------------- crank legs
# A crank leg reads ``M0 · R(θ) · C1 · [passive rotations, one constant with a translation t
# (the rod), passive rotations] · Ck``: the motor turns the crank, whose end (the elbow,
# ``M0·R(θ)·c1``) carries a rod of length |t|; the rotations around the rod only turn it,
# so the point ``q`` of the leg's last frame (``Ck⁻¹·0``) is always |t| from the elbow.  With
# the platform point known, the crank angle is a circle–sphere intersection (a delta robot's
# upper arm, a five-bar's shoulder).  The platform must keep its orientation (a delta) or
# meet the legs in a point (a five-bar): the runtime checks the rest by solving it.


def _translated(C: np.ndarray) -> bool:
    return bool(np.linalg.norm(C[:3, 3]) > 1e-12)


def _crank(frame: RuntimeFrame, roles: list[str]) -> dict | None:
    ops, consts = list(frame.ops), list(frame.consts)
    if len(ops) < 2 or any(op[0] != ROT for op in ops):
        return None
    first = ops[0]
    if roles[first[2]] != "actuated" or first[3] != 1.0 or first[4] != 0.0:
        return None
    if any(roles[op[2]] not in ("passive", "sensed") for op in ops[1:]):
        return None
    c1 = consts[1][:3, 3]
    axis = np.eye(3)[first[1]]
    if np.linalg.norm(c1 - axis * (axis @ c1)) < 1e-9:
        return None  # the elbow sits on the motor axis: the motor does not move it
    rods = [k for k in range(2, len(consts) - 1) if _translated(consts[k])]
    if len(rods) > 1:
        return None
    if rods:
        rod, q = consts[rods[0]], np.linalg.inv(consts[-1])[:3, 3]
    else:  # the rod is the last constant: its end is the frame's origin
        rod, q = consts[-1], np.zeros(3)
    length = float(np.linalg.norm(rod[:3, 3]))
    if length < 1e-9:
        return None
    return {
        "shape": _joint_shape(ops, consts),
        "M0": consts[0],
        "Mk": consts[-1],
        "C1": consts[1],
        "rod_vector": rod[:3, 3],
        "axis": int(first[1]),
        "crank": int(first[2]),
        "c1": c1,
        "rod": length,
        "q": q,
        "passive": list(dict.fromkeys(int(op[2]) for op in ops[1:])),
        "ops": ops,
    }


def _platform_offset(ee: RuntimeFrame, a: RuntimeFrame, pose: bool) -> np.ndarray | None:
    """``C`` with frame ``a = EE · C`` (a pose closure), or, where only positions must meet,
    with ``a``'s origin at ``EE · C · 0`` -- one frame a prefix of the other, the rest turning
    about the common origin (a five-bar's tip joint).  None if ``a`` is not on the platform."""
    ops_e, ops_a = ee.ops, a.ops
    ce, ca = list(ee.consts), list(a.consts)
    if ops_a == ops_e:
        if all(np.allclose(x, y, atol=1e-12) for x, y in zip(ca[:-1], ce[:-1])):
            return np.linalg.inv(ce[-1]) @ ca[-1]
        return None
    if pose:
        return None
    short, long_ = (ca, ce) if len(ops_a) < len(ops_e) else (ce, ca)
    n = min(len(ops_a), len(ops_e))
    if ops_a[:n] != ops_e[:n] or any(
        not np.allclose(x, y, atol=1e-12) for x, y in zip(short[:-1], long_[:n])
    ):
        return None
    if not np.allclose(short[-1][:3, 3], long_[n][:3, 3], atol=1e-12):
        return None
    if any(_translated(c) for c in long_[n + 1 :]):
        return None
    return np.eye(4)


def _joint_shape(ops: list, consts: list[np.ndarray]) -> dict | None:
    """The passive joints between the elbow and the rod's end, where they have a closed form:

    * ``parallelogram``: an elbow hinge, then a rod that translates without turning
      (``R_b(e) · Rz(y)·Ry(p)·T(rod)·Ry(-p)·Rz(-y)``: a delta's forearm);
    * ``hinge``: an elbow hinge, the rod, and at most one more hinge (a five-bar's arm).

    None for anything else (the block solver then finds those angles)."""
    inner = consts[2:-1]
    if any(not np.allclose(c[:3, :3], np.eye(3), atol=1e-12) for c in inner):
        return None
    elbow = {"var": int(ops[1][2]), "axis": int(ops[1][1])}
    if ops[1][3] != 1.0 or ops[1][4] != 0.0:
        return None
    rest = [(int(op[1]), int(op[2]), float(op[3]), float(op[4])) for op in ops[2:]]
    moved = [k for k, c in enumerate(inner) if _translated(c)]  # index into ops[1:]
    rod_after = moved[0] if moved else len(ops) - 2  # the rod follows ops[1 + rod_after]
    if len(rest) == 4 and rod_after == 2:
        return _parallelogram(elbow, rest)
    if rod_after == 0 and len(rest) <= 1:
        return _hinge(elbow, rest)
    return None


def _parallelogram(elbow: dict, rest: list[tuple]) -> dict | None:
    """``Rz(y)·Ry(p)·T(rod)·Ry(-p)·Rz(-y)`` after the elbow hinge, or None."""
    (za, y, c1, o1), (ya, p, c2, o2), (yb, p2, c3, o3), (zb, y2, c4, o4) = rest
    if (
        (za, ya, yb, zb) == (2, 1, 1, 2)
        and (y2, p2) == (y, p)
        and (c1, c2, c3, c4) == (1.0, 1.0, -1.0, -1.0)
        and not any((o1, o2, o3, o4))
        and len({elbow["var"], y, p}) == 3
    ):
        return {"kind": "parallelogram", "elbow": elbow, "yaw": y, "pitch": p}
    return None


def _hinge(elbow: dict, rest: list[tuple]) -> dict | None:
    """The rod then at most one more hinge (unit scale, no offset, not the elbow's), or None."""
    if not all(c == 1.0 and o == 0.0 for _, _, c, o in rest):
        return None
    end = {"var": rest[0][1], "axis": rest[0][0]} if rest else None
    if end is not None and end["var"] == elbow["var"]:
        return None
    return {"kind": "hinge", "elbow": elbow, "end": end}


def crank_legs(core: KinematicCore) -> CrankLegs | None:
    """The ``cranks`` data for ``runtime/legs.py``, or None if the robot does not qualify:
    the end effector's chain and every leg closing on it are crank legs, the closures'
    platform side is the end-effector frame times a constant, and the cranks are exactly the
    actuators."""
    frames, roles = core.frames, core.roles
    if not core.closures:
        return None  # a serial arm: its passive joints are not driven by anything
    ee_frame = frames[core.end_effector]
    ee = _crank(ee_frame, roles)
    if ee is None:
        return None
    # The end effector's own rod ends at its frame origin: a point target is enough.
    point_task = bool(np.linalg.norm(ee["q"]) < 1e-12)
    legs = [dict(ee, G=np.eye(4), oriented=not point_task)]
    for closure in core.closures:
        leg = _closing_crank(frames, ee_frame, closure, roles)
        if leg is None:
            return None
        legs.append(leg)
    used = [v for leg in legs for v in (leg["crank"], *leg["passive"])]
    if not _drives_exactly(core, used, [leg["crank"] for leg in legs]):
        return None
    return CrankLegs(tuple(_crank_spec(leg) for leg in legs), point_task)


def _closing_crank(frames, ee_frame: RuntimeFrame, closure, roles: list[str]) -> dict | None:
    """The crank leg closing on the platform at ``closure``, with its platform offset."""
    other = _crank(frames[closure.b], roles)
    if other is None:
        return None
    C = _platform_offset(ee_frame, frames[closure.a], closure.kind == "pose")
    if C is None:
        return None
    if closure.kind != "pose" and np.linalg.norm(other["q"]) > 1e-12:
        return None  # only a position is shared: the rod must end at the frame origin
    return dict(other, G=C, oriented=closure.kind == "pose")


def _crank_spec(leg: dict) -> CrankLeg:
    G = leg["G"]
    return CrankLeg(
        M0=_rounded(leg["M0"]),
        axis=leg["axis"],
        crank=leg["crank"],
        c1=_rounded(leg["c1"]),
        rod=leg["rod"],
        point=_rounded(G[:3, :3] @ leg["q"] + G[:3, 3]),
        C1=_rounded(leg["C1"]),
        rod_vector=_rounded(leg["rod_vector"]),
        Rk=_rounded(leg["Mk"][:3, :3]),
        G=_rounded(G),
        oriented=leg["oriented"],
        shape=leg["shape"],
    )


# --------------------------------------------------------------------------- rod legs
# A *rod leg* reads ``M0 · J(a) · C1 · [near rotations] · T(rod) · [far rotations] · Ck``: the
# motor's joint ``J`` (a crank turning about an axis, or a carriage sliding along one) carries
# the elbow ``M0·J(a)·c1``; passive rotations there turn a rod of fixed length, whose far end
# reaches the platform point.  The near rotations say what the rod's end can do:
#
# * ``sphere``: a universal or ball joint (Z-Y, Z-Y-X): anywhere ``rod`` from the elbow;
# * ``hinge``: one hinge whose axis stays put in the world (a slide's carriage, or parallel
#   to the crank): also in the plane through the elbow square to it;
# * ``parallelogram``: ``Rz(y)·Ry(p)·T(rod)·Ry(-p)·Rz(-y)``: a sphere, and the platform
#   keeps its orientation (a linear delta).
#
# The far rotations must let the platform turn as the rods' ends dictate: a ball joint, a
# hinge parallel to a planar leg's near hinge (a 3-RRR), or nothing behind a parallelogram.
# ``RodLegs`` (runtime/legs/rod.py) solves each motor value in closed form (a circle or a
# line met by a sphere) and the platform pose by Newton on the distance and plane equations.


@dataclass(frozen=True)
class RodLeg:
    M0: np.ndarray
    kind: str  # "turn" (a crank) or "slide" (a carriage)
    axis: int
    var: int
    c1: np.ndarray
    rod: float
    point: np.ndarray  # the rod's platform end, platform coordinates
    normal: np.ndarray | None  # a hinge leg's plane normal, world
    planar: bool  # the far joint is a hinge about the same axis (a planar leg)
    locked: bool  # a parallelogram: the platform keeps its orientation

    def to_dict(self) -> dict:
        return {
            "M0": self.M0.tolist(),
            "kind": self.kind,
            "axis": self.axis,
            "var": self.var,
            "c1": self.c1.tolist(),
            "rod": self.rod,
            "point": self.point.tolist(),
            "normal": None if self.normal is None else self.normal.tolist(),
            "planar": self.planar,
            "locked": self.locked,
        }


@dataclass(frozen=True)
class RodLegs:
    """The ``rods`` data of ``runtime/legs/rod.py`` (``RodLegs``)."""

    legs: tuple[RodLeg, ...]
    point_task: bool
    locked: np.ndarray | None  # the platform's fixed rotation (world), where it keeps one

    def to_dict(self) -> dict:
        locked = None if self.locked is None else self.locked.tolist()
        return {
            "legs": [leg.to_dict() for leg in self.legs],
            "point_task": self.point_task,
            "locked": locked,
        }


def _pure(C: np.ndarray) -> bool:
    return bool(np.allclose(C[:3, :3], np.eye(3), atol=1e-12))


def _driven(ops, roles: list[str]) -> str | None:
    """``turn`` or ``slide``: the leg's first motion, the motor's (unit scale, no offset)."""
    first = ops[0]
    if roles[first[2]] != "actuated" or first[3] != 1.0 or first[4] != 0.0:
        return None
    if any(op[0] != ROT or roles[op[2]] not in ("passive", "sensed") for op in ops[1:]):
        return None
    return "turn" if first[0] == ROT else "slide" if first[0] == TRANS else None


_BALL = [(2, 1.0, 0.0), (1, 1.0, 0.0), (0, 1.0, 0.0)]  # Z-Y-X, unit scale, no offset


def _rod_shape(near: list, far: list) -> str | None:
    """The rod's near joint (``sphere``, ``hinge``, ``parallelogram``) from the near and far
    motions ``(type, axis, var, scale, offset)``, where the far ones let the platform turn
    as the rod's end dictates (``planar``: a hinge about the near hinge's axis); None."""
    kinds = [(op[1], op[3], op[4]) for op in near]
    far_kinds = [(op[1], op[3], op[4]) for op in far]
    if _parallelogram_rod(near, far):
        return "parallelogram"
    if kinds in (_BALL[:2], _BALL) and far_kinds == _BALL:
        return "sphere"
    if len(kinds) != 1 or kinds[0][1:] != (1.0, 0.0):
        return None
    if far_kinds == _BALL:
        return "hinge"
    return "planar" if far_kinds == [(kinds[0][0], 1.0, 0.0)] else None


def _parallelogram_rod(near: list, far: list) -> bool:
    """``Rz(y)·Ry(p)·T(rod)·Ry(-p)·Rz(-y)`` and nothing after it."""
    kinds = [(op[1], op[3], op[4]) for op in near]
    far_kinds = [(op[1], op[3], op[4]) for op in far]
    return (
        kinds == _BALL[:2]
        and far_kinds == [(1, -1.0, 0.0), (2, -1.0, 0.0)]
        and [op[2] for op in far] == [near[1][2], near[0][2]]
    )


def _rod_split(ops, consts, roles: list[str]):
    """``(kind, r, shape)`` of a rod leg's frame (the rod the constant between ``ops[r-1]``
    and ``ops[r]``, no other constant inside turning or moving), or None."""
    kind = _driven(ops, roles) if len(ops) >= 3 else None
    rods = [k for k in range(2, len(consts) - 1) if _translated(consts[k])]
    if kind is None or len(rods) != 1 or not all(_pure(c) for c in consts[2:-1]):
        return None
    shape = _rod_shape(ops[1 : rods[0]], ops[rods[0] :])
    return None if shape is None else (kind, rods[0], shape)


def _hinge_normal(kind: str, ops, consts) -> np.ndarray | None:
    """A hinge leg's plane normal (world), where the plane stays put as the motor moves (the
    hinge square to the slide, or along the crank's axis); None where it does not."""
    a = np.eye(3)[int(ops[0][1])]
    local = consts[1][:3, :3] @ np.eye(3)[int(ops[1][1])]  # the hinge axis, motor's frame
    if abs(abs(local @ a) - (1.0 if kind == "turn" else 0.0)) > 1e-12:
        return None
    return consts[0][:3, :3] @ local


def _rod_leg(frame: RuntimeFrame, roles: list[str]) -> dict | None:
    """A rod leg's data from its frame (``RodLeg`` fields, ``Mk`` and its variables), or None."""
    ops, consts = list(frame.ops), list(frame.consts)
    split = _rod_split(ops, consts, roles)
    if split is None:
        return None
    kind, r, shape = split
    axis, c1 = int(ops[0][1]), consts[1][:3, 3]
    a = np.eye(3)[axis]
    if kind == "turn" and np.linalg.norm(c1 - a * (a @ c1)) < 1e-9:
        return None  # the elbow on the motor axis: the motor does not move it
    normal = _hinge_normal(kind, ops, consts) if shape in ("hinge", "planar") else None
    if shape in ("hinge", "planar") and normal is None:
        return None  # the hinge's plane would turn with the crank or move along the slide
    return {
        "M0": consts[0],
        "Mk": consts[-1],
        "kind": kind,
        "axis": axis,
        "var": int(ops[0][2]),
        "c1": c1,
        "rod": float(np.linalg.norm(consts[r][:3, 3])),
        "q": np.linalg.inv(consts[-1])[:3, 3],
        "normal": normal,
        "shape": shape,
        "passive": list(dict.fromkeys(int(op[2]) for op in ops[1:])),
        "rotation": consts[0][:3, :3] @ consts[1][:3, :3] @ consts[-1][:3, :3],
    }


def rod_legs(core: KinematicCore) -> RodLegs | None:
    """The ``rods`` data for ``runtime/legs/rod.py``, or None if the robot does not qualify:
    the end effector's chain and every leg closing on it by a pose closure are rod legs, the
    motors exactly their first joints, and their equations fix the platform (six of them, or
    the position's three where a parallelogram keeps the orientation)."""
    legs = _rod_chains(core)
    if legs is None:
        return None
    used = [v for leg in legs for v in (leg["var"], *leg["passive"])]
    if not _drives_exactly(core, used, [leg["var"] for leg in legs]) or not _rods_fix(legs):
        return None
    locked = legs[0]["shape"] == "parallelogram"
    return RodLegs(
        tuple(_rod_spec(leg) for leg in legs),
        point_task=bool(np.linalg.norm(legs[0]["q"]) < 1e-12),
        locked=_rounded(legs[0]["rotation"]) if locked else None,
    )


def _rod_chains(core: KinematicCore) -> list[dict] | None:
    """The end effector's rod leg and those closing on the platform, or None."""
    frames, roles = core.frames, core.roles
    ee_frame = frames[core.end_effector]
    ee = _rod_leg(ee_frame, roles) if core.closures else None
    if ee is None:
        return None
    legs = [dict(ee, G=np.eye(4))]
    for closure in core.closures:
        other = _rod_leg(frames[closure.b], roles)
        C = _platform_offset(ee_frame, frames[closure.a], True)
        if closure.kind != "pose" or other is None or C is None:
            return None
        legs.append(dict(other, G=C))
    return legs


def _rods_fix(legs: list[dict]) -> bool:
    """Whether the legs' equations fix the platform: parallelograms all (on carriages: a
    crank would turn the parallelogram's frame with it) and three of them, or six distance
    and plane equations (planar legs all in one plane)."""
    shapes = [leg["shape"] for leg in legs]
    if "parallelogram" in shapes:
        return len(legs) >= 3 and all(
            s == "parallelogram" and leg["kind"] == "slide" for s, leg in zip(shapes, legs)
        )
    if "planar" in shapes and (any(s != "planar" for s in shapes) or not _one_plane(legs)):
        return False
    return len(legs) + sum(s in ("hinge", "planar") for s in shapes) >= 6


def _one_plane(legs: list[dict]) -> bool:
    """Planar legs: every leg's hinge normal along one line."""
    n = legs[0]["normal"]
    return all(np.linalg.norm(np.cross(leg["normal"], n)) < 1e-12 for leg in legs)


def _rod_spec(leg: dict) -> RodLeg:
    G = leg["G"]
    normal = leg["normal"]
    return RodLeg(
        M0=_rounded(leg["M0"]),
        kind=leg["kind"],
        axis=leg["axis"],
        var=leg["var"],
        c1=_rounded(leg["c1"]),
        rod=leg["rod"],
        point=_rounded(G[:3, :3] @ leg["q"] + G[:3, 3]),
        normal=None if normal is None else _rounded(normal),
        planar=leg["shape"] == "planar",
        locked=leg["shape"] == "parallelogram",
    )


# --------------------------------------------------------------------------- carriage legs
# A *carriage* robot's end effector rides a chain of passive joints of its own (a planar
# cable robot's plate on an x-y table with a turntable, a gantry), and every closure is a
# distance leg (a cable, a strut) on it: ``M0 · T(slides along distinct axes) · R(one
# turn) · Mk``.  The task pose fixes the carriage's joints by reading them off
# ``M0⁻¹·T·Mk⁻¹`` (checked against their limits), the legs' lengths are the distances from
# their anchors to their attachment points, and the forward kinematics is Newton on the
# carriage's few joints (``runtime/legs/carriage.py``).


@dataclass(frozen=True)
class Carriage:
    """``M0 · T(Σ t_j·e_axis_j) · R_axis(θ) · Mk``: the slides (axis, variable), the turn."""

    M0: np.ndarray
    Mk: np.ndarray
    slides: tuple[tuple[int, int], ...]
    turn: tuple[int, int] | None

    def to_dict(self) -> dict:
        return {
            "M0": self.M0.tolist(),
            "Mk": self.Mk.tolist(),
            "slides": [list(s) for s in self.slides],
            "turn": None if self.turn is None else list(self.turn),
        }


@dataclass(frozen=True)
class CarriageLegs:
    """The ``carriage`` data of ``runtime/legs/carriage.py``: the distance legs of the
    closures (``DistanceLegs``' data) and the carriage."""

    legs: DistanceLegs
    carriage: Carriage

    def to_dict(self) -> dict:
        return {**self.legs.to_dict(), "carriage": self.carriage.to_dict()}


def _carriage(frame: RuntimeFrame, roles: list[str]) -> Carriage | None:
    """The carriage of an end-effector frame of passive slides along distinct axes, then at
    most one turn, nothing between the motions; None otherwise."""
    ops, consts = list(frame.ops), list(frame.consts)
    if not _plain_passive(ops, consts, roles):
        return None
    slides, turn = ops, None
    if ops[-1][0] == ROT:  # (a slide after the turn would move along a turning axis)
        slides, turn = ops[:-1], (int(ops[-1][1]), int(ops[-1][2]))
    if any(op[0] != TRANS for op in slides) or len({op[1] for op in slides}) != len(slides):
        return None
    return Carriage(
        _rounded(consts[0]),
        _rounded(consts[-1]),
        tuple((int(op[1]), int(op[2])) for op in slides),
        turn,
    )


def _plain_passive(ops: list, consts: list[np.ndarray], roles: list[str]) -> bool:
    """Whether the motions ``ops`` are passive, of unit scale and no offset, with nothing
    between them."""
    if not ops or any(not np.allclose(c, np.eye(4), atol=1e-12) for c in consts[1:-1]):
        return False
    return not any(op[3] != 1.0 or op[4] != 0.0 or roles[op[2]] == "actuated" for op in ops)


def carriage_legs(core: KinematicCore) -> CarriageLegs | None:
    """The ``carriage`` data for ``runtime/legs/carriage.py``, or None if the end effector
    is not a carriage held by distance legs whose slides are exactly the actuators."""
    frames = core.frames
    ee_frame = frames[core.end_effector]
    carriage = _carriage(ee_frame, list(core.roles))
    if carriage is None or not core.closures:
        return None
    legs = [_platform_leg(frames, ee_frame, closure) for closure in core.closures]
    if None in legs:
        return None
    used = _variables(legs, carriage)
    lengths = [leg.length for leg in legs]
    if _reaches_back(core, lengths) or not _drives_exactly(core, used, lengths):
        return None
    return CarriageLegs(_distance_spec(core, legs), carriage)


def _variables(legs: list[DistanceLeg], carriage: Carriage) -> list[int]:
    """Every variable of the legs, then the carriage's: its slides', then its turn's."""
    used = [v for leg in legs for v in (*leg.base, leg.length, *leg.end)]
    return used + [v for _, v in carriage.slides] + ([carriage.turn[1]] if carriage.turn else [])


def _distance_spec(core: KinematicCore, legs: list[DistanceLeg]) -> DistanceLegs:
    """The ``DistanceLegs`` data of ``legs``, rounded, with the actuators' rows."""
    lengths = [leg.length for leg in legs]
    actuated = [i for i, r in enumerate(core.roles) if r == "actuated"]
    return DistanceLegs(
        tuple(
            DistanceLeg(
                _rounded(leg.M0), _rounded(leg.G), tuple(leg.base), leg.length, tuple(leg.end)
            )
            for leg in legs
        ),
        tuple(lengths.index(i) for i in actuated),
    )
