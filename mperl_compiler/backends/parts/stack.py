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
from . import build_part
from . import dimensions as dim
from .base import Body, Part, PartContext, PartSpec, as_matrix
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
    return body.corners


class _Stacker:
    """The state of one stacking: the groups, each component's world pose (mm) and shift,
    and the parts as built (a reshaped end rebuilds its component's part)."""

    def __init__(self, specs, built, mm: float, clearance: float, ctx_of=None, flipped=()):
        self.specs, self.built, self.mm, self.clearance = specs, dict(built), mm, clearance
        self.flipped = set(flipped)  # housings set above their group, not below
        self.ctx_of = ctx_of  # component -> PartContext, to rebuild a reshaped part
        self.group = _groups(specs)
        self.by_name = {s.name: s for s in specs}
        self.hinges = [s for s in specs if stacking(s) == "hinge"]
        self.world_mm = {s.name: _world_mm(s, mm) for s in specs}
        self.members: dict[str, list[str]] = {}
        for name, g in self.group.items():
            self.members.setdefault(g, []).append(name)
        self.shift = {name: np.zeros(3) for name in self.group}
        self.axis_of = {h.name: hinge_axis(h) for h in self.hinges}
        self.ends: dict[str, list[np.ndarray]] = {}  # reshaped rigid parts: in/out offsets

    def bodies(self, names, housings: bool = True):
        """(body, world mm, shift) of the named components' bodies."""
        out = []
        for n in names:
            part = self.built.get(n)
            if part is None or (not housings and stacking(self.by_name[n]) == "hinge"):
                continue
            out += [(b, self.world_mm[n], self.shift[n]) for b in part.bodies]
        return out

    def lower_below_group(self, name: str, axis: np.ndarray) -> None:
        """Hang ``name``'s bodies below the rest of its group along ``axis`` (or set them
        on top of it, if ``name`` is flipped: it hung into another part)."""
        rest = [n for n in self.members[self.group[name]] if n != name]
        if not rest:
            return
        o = self.world_mm[name][:3, 3]
        lo, hi = _extent(self.bodies(rest, housings=False), axis, o)
        bottom, top = _extent(self.bodies([name]), axis, o)
        if name in self.flipped and np.isfinite(hi):
            self.shift[name] = self.shift[name] + (hi + self.clearance - bottom) * axis
        elif np.isfinite(lo) and top > lo - self.clearance:
            self.shift[name] = self.shift[name] - (top - lo + self.clearance) * axis

    def housings_in_the_way(self) -> set[str]:
        """Hinge housings that, hung below their group, cut into a part of another group
        (bounding boxes first; exact booleans only where the boxes overlap)."""
        placed = [(n, x, _box(*x)) for n in self.group for x in self.bodies([n])]
        out = set()
        for h in self.hinges:
            if h.name in self.flipped:
                continue
            mine = [(x, box) for n, x, box in placed if n == h.name]
            near = [
                y
                for n, y, other in placed
                if self.group[n] != self.group[h.name]
                and any(_boxes_overlap(box, other) for _, box in mine)
            ]
            if near and _touch([x for x, _ in mine], near):
                out.add(h.name)
        return out

    def lower_housings(self) -> None:
        """A housing hangs below the rest of its group at its hinge; a slide along the
        hinges' axis (a SCARA's quill) too, so its carriage rides clear of its link."""
        for h in self.hinges:
            part = self.built.get(h.name)
            if part is not None and part.bodies:
                self.lower_below_group(h.name, self.axis_of[h.name])
        for p in self.specs:
            part = self.built.get(p.name)
            if stacking(p) != "slide" or part is None or not part.bodies:
                continue
            slide = _direction(p, p.axis if p.axis in _AXES else "x")
            axes = [a for a in self.axis_of.values() if abs(float(a @ slide)) > 1 - 1e-9]
            if axes:
                self.lower_below_group(p.name, axes[0])

    def meetings(self) -> dict[str, list[str]]:
        """Who meets at each hinge: the group it is fixed to, then the groups after it."""
        meeting: dict[str, list[str]] = {}
        for h in self.hinges:
            at = [self.group[h.name]]
            at += [
                self.group[s.name]
                for s in self.specs
                if h.name in s.before and self.group[s.name] not in at
            ]
            at += [self.group[b] for b in h.before[1:] if b in self.group]
            meeting[h.name] = list(dict.fromkeys(at))
        return meeting

    def movable_axes(self, meeting) -> dict[str, np.ndarray | None]:
        """A group may move along an axis only if every hinge it meets at is parallel to it."""
        movable: dict[str, np.ndarray | None] = {}
        for g in self.members:
            axes = [self.axis_of[h] for h, at in meeting.items() if g in at]
            ok = axes and all(abs(float(a @ axes[0])) > 1 - 1e-9 for a in axes)
            movable[g] = axes[0] if ok else None
        return movable

    def lift_group(self, g: str, amount: float, axis: np.ndarray) -> None:
        for n in self.members[g]:
            self.shift[n] = self.shift[n] + amount * axis

    def at_hinge(self, h: str, g: str) -> list[str]:
        """The members of group ``g`` that meet at hinge ``h`` (the hinge itself, what it
        follows, what follows it): a platform's far side does not crowd a leg's elbow."""
        spec = self.by_name[h]
        near = {h, *spec.before}
        near |= {s.name for s in self.specs if h in s.before}
        return [n for n in self.members[g] if n in near] or self.members[g]

    def clear_at_hinges(self, g, axis, meeting, placed) -> bool:
        """Lift ``g`` above every placed group it meets at a hinge; whether it moved."""
        moved = False
        for h, at in meeting.items():
            if g not in at:
                continue
            a = self.axis_of[h] * np.sign(float(self.axis_of[h] @ axis))
            o = self.world_mm[h][:3, 3]
            lo, hi = _extent(self.bodies(self.members[g]), a, o)
            for other in at:
                if other == g or other not in placed:
                    continue
                olo, ohi = _extent(self.bodies(self.at_hinge(h, other)), a, o)
                if lo < ohi + self.clearance and olo < hi + self.clearance:
                    step = ohi + self.clearance - lo
                    self.lift_group(g, step, a)
                    lo, hi = lo + step, hi + step
                    moved = True
        return moved

    def clear_in_plane(self, g, axis, movable, placed) -> bool:
        """Lift ``g`` above any placed group of the same planar stack it overlaps (the legs
        of a planar parallel robot, crossing on their way to the platform)."""
        moved = False
        for other in placed:
            if other == g or movable[other] is None:
                continue
            if abs(float(movable[other] @ axis)) < 1 - 1e-9:
                continue
            mine = self.bodies(self.members[g])
            theirs = self.bodies(self.members[other])
            if not _touch(mine, theirs):
                continue
            lo, hi = _extent(mine, axis, np.zeros(3))
            olo, ohi = _extent(theirs, axis, np.zeros(3))
            if lo < ohi + self.clearance and olo < hi + self.clearance:
                self.lift_group(g, ohi + self.clearance - lo, axis)
                moved = True
        return moved

    def layer(self) -> None:
        """Each rigid group's layer along its hinges' axis, in order (grounded first); a
        group that cannot move as a whole gets its reshapable ends lifted instead."""
        meeting = self.meetings()
        movable = self.movable_axes(meeting)
        grounded = {self.group[s.name] for s in self.specs if s.anchored}
        index = list(self.members)
        order = sorted(self.members, key=lambda g: (g not in grounded, index.index(g)))
        placed: list[str] = []
        for g in order:
            axis = movable[g]
            if axis is None:
                self.lift_ends(g, meeting, placed)
            else:
                for _ in range(4 * len(self.members) + 4):  # past each neighbour at most once
                    moved = self.clear_at_hinges(g, axis, meeting, placed)
                    if not (self.clear_in_plane(g, axis, movable, placed) or moved):
                        break
            placed.append(g)

    # ---- what swings about a hinge must clear the layers it passes
    def clear_sweeps(self) -> None:
        """Layers stepped out of the slabs that swinging parts sweep: a group's layer moved
        away from the housings that turn about one of its hinges (an arm's wrist motor,
        swinging about the wrist's first axis, sweeps a slab along that axis: the forearm
        steps out of it), and a group away from the parts before it that it swings past
        (an upper arm past the base motor).  Only small steps, each kept only if the
        group still clears, at home, every part and every layer it meets at a hinge."""
        meeting = self.meetings()
        movable = self.movable_axes(meeting)
        for h, at in meeting.items():
            for g in at:
                axis = movable.get(g)
                if axis is None or abs(float(axis @ self.axis_of[h])) < 1 - 1e-9:
                    continue
                if g == at[0]:
                    obstacles = [
                        n for o in self.downstream(at, meeting) for n in self.housings_of(o)
                    ]
                else:
                    obstacles = [n for o in self.upstream(g, meeting) for n in self.members[o]]
                for n in obstacles:
                    self.step_clear(g, h, n, meeting)

    def housings_of(self, g: str) -> list[str]:
        return [n for n in self.members[g] if stacking(self.by_name[n]) == "hinge"]

    def downstream(self, at: list[str], meeting) -> list[str]:
        """The groups that turn about a hinge where ``at`` meet (``at[1:]``) and every group
        that turns about a hinge of those, nearest first."""
        out, todo = [], list(at[1:])
        while todo:
            g = todo.pop(0)
            if g in out or g == at[0]:
                continue
            out.append(g)
            todo += [o for m in meeting.values() if m[0] == g for o in m[1:]]
        return out

    def upstream(self, g: str, meeting) -> list[str]:
        """The groups between ``g`` and the ground (each fixed to the hinge the next turns
        about), nearest first."""
        out, seen = [], {g}
        while True:
            parents = [at[0] for at in meeting.values() if g in at[1:] and at[0] not in seen]
            if not parents:
                return out
            g = parents[0]
            seen.add(g)
            out.append(g)

    def step_clear(self, g: str, h: str, obstacle: str, meeting) -> None:
        """Move group ``g`` along hinge ``h``'s axis out of ``obstacle``'s slab, if a step
        under a beam height does it and the group still clears what it meets."""
        a, o = self.axis_of[h], self.world_mm[h][:3, 3]
        theirs = self.bodies([obstacle])
        if not theirs or obstacle in self.members[g]:
            return
        near = _radii(theirs, a, o)
        hitting = [
            x
            for x in self.bodies(self.members[g])
            if _radii([x], a, o)[0] < near[1] and near[0] < _radii([x], a, o)[1]
        ]
        if not hitting:
            return  # what swings passes beyond (or inside) the obstacle's reach
        lo, hi = _extent(hitting, a, o)
        hlo, hhi = _extent(theirs, a, o)
        if not (hlo < hi + self.clearance and lo < hhi + self.clearance):
            return
        up, down = hhi + self.clearance - lo, hi + self.clearance - hlo
        step = up if up < down else -down
        if abs(step) >= dim.BEAM_HEIGHT:
            return
        self.lift_group(g, step, a)
        if not self.still_clear(g, meeting):
            self.lift_group(g, -step, a)

    def still_clear(self, g: str, meeting) -> bool:
        """Whether ``g`` touches no part of another group at home and its layer overlaps
        no layer of the parts it meets at a hinge."""
        mine = self.bodies(self.members[g])
        others = [n for n in self.group if self.group[n] != g]
        if _touch(mine, self.bodies(others), boxes_first=True):
            return False
        for h, at in meeting.items():
            if g not in at:
                continue
            a, o = self.axis_of[h], self.world_mm[h][:3, 3]
            lo, hi = _extent(self.bodies(self.at_hinge(h, g)), a, o)
            for other in at:
                if other == g:
                    continue
                olo, ohi = _extent(self.bodies(self.at_hinge(h, other)), a, o)
                if olo < hi + self.clearance - 1e-6 and lo < ohi + self.clearance - 1e-6:
                    return False
        return True

    # ---- a group whose hinges are not parallel: its ends move along each hinge's axis
    def end_at(self, g: str, h: str) -> tuple[str, int] | None:
        """The reshapable member of ``g`` with an end on hinge ``h``: (name, 0 in / 1 out)."""
        for n in self.members[g]:
            kind = kind_of(self.by_name[n].kind)
            if kind is None or not getattr(kind, "reshapes_ends", False):
                continue
            if h in self.by_name[n].before:
                return n, 0
            if n in self.by_name[h].before:
                return n, 1
        return None

    def lift_ends(self, g: str, meeting, placed) -> None:
        """At each hinge ``g`` meets placed groups, its end there lifted along the hinge's
        axis above them (a bracket's block moved along the pin: no joint axis moves)."""
        if self.ctx_of is None:
            return
        for h, at in meeting.items():
            others = [o for o in at if o != g and o in placed]
            end = self.end_at(g, h) if g in at and others else None
            if end is None:
                continue
            name, which = end
            a, o = self.axis_of[h], self.world_mm[h][:3, 3]
            theirs = self.bodies([n for other in others for n in self.members[other]])
            olo, ohi = _extent(theirs, a, o)
            lo, hi = self.end_extent(name, which, a, o)
            if lo < ohi + self.clearance and olo < hi + self.clearance:
                self.move_end(name, which, (ohi + self.clearance - lo) * a)

    def end_extent(self, name: str, which: int, axis, origin) -> tuple[float, float]:
        """Extent along ``axis`` of the block at one end of a reshapable part."""
        from .link import end_block

        spec = self.by_name[name]
        offsets = self.ends.get(name, [np.zeros(3), np.zeros(3)])
        block = end_block(spec, self.mm, which, offsets[which])
        world = self.world_mm[name].copy()
        return _extent([(Body(block), world, self.shift[name])], axis, origin)

    def move_end(self, name: str, which: int, world_offset: np.ndarray) -> None:
        """Move one end of ``name``'s part by ``world_offset`` (mm) and rebuild it."""
        spec = self.by_name[name]
        offsets = self.ends.setdefault(name, [np.zeros(3), np.zeros(3)])
        offsets[which] = offsets[which] + as_matrix(spec.world_in)[:3, :3].T @ world_offset
        ends = tuple(tuple(float(v) for v in o) for o in offsets)
        self.built[name] = build_part(replace(spec, ends=ends), self.ctx_of(name))


def _radii(bodies, axis: np.ndarray, origin: np.ndarray) -> tuple[float, float]:
    """Least and greatest distance (mm) from the line through ``origin`` along ``axis``
    that placed bodies reach (from their boxes: never narrower than the bodies)."""
    lo, hi = np.inf, 0.0
    for body, world, shift in bodies:
        pts = (world @ body.placement @ _corners(body)).T[:, :3] + shift - origin
        radial = pts - np.outer(pts @ axis, axis)
        r = np.linalg.norm(radial, axis=1)
        half = 0.5 * float(np.linalg.norm(radial.max(axis=0) - radial.min(axis=0)))
        centre = float(np.linalg.norm(radial.mean(axis=0)))
        lo, hi = min(lo, max(0.0, centre - half)), max(hi, float(r.max()))
    return lo, hi


def _world_mm(spec: PartSpec, mm: float) -> np.ndarray:
    w = as_matrix(spec.world_in).copy()
    w[:3, 3] *= mm
    return w


def stack(
    specs: list[PartSpec], built: dict[str, Part | None], mm: float, clearance: float, ctx_of=None
):
    """Offsets (mm, world, at home) of every component's bodies: each hinge housing lowered
    below the rest of its group, then each rigid group's layer along its hinges' axis (or,
    where its hinges are not parallel, its brackets' ends along each hinge's axis: those
    parts are rebuilt in ``built``, given ``ctx_of(component)``, its PartContext)."""
    flipped: set[str] = set()
    for _ in range(3):  # a housing that hangs into another part is set on top instead
        stacker = _Stacker(specs, built, mm, clearance, ctx_of, flipped)
        stacker.lower_housings()
        stacker.layer()
        stacker.clear_sweeps()
        more = stacker.housings_in_the_way() if ctx_of is not None else set()
        if not more:
            break
        flipped |= more
    built.update(stacker.built)
    return stacker.shift


def _placed_solid(body: Body, world: np.ndarray, shift: np.ndarray):
    pose = (world @ body.placement).copy()
    pose[:3, 3] += shift
    return body.solid.transform(pose[:3, :])


def _box(body: Body, world: np.ndarray, shift: np.ndarray) -> np.ndarray:
    """A placed body's world bounding box (lo, hi: 6 numbers), from its own box's corners
    (no boolean, no mesh: cheap, and never smaller than the body)."""
    pts = (world @ body.placement @ _corners(body)).T[:, :3] + shift
    return np.concatenate([pts.min(axis=0), pts.max(axis=0)])


def _boxes_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.all(np.minimum(a[3:], b[3:]) > np.maximum(a[:3], b[:3])))


def _touch(a, b, tolerance: float = 0.5, boxes_first: bool = False) -> bool:
    """Whether two sets of placed bodies intersect by more than ``tolerance`` mm³
    (``boxes_first``: only pairs whose bounding boxes overlap are intersected)."""
    if boxes_first:
        boxes = [_box(*x) for x in b]
        for x in a:
            box = _box(*x)
            near = [y for y, other in zip(b, boxes) if _boxes_overlap(box, other)]
            if near and _touch([x], near, tolerance):
                return True
        return False
    solids = [[_placed_solid(*x) for x in bodies] for bodies in (a, b)]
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


class _Fuser:
    """One fusing of platforms (``fuse_platforms``): the specs by name and the parts."""

    def __init__(self, specs: list[PartSpec], built: dict[str, Part | None], mm: float):
        self.specs, self.built, self.mm = specs, built, mm
        self.by_name = {s.name: s for s in specs}

    def world(self, spec: PartSpec) -> np.ndarray:
        return _world_mm(spec, self.mm)

    def take_out_bodies(self, name: str, inv: np.ndarray, pieces: list) -> bool:
        """Move ``name``'s bodies that ride on its output frame into ``pieces``."""
        fed = self.built.get(name)
        if fed is None or name not in self.by_name:
            return False
        keep = [b for b in fed.bodies if b.moves_with != "out"]
        if len(keep) == len(fed.bodies):
            return False
        rel = inv @ self.world(self.by_name[name])
        pieces += [
            b.solid.transform((rel @ b.placement)[:3, :])
            for b in fed.bodies
            if b.moves_with == "out"
        ]
        self.built[name] = Part(
            keep, dict(fed.hardware), list(fed.notes), list(fed.bought), list(fed.keep_clear)
        )
        return True

    def standing_off(self, name: str) -> Part:
        """The bracket ``name``'s part, rebuilt with its input end where its feeder's part
        takes hold (``Part.standoff``: a ball's stem flange), clear of the socket."""
        part, spec = self.built[name], self.by_name[name]
        feeder = self.built.get(spec.before[0]) if spec.before else None
        kind = kind_of(spec.kind)
        if feeder is None or feeder.standoff is None or not getattr(kind, "reshapes_ends", False):
            return part
        moved = replace(spec, ends=(tuple(feeder.standoff), spec.ends[1]))
        return build_part(moved, PartContext(scale=self.mm / 1000.0)) or part

    def room_of(self, rigid: list[str], inv: np.ndarray) -> list:
        """The room the brackets' feeders keep clear (``Part.keep_clear``: a rod's cups),
        in the platform's frame ``inv``: the platform is cut back there."""
        room = []
        for name in rigid:
            for feeder in self.by_name[name].before[:1]:
                part = self.built.get(feeder)
                if part is None or feeder not in self.by_name:
                    continue
                rel = inv @ self.world(self.by_name[feeder])
                room += [c.transform(rel[:3, :]) for c in part.keep_clear]
        return room

    def ends(self, s: PartSpec) -> tuple[list[str], list[str]] | None:
        """The rigid brackets and the out-riding parts ending on ``s``, where it is a
        platform (two or more of them), else None."""
        if stacking(s) != "rigid" or len(s.before) < 2:
            return None
        built, by_name = self.built, self.by_name
        ends = [b for b in s.before if b in by_name and built.get(b) is not None]
        rigid = [b for b in ends if stacking(by_name[b]) == "rigid" and built[b].bodies]
        riding = [b for b in ends if any(x.moves_with == "out" for x in built[b].bodies)]
        return (rigid, riding) if len(rigid) + len(riding) >= 2 else None

    def fuse(self, s: PartSpec, rigid: list[str], riding: list[str]) -> None:
        """``s``'s part becomes one piece with the brackets ending on it."""
        from .shapes import union

        own = self.built.get(s.name)
        inv = np.linalg.inv(self.world(s))
        pieces = [b.solid.transform(b.placement[:3, :]) for b in own.bodies] if own else []
        taken: list = []  # fixed to the platform but not cut back (a ball in its socket)
        for name in rigid:
            rel = inv @ self.world(self.by_name[name])
            part = self.standing_off(name)
            pieces += [b.solid.transform((rel @ b.placement)[:3, :]) for b in part.bodies]
            self.built[name] = Part([], dict(part.hardware), list(part.notes), list(part.bought))
            # What the bracket is bolted to at its input (a cable's end tab, a ball's stem)
            # is rigid with it too.
            for feeder in self.by_name[name].before[:1]:
                self.take_out_bodies(feeder, inv, taken)
        for name in riding:  # a cable's end tab fixed straight to the platform
            self.take_out_bodies(name, inv, taken)
        if pieces or taken:
            # The brackets are cut back where their feeders keep room (a socket, a cup).
            solid = union(
                ([_cut_back(union(pieces), self.room_of(rigid, inv))] if pieces else []) + taken
            )
            self.built[s.name] = Part(
                [Body(solid)],
                dict(own.hardware) if own else {},
                list(own.notes) if own else [],
                list(own.bought) if own else [],
            )


def _cut_back(solid, room: list):
    """``solid`` without ``room``, unless that would cut it in pieces (a platform too
    small for its sockets keeps its material: the build's check then reports it)."""
    from .shapes import subtract

    if not room:
        return solid
    cut = subtract(solid, room)
    return cut if len(cut.decompose()) <= len(solid.decompose()) else solid


def fuse_platforms(specs: list[PartSpec], built: dict[str, Part | None], mm: float) -> None:
    """Brackets that all end on one rigid component (a platform's ``Link``s to ``Top``) are
    one rigid body: their bodies become one printed piece of that component, in its frame
    (each bracket keeps its bought parts).  In place, on ``built``."""
    fuser = _Fuser(specs, built, mm)
    for s in specs:
        ends = fuser.ends(s)
        if ends is not None:
            fuser.fuse(s, *ends)
