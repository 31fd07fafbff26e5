"""Links that meet at a hinge, stacked in layers along its axis.

The printed bodies of a robot fall into *rigid groups*: components joined without a
hinge between them (a beam, the housing of the hinge at its far end, a slide bolted to
it).  At every hinge (a kind whose ``stacking`` is ``"hinge"``: ``Revolute``) the groups meeting there (the one before it, the ones after it)
would share the joint plane, so each group is moved along the hinge axis, as a whole, to a
layer of its own: the groups are taken in source order and each is lifted just above
every group already placed at any hinge it shares, with the printing clearance between
(its own thickness along the axis, whatever that is: a 10 mm beam, a 40 mm FlexBeam).

Moving a body along the axis of every hinge it turns about changes no joint axis and no
distance between axes, so the kinematics stay as they are; only where all of a group's
hinges are parallel can it move so (planar linkages, SCARAs, five-bars).  A group whose
hinges are not all parallel stays where it is.  The pin through a stack is as long as the
stack.  A hinge's housing (a motor, an encoder, a bearing block) hangs below the layers of
its own group at that hinge, so nothing turning about it sweeps through it.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ...kinds import kind_of
from .base import Body, Part, PartSpec, as_matrix
from .shapes import ANGLE_AXES

_AXES = {"x": 0, "y": 1, "z": 2}


def stacking(spec: PartSpec) -> str:
    """How ``spec``'s kind takes part in the layers (``ComponentKind.stacking``): hinge,
    slide, rigid or free (an unregistered kind)."""
    kind = kind_of(spec.kind)
    return "free" if kind is None else kind.stacking


def hinge_axis(spec: PartSpec) -> np.ndarray:
    """A hinge's axis in the world at home."""
    return _direction(spec, ANGLE_AXES.get(spec.axis or "yaw", "z"))


def _direction(spec: PartSpec, named: str) -> np.ndarray:
    """A joint's axis in the world at home: its ``axis_vector`` where it has one, else the
    input frame's axis ``named``."""
    frame = as_matrix(spec.world_in)[:3, :3]
    if spec.axis_vector is not None:
        return frame @ np.asarray(spec.axis_vector, dtype=float)
    return frame[:, _AXES[named]].copy()


def _groups(specs: list[PartSpec]) -> dict[str, str]:
    """Component -> its rigid group's first member: components joined by anything but a
    hinge (a hinge belongs with the component before it, where its housing is fixed)."""
    parent = {s.name: s.name for s in specs}

    def find(a: str) -> str:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    hinge = {s.name: stacking(s) == "hinge" for s in specs}
    for s in specs:
        for k, before in enumerate(s.before):
            if before not in parent:
                continue
            if hinge[before]:
                continue  # what comes after a hinge turns about it: a group of its own
            if hinge[s.name] and k > 0:
                continue  # a hinge shared by several chains is fixed to the first one only
            a, b = find(before), find(s.name)
            if a != b:
                parent[max(a, b, key=list(parent).index)] = min(a, b, key=list(parent).index)
    return {name: find(name) for name in parent}


def _extent(bodies, axis: np.ndarray, origin: np.ndarray) -> tuple[float, float]:
    """Lowest and highest point along ``axis`` from ``origin`` (mm) of placed bodies, given
    as (body, world pose of its component's input frame in mm, shift in mm)."""
    lo, hi = np.inf, -np.inf
    for body, world, shift in bodies:
        pts = (world @ body.placement @ _corners(body)).T[:, :3] + shift
        along = (pts - origin) @ axis
        lo, hi = min(lo, float(along.min())), max(hi, float(along.max()))
    return lo, hi


def _corners(body: Body) -> np.ndarray:
    """The 8 corners (4 x 8, homogeneous) of a body's bounding box."""
    x0, y0, z0, x1, y1, z1 = body.solid.bounding_box()
    return np.array([[x, y, z, 1.0] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)]).T


def stack(specs: list[PartSpec], built: dict[str, Part | None], mm: float, clearance: float):
    """Offsets (mm, world, at home) of every component's bodies: each hinge housing lowered
    below the rest of its group, then each rigid group's layer along its hinges' axis."""
    group = _groups(specs)
    by_name = {s.name: s for s in specs}
    hinges = [s for s in specs if stacking(s) == "hinge"]
    world_mm = {}
    for s in specs:
        w = as_matrix(s.world_in).copy()
        w[:3, 3] *= mm
        world_mm[s.name] = w
    members: dict[str, list[str]] = {}
    for name, g in group.items():
        members.setdefault(g, []).append(name)
    shift = {name: np.zeros(3) for name in group}

    def placed_bodies(names, housings: bool = True):
        out = []
        for n in names:
            part = built.get(n)
            if part is None or (not housings and stacking(by_name[n]) == "hinge"):
                continue
            out += [(b, world_mm[n], shift[n]) for b in part.bodies]
        return out

    axis_of = {h.name: hinge_axis(h) for h in hinges}
    # 1. A housing hangs below the rest of its group at its hinge.
    for h in hinges:
        part = built.get(h.name)
        rest = [n for n in members[group[h.name]] if n != h.name]
        if part is None or not part.bodies or not rest:
            continue
        a, o = axis_of[h.name], world_mm[h.name][:3, 3]
        lo, _ = _extent(placed_bodies(rest, housings=False), a, o)
        _, top = _extent(placed_bodies([h.name]), a, o)
        if np.isfinite(lo) and top > lo - clearance:
            shift[h.name] = shift[h.name] - (top - lo + clearance) * a
    # A slide along the hinges' axis (a SCARA's quill) hangs below the rest of its group
    # too, so its carriage rides clear of the link that carries it.
    for p in specs:
        part = built.get(p.name)
        if stacking(p) != "slide" or part is None or not part.bodies:
            continue
        slide = _direction(p, p.axis if p.axis in _AXES else "x")
        axes = [axis_of[h.name] for h in hinges if abs(float(axis_of[h.name] @ slide)) > 1 - 1e-9]
        rest = [n for n in members[group[p.name]] if n != p.name]
        if not axes or not rest:
            continue
        a, o = axes[0], world_mm[p.name][:3, 3]
        lo, _ = _extent(placed_bodies(rest, housings=False), a, o)
        _, top = _extent(placed_bodies([p.name]), a, o)
        if np.isfinite(lo) and top > lo - clearance:
            shift[p.name] = shift[p.name] - (top - lo + clearance) * a
    # 2. Who meets at each hinge: the group it is fixed to, then the groups after it.
    meeting: dict[str, list[str]] = {}
    for h in hinges:
        at = [group[h.name]]
        at += [group[s.name] for s in specs if h.name in s.before and group[s.name] not in at]
        at += [group[b] for b in h.before[1:] if b in group and group[b] not in at]
        meeting[h.name] = at
    # A group may move along an axis only if every hinge it meets at is parallel to it.
    movable: dict[str, np.ndarray | None] = {}
    for g in members:
        axes = [axis_of[h] for h, at in meeting.items() if g in at]
        ok = axes and all(abs(float(a @ axes[0])) > 1 - 1e-9 for a in axes)
        movable[g] = axes[0] if ok else None
    grounded = {group[s.name] for s in specs if s.anchored}
    index = list(members)
    order = sorted(members, key=lambda g: (g not in grounded, index.index(g)))
    placed: list[str] = []
    for g in order:
        axis = movable[g]
        if axis is not None:
            for _ in range(4 * len(members) + 4):  # lifted past each neighbour at most once
                moved = False
                for h, at in meeting.items():
                    if g not in at:
                        continue
                    a = axis_of[h] * np.sign(float(axis_of[h] @ axis))
                    o = world_mm[h][:3, 3]
                    lo, hi = _extent(placed_bodies(members[g]), a, o)
                    for other in at:
                        if other == g or other not in placed:
                            continue
                        olo, ohi = _extent(placed_bodies(members[other]), a, o)
                        if lo < ohi + clearance and olo < hi + clearance:
                            lift = (ohi + clearance - lo) * a
                            for n in members[g]:
                                shift[n] = shift[n] + lift
                            lo, hi = lo + (ohi + clearance - lo), hi + (ohi + clearance - lo)
                            moved = True
                # Any other part of the same planar stack that overlaps it: above that too
                # (the legs of a planar parallel robot, crossing on their way to the platform).
                for other in placed:
                    if other == g or movable[other] is None:
                        continue
                    if abs(float(movable[other] @ axis)) < 1 - 1e-9:
                        continue
                    mine = placed_bodies(members[g])
                    theirs = placed_bodies(members[other])
                    if not _touch(mine, theirs):
                        continue
                    lo, hi = _extent(mine, axis, np.zeros(3))
                    olo, ohi = _extent(theirs, axis, np.zeros(3))
                    if lo < ohi + clearance and olo < hi + clearance:
                        lift = (ohi + clearance - lo) * axis
                        for n in members[g]:
                            shift[n] = shift[n] + lift
                        moved = True
                if not moved:
                    break
        placed.append(g)
    return shift


def _touch(a, b, tolerance: float = 0.5) -> bool:
    """Whether two sets of placed bodies intersect by more than ``tolerance`` mm³."""
    solids = []
    for bodies in (a, b):
        placed = []
        for body, world, shift in bodies:
            pose = world @ body.placement
            pose = pose.copy()
            pose[:3, 3] += shift
            placed.append(body.solid.transform(pose[:3, :]))
        solids.append(placed)
    return any((s ^ t).volume() > tolerance for s in solids[0] for t in solids[1])


PIN_BOLT = "M8 bolt + nyloc nut"  # a bare hinge's bolt, sized by pin_lengths()


def pin_lengths(specs, built, shift, mm: float) -> dict[str, int]:
    """The bolt length (mm, rounded up to 10) through the stack at each bare hinge: from
    the lowest to the highest body of the components around it, plus the nut."""
    hinges = [s for s in specs if stacking(s) == "hinge"]
    out = {}
    for h in hinges:
        part = built.get(h.name)
        if part is None or part.bodies:
            continue
        around = [*h.before, *(s.name for s in specs if h.name in s.before)]
        world = as_matrix(h.world_in).copy()
        world[:3, 3] *= mm
        bodies = []
        for n in around:
            p = built.get(n)
            spec = next(s for s in specs if s.name == n)
            w = as_matrix(spec.world_in).copy()
            w[:3, 3] *= mm
            if p is not None:
                bodies += [(b, w, shift[n]) for b in p.bodies]
        if bodies:
            lo, hi = _extent(bodies, hinge_axis(h), world[:3, 3])
            out[h.name] = int(10 * np.ceil((hi - lo + 8.0) / 10.0))
    return out


def shifted(part: Part, world_in: np.ndarray, offset_mm: np.ndarray) -> Part:
    """``part`` with its bodies moved by ``offset_mm`` (world, mm) at home."""
    if not np.any(offset_mm):
        return part
    local = np.linalg.inv(world_in[:3, :3]) @ offset_mm
    move = np.eye(4)
    move[:3, 3] = local
    bodies = [Body(b.solid, move @ b.placement, b.moves_with) for b in part.bodies]
    bought = [replace(b, placement=move @ b.placement) for b in part.bought]
    return Part(bodies, dict(part.hardware), list(part.notes), bought)


def fuse_platforms(specs: list[PartSpec], built: dict[str, Part | None], mm: float) -> None:
    """Brackets that all end on one rigid component (a platform's ``Link``s to ``Top``) are
    one rigid body: their bodies become one printed piece of that component, in its frame
    (each bracket keeps its bought parts).  In place, on ``built``."""
    from .shapes import union

    by_name = {s.name: s for s in specs}

    def world(spec: PartSpec) -> np.ndarray:
        w = as_matrix(spec.world_in).copy()
        w[:3, 3] *= mm
        return w

    def take_out_bodies(name: str, inv: np.ndarray, pieces: list) -> bool:
        """Move ``name``'s bodies that ride on its output frame into ``pieces``."""
        fed = built.get(name)
        if fed is None or name not in by_name:
            return False
        keep = [b for b in fed.bodies if b.moves_with != "out"]
        if len(keep) == len(fed.bodies):
            return False
        rel = inv @ world(by_name[name])
        pieces += [
            b.solid.transform((rel @ b.placement)[:3, :])
            for b in fed.bodies
            if b.moves_with == "out"
        ]
        built[name] = Part(keep, dict(fed.hardware), list(fed.notes), list(fed.bought))
        return True

    for s in specs:
        if stacking(s) != "rigid" or len(s.before) < 2:
            continue
        ends = [b for b in s.before if b in by_name and built.get(b) is not None]
        rigid = [b for b in ends if stacking(by_name[b]) == "rigid" and built[b].bodies]
        riding = [b for b in ends if any(x.moves_with == "out" for x in built[b].bodies)]
        if len(rigid) + len(riding) < 2:
            continue
        own = built.get(s.name)
        inv = np.linalg.inv(world(s))
        pieces = [b.solid.transform(b.placement[:3, :]) for b in own.bodies] if own else []
        for name in rigid:
            rel = inv @ world(by_name[name])
            part = built[name]
            pieces += [b.solid.transform((rel @ b.placement)[:3, :]) for b in part.bodies]
            built[name] = Part([], dict(part.hardware), list(part.notes), list(part.bought))
            # What the bracket is bolted to at its input (a cable's end tab, a ball's stem)
            # is rigid with it too.
            for feeder in by_name[name].before[:1]:
                take_out_bodies(feeder, inv, pieces)
        for name in riding:  # a cable's end tab fixed straight to the platform
            take_out_bodies(name, inv, pieces)
        if pieces:
            hardware = dict(own.hardware) if own else {}
            built[s.name] = Part(
                [Body(union(pieces))],
                hardware,
                list(own.notes) if own else [],
                list(own.bought) if own else [],
            )
