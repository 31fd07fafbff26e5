"""Self-collision at compile time, and the controller's conservative collision model.

From the mesh backend's placed bodies (each in the frame it moves with) this module makes

* the **boxes** of ``runtime/collision.py``'s model: each body split into slabs (halved
  along its longest side while that makes the boxes much smaller; at most 8), each slab's
  box in the body's own axes or its principal axes, whichever is smaller — the box holds the
  slab's vertices, so the boxes hold the whole body;
* the **pairs** to check: parts of different components that no joint joins (neither
  adjacent in the robot's graph nor both fixed to one joint) and whose relative pose moves
  over the map (a pair that never moves is as it is at home, which the parts' own check
  reports);
* the **map's verdicts**: at every reachable point of the workspace map, the configuration
  the map solved there, the boxes first (numpy, all points), then the exact meshes
  (manifold3d intersection volume) only for the pairs the boxes flag.  Why manifold3d
  and not fcl: it is already the mesh backend's library (no new compiled dependency), the
  boxes leave it a handful of pairs per point, and an intersection volume is the same test
  as the parts' check at home (mm³ in common), so the two verdicts agree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..runtime.collision import CollisionModel

MAX_SPLITS = 3  # a body is covered by at most 2**3 boxes
SPLIT_GAIN = 0.85  # a split is kept where the two halves' boxes are this much smaller
TOUCH = 0.01  # mm³ of intersection that is a collision (the meshes' own rounding is less)
MARGIN = 0.02  # mm added to every box: the exact check's touch must never escape them


@dataclass(frozen=True)
class PlacedBody:
    """A printed body in the frame it moves with (mm, solid in that frame's coordinates)."""

    part: str  # the part's name ("Arm2.B0", "R0.base")
    component: str  # whose part it is
    frame: str  # ``robot.frames()``'s name of its frame
    solid: object  # manifold3d.Manifold


# --------------------------------------------------------------------------- boxes
def _box_of(points: np.ndarray, axes: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """The box of ``points`` in ``axes`` (columns): centre, half sizes, volume."""
    local = points @ axes
    lo, hi = local.min(axis=0), local.max(axis=0)
    half = (hi - lo) / 2 + MARGIN
    return axes @ ((lo + hi) / 2), half, float(np.prod(2 * half))


def _best_axes(points: np.ndarray) -> np.ndarray:
    """The frame's own axes or the points' principal axes: whichever gives the smaller box."""
    own = np.eye(3)
    centred = points - points.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    pca = vt.T if np.linalg.det(vt) > 0 else vt.T * np.array([1, 1, -1])
    return min((own, pca), key=lambda a: _box_of(points, a)[2])


def cover(solid, depth: int = 0, axes: np.ndarray | None = None) -> list[tuple]:
    """Boxes (centre, 3x3 axes as columns, half sizes; mm) that together hold ``solid`` (a
    manifold, or its triangles m x 3 x 3): its box, or the boxes of its two halves where a
    cut through the box's centre (across whichever of its axes gives the least) makes them
    ``SPLIT_GAIN`` smaller.

    The halves are the triangles clipped by the cut's plane, not the solid trimmed by it
    (manifold3d's trim is what cost the seconds): a half's surface is its clipped triangles
    and the cap on the plane, and the cap's extent is that of its rim, which lies on the
    clipped triangles' edges, so the clipped triangles' box is the half's box (in the same
    axes, cut after cut)."""
    tri = solid if isinstance(solid, np.ndarray) else _triangles_of(solid)
    if tri.size == 0:
        return []
    points = tri.reshape(-1, 3)
    axes = _best_axes(points) if axes is None else axes
    centre, half, volume = _box_of(points, axes)
    if depth < MAX_SPLITS:
        best = min((_halves(tri, axes, centre, k) for k in range(3)), key=lambda h: h[0])
        if best[0] < SPLIT_GAIN * volume:
            return [b for piece in best[1] for b in cover(piece, depth + 1, axes)]
    return [(centre, axes, half)]


def _triangles_of(solid) -> np.ndarray:
    mesh = solid.to_mesh()
    v = np.asarray(mesh.vert_properties, dtype=float)[:, :3]
    return v[np.asarray(mesh.tri_verts, dtype=np.int64).reshape(-1, 3)]


def _halves(tri: np.ndarray, axes: np.ndarray, centre: np.ndarray, k: int) -> tuple[float, list]:
    """The two halves of the triangles ``tri`` cut across axis ``k`` at ``centre``, and
    their boxes' total volume (inf where the cut leaves one side empty)."""
    normal = axes[:, k]
    offset = float(centre @ normal)
    pieces = [_clip(tri, normal, offset), _clip(tri, -normal, -offset)]
    pieces = [p for p in pieces if p.size]
    if len(pieces) < 2:
        return np.inf, pieces
    return sum(_box_of(p.reshape(-1, 3), axes)[2] for p in pieces), pieces


def _clip(tri: np.ndarray, normal: np.ndarray, offset: float) -> np.ndarray:
    """The triangles ``tri`` (m x 3 x 3) clipped to the side ``normal · x >= offset``: kept
    whole, cut to a triangle (one corner inside) or to a quad as two (two corners inside)."""
    s = tri @ normal - offset
    inside = s >= 0
    count = inside.sum(axis=1)
    out = [tri[count == 3]]
    for corners, first in ((1, np.argmax), (2, np.argmin)):
        rows = np.flatnonzero(count == corners)
        if not rows.size:
            continue
        # Turn each triangle so corner 0 is the odd one (alone on its side).
        turn = (first(inside[rows], axis=1)[:, None] + np.arange(3)) % 3
        t = np.take_along_axis(tri[rows], turn[:, :, None], axis=1)
        d = np.take_along_axis(s[rows], turn, axis=1)
        p1 = t[:, 0] + (t[:, 1] - t[:, 0]) * (d[:, 0] / (d[:, 0] - d[:, 1]))[:, None]
        p2 = t[:, 0] + (t[:, 2] - t[:, 0]) * (d[:, 0] / (d[:, 0] - d[:, 2]))[:, None]
        if corners == 1:
            out.append(np.stack([t[:, 0], p1, p2], axis=1))
        else:
            out.append(np.stack([t[:, 1], t[:, 2], p2], axis=1))
            out.append(np.stack([t[:, 1], p2, p1], axis=1))
    return np.concatenate(out)


# --------------------------------------------------------------------------- pairs
def joined(edges, is_joint) -> set[frozenset]:
    """Component pairs a joint joins: adjacent in the robot's graph, or both next to one
    joint (``is_joint(name)``: the hinge between two links, the ball two brackets meet at)."""
    nbrs: dict[str, set[str]] = {}
    for u, v in edges:
        if not (u.startswith("@") or v.startswith("@")):
            nbrs.setdefault(u, set()).add(v)
            nbrs.setdefault(v, set()).add(u)
    out = {frozenset((u, v)) for u in nbrs for v in nbrs[u]}
    for c, around in nbrs.items():
        if is_joint(c):
            out |= {frozenset((a, b)) for a in around for b in around if a != b}
    return out


def _is_joint(analysis):
    from ..kinds import kind_of

    def test(name: str) -> bool:
        kind = kind_of(analysis.program.components[name].kind)
        return kind is None or kind.stacking != "rigid"

    return test


def frames_at(analysis, X: np.ndarray) -> dict[str, np.ndarray]:
    """Every component frame's world pose (B x 4 x 4, metres) at configurations ``X``."""
    from ..runtime.frames import KinematicFrame

    data = analysis.runtime["component_frames"]
    X = np.atleast_2d(np.asarray(X, dtype=float))
    poses: list[np.ndarray] = []
    for d in data:
        T = KinematicFrame(d, X.shape[1]).evaluate(X, jacobian=False)[0]
        poses.append(T if d["parent"] < 0 else poses[d["parent"]] @ T)
    return {d["name"]: T for d, T in zip(data, poses)}


def collision_data(
    analysis, bodies: list[PlacedBody], mm: float, X: np.ndarray, moving: bool = True
) -> dict:
    """``MODEL["collision"]``: the boxes (model metres) and the part pairs to check, those
    no joint joins (and, ``moving``, whose relative pose moves over the configurations
    ``X``, rows)."""
    parts = list(dict.fromkeys(b.part for b in bodies))
    frames = list(dict.fromkeys(b.frame for b in bodies))
    rows = []
    for b in bodies:
        for centre, axes, half in cover(b.solid):
            rows.append(
                [frames.index(b.frame), parts.index(b.part)]
                + (centre / mm).tolist()
                + axes.ravel().tolist()
                + (half / mm).tolist()
            )
    T = frames_at(analysis, X) if moving and len(X) > 1 else {}
    pairs = _pairs(analysis, bodies, parts, T)
    return {"parts": parts, "frames": frames, "boxes": rows, "pairs": pairs}


def _pairs(analysis, bodies, parts: list[str], T: dict) -> list[list[int]]:
    """Index pairs of ``parts`` no joint joins (whose frames move apart over ``T``, if given)."""
    component_of = {b.part: b.component for b in bodies}  # a base plate: its anchored one
    frame_of = {b.part: b.frame for b in bodies}
    near = joined(analysis.robot_edges(), _is_joint(analysis))
    pairs = []
    for i, a in enumerate(parts):
        for j in range(i + 1, len(parts)):
            ca, cb = component_of[a], component_of[parts[j]]
            if ca == cb or frozenset((ca, cb)) in near:
                continue
            if T and not _moves(T[frame_of[a]], T[frame_of[parts[j]]]):
                continue
            pairs.append([i, j])
    return pairs


def _moves(Ta: np.ndarray, Tb: np.ndarray) -> bool:
    """Whether the relative pose of two frames (B x 4 x 4 each) changes over the batch."""
    rel = np.linalg.inv(Ta) @ Tb
    return bool(np.abs(rel - rel[:1]).max() > 1e-9)


# --------------------------------------------------------------------------- exact
class ExactMeshes:
    """The placed bodies' exact meshes, tested pair by pair at given frames.

    With python-fcl installed (the ``collision`` extra) a pair is tested by fcl's
    bounding-volume trees (about 50 us: surfaces crossing), and where no surface crosses,
    by whether one body's box lies inside the other's and then manifold3d's volume (a part
    swallowed whole); without it by manifold3d's intersection volume alone (0.5-20 ms a
    pair).  Either way the verdict is the meshes' own: volume in common above ``TOUCH``."""

    def __init__(self, bodies: list[PlacedBody], mm: float):
        self.mm = mm
        self.by_part: dict[str, list[PlacedBody]] = {}
        for b in bodies:
            self.by_part.setdefault(b.part, []).append(b)
        try:
            import fcl
        except ImportError:  # the manifold3d path: slower, same verdicts
            fcl = None
        self.fcl = fcl
        self.trees: dict[int, object] = {}

    def _tree(self, body: PlacedBody):
        if id(body) not in self.trees:
            mesh = body.solid.to_mesh()
            v = np.asarray(mesh.vert_properties, dtype=float)[:, :3]
            t = np.asarray(mesh.tri_verts, dtype=np.int32).reshape(-1, 3)
            model = self.fcl.BVHModel()
            model.beginModel(len(v), len(t))
            model.addSubModel(v, t)
            model.endModel()
            self.trees[id(body)] = model
        return self.trees[id(body)]

    def _pose(self, frames, body: PlacedBody) -> np.ndarray:
        T = np.array(frames[body.frame], dtype=float)
        T[:3, 3] *= self.mm
        return T

    def _crossing(self, frames, x: PlacedBody, y: PlacedBody) -> bool:
        fcl = self.fcl
        objects = []
        for body in (x, y):
            T = self._pose(frames, body)
            objects.append(
                fcl.CollisionObject(self._tree(body), fcl.Transform(T[:3, :3], T[:3, 3]))
            )
        result = fcl.CollisionResult()
        return fcl.collide(objects[0], objects[1], fcl.CollisionRequest(), result) > 0

    def volume(self, frames, x: PlacedBody, y: PlacedBody) -> float:
        """mm³ the two bodies share at ``frames`` (manifold3d)."""
        s = x.solid.transform(self._pose(frames, x)[:3, :])
        t = y.solid.transform(self._pose(frames, y)[:3, :])
        if _boxes_apart(s, t):
            return 0.0
        return float((s ^ t).volume())

    def _touch(self, frames, x: PlacedBody, y: PlacedBody) -> bool:
        if self.fcl is None:
            return self.volume(frames, x, y) > TOUCH
        if self._crossing(frames, x, y):
            return True
        # No surface crosses: they meet only if one holds the other whole, and then any
        # vertex of the one lies inside the other.
        Tx, Ty = self._pose(frames, x), self._pose(frames, y)
        return self._holds(y, np.linalg.inv(Ty) @ Tx, x) or self._holds(
            x, np.linalg.inv(Tx) @ Ty, y
        )

    def _holds(self, outer: PlacedBody, inner_to_outer: np.ndarray, inner: PlacedBody) -> bool:
        """Whether a vertex of ``inner`` (its frame to ``outer``'s given) is inside ``outer``."""
        tri, lo, hi = self._triangles(outer)
        inner_tri = self._triangles(inner)[0]
        if tri.size == 0 or inner_tri.size == 0:
            return False
        point = inner_to_outer[:3, :3] @ inner_tri[0, 0] + inner_to_outer[:3, 3]
        if np.any(point < lo) or np.any(point > hi):
            return False
        return _inside(point, tri)

    def _triangles(self, body: PlacedBody) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The body's triangles (m x 3 x 3, its frame, mm) and their bounds."""
        key = ("tri", id(body))
        if key not in self.trees:
            mesh = body.solid.to_mesh()
            v = np.asarray(mesh.vert_properties, dtype=float)[:, :3]
            t = np.asarray(mesh.tri_verts, dtype=np.int64).reshape(-1, 3)
            lo, hi = (v.min(axis=0), v.max(axis=0)) if len(v) else (np.zeros(3), np.zeros(3))
            self.trees[key] = (v[t], lo, hi)
        return self.trees[key]

    def contacts(self, frames, pairs, first: bool = False) -> list[tuple[str, str]]:
        """The part pairs of ``pairs`` whose meshes meet at ``frames`` (world 4x4, metres);
        ``first``: stop at the first."""
        out = []
        for a, c in pairs:
            if any(
                self._touch(frames, x, y)
                for x in self.by_part.get(a, [])
                for y in self.by_part.get(c, [])
            ):
                out.append((a, c))
                if first:
                    break
        return out


_RAY = np.array([1.0, 0.0123, 0.0271]) / np.linalg.norm([1.0, 0.0123, 0.0271])


def _inside(point: np.ndarray, tri: np.ndarray) -> bool:
    """Whether ``point`` is inside the closed mesh ``tri`` (m x 3 x 3): the parity of the
    crossings of a ray (Möller-Trumbore, all triangles at once; an oblique ray, so edges
    and vertices are not hit)."""
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    h = np.cross(_RAY, e2)
    det = np.einsum("ij,ij->i", e1, h)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = point - tri[:, 0]
    u = inv * np.einsum("ij,ij->i", s, h)
    q = np.cross(s, e1)
    w = inv * (q @ _RAY)
    t = inv * np.einsum("ij,ij->i", e2, q)
    crossed = ok & (u >= 0) & (w >= 0) & (u + w <= 1) & (t > 0)
    return bool(np.count_nonzero(crossed) % 2)


def _boxes_apart(s, t) -> bool:
    a, b = np.array(s.bounding_box()), np.array(t.bounding_box())
    return bool(np.any(np.minimum(a[3:], b[3:]) <= np.maximum(a[:3], b[:3])))


# --------------------------------------------------------------------------- the map
def map_collisions(analysis, exact: ExactMeshes, data: dict, configurations) -> dict:
    """Per map point: ``collision_free`` (None where unreached) and the first colliding
    pair (exact meshes, where the boxes flag any), and the share of reachable points free."""
    model = CollisionModel(data)
    reached = [i for i, x in enumerate(configurations) if x is not None]
    free: list = [None] * len(configurations)
    pair: list = [None] * len(configurations)
    if not reached:
        return {"collision_free": free, "collision": pair, "collision_free_share": None}
    T = frames_at(analysis, np.array([configurations[i] for i in reached]))
    flagged = _flagged(model, np.stack([T[f] for f in model.frames], axis=1))
    for row, i in enumerate(reached):
        free[i] = True
        if row in flagged:
            frames = {f: T[f][row] for f in T}
            hits = exact.contacts(frames, list(flagged[row]), first=True)
            if hits:
                free[i], pair[i] = False, list(hits[0])
    share = sum(1 for v in free if v) / len(reached)
    return {"collision_free": free, "collision": pair, "collision_free_share": share}


def _flagged(model: CollisionModel, T: np.ndarray) -> dict[int, dict]:
    """Pose index -> the part pairs (in order, as dict keys) the boxes flag there."""
    pose, box_a, box_b = model.hits(T)
    out: dict[int, dict] = {}
    for k, a, b in zip(pose.tolist(), box_a.tolist(), box_b.tolist()):
        pair = (model.parts[model.box_part[a]], model.parts[model.box_part[b]])
        out.setdefault(k, {})[pair] = None
    return out


def with_collisions(analysis, bodies, options: dict):
    """The analysis with the controller's collision model, the map's collision verdicts
    and a warning where the home pose itself collides."""
    import dataclasses

    from ..backends.parts import dimensions as dim

    if not bodies:
        return analysis
    mm = 1000.0 * float(options.get("scale") or dim.DEFAULT_SCALE)
    configurations = list(analysis.map_configurations or ())
    home = np.asarray(analysis.home, dtype=float)
    X = np.array([home, *(x for x in configurations if x is not None)])
    exact = ExactMeshes(list(bodies), mm)
    # Pairs that already meet at home would stop every move: the parts' own check warns of
    # them (and so does this one); the map checks the others.
    data = collision_data(analysis, bodies, mm, X)
    every = {"parts": data["parts"], "pairs": _pairs(analysis, bodies, data["parts"], {})}
    at_home, warning = _home_contacts(analysis, exact, every)  # (the boxes made once)
    data["pairs"] = [p for p in data["pairs"] if _named(data, p) not in at_home]
    changes: dict = {
        "controller": dataclasses.replace(
            analysis.controller, collision=_runtime(data, home, analysis)
        )
    }
    if warning is not None:
        changes["warnings"] = (*analysis.warnings, warning)
    if analysis.singularity_map is not None:
        verdicts = map_collisions(analysis, exact, data, configurations)
        changes["singularity_map"] = {**analysis.singularity_map, **verdicts}
        warning = _map_warning(analysis, verdicts)
        if warning is not None:
            changes["warnings"] = (*changes.get("warnings", analysis.warnings), warning)
    return dataclasses.replace(analysis, **changes)


def _named(data: dict, pair) -> tuple[str, str]:
    return data["parts"][pair[0]], data["parts"][pair[1]]


def _runtime(data: dict, home: np.ndarray, analysis) -> dict:
    """The controller's copy: without the pairs whose boxes already meet at home (the
    meshes a hair apart there: the boxes cannot tell, and would refuse every move near
    home); they are listed as ``"unchecked"``, the map still checks them exactly."""
    model = CollisionModel(data)
    T = frames_at(analysis, home)
    flagged = set(model.contacts_in(np.stack([T[f][0] for f in model.frames])))
    flagged |= {(b, a) for a, b in flagged}
    out = dict(data)
    out["pairs"] = [p for p in data["pairs"] if _named(data, p) not in flagged]
    out["unchecked"] = [list(_named(data, p)) for p in data["pairs"] if _named(data, p) in flagged]
    return out


def summary_line(smap: dict | None) -> str | None:
    """``self-collision: 86 % of 44 reachable map points free (B0/Arm2.B0 at 6)``; where
    the map holds no verdicts (``mperlc check`` builds neither the parts nor the map), what
    was not checked and where it is; None where the map reached no point."""
    if not smap or "collision_free_share" not in smap:
        return (
            "  self-collision: not checked by 'check' (it builds neither the printed parts nor"
            " the workspace map); the build ('mperlc FILE -o DIR') checks the home pose and"
            " every reachable map point against the printed parts"
        )
    if smap["collision_free_share"] is None:
        return None
    free = [v for v in smap["collision_free"] if v is not None]
    counts: dict[tuple, int] = {}
    for pair in smap["collision"]:
        if pair:
            counts[tuple(pair)] = counts.get(tuple(pair), 0) + 1
    worst = sorted(counts.items(), key=lambda kv: -kv[1])[:3]
    where = ", ".join(f"{a}/{b} at {n}" for (a, b), n in worst)
    share = 100 * smap["collision_free_share"]
    return f"  self-collision: {share:.0f} % of {len(free)} reachable map points free" + (
        f" (colliding: {where})" if where else ""
    )


def _map_warning(analysis, verdicts: dict):
    """A warning where parts collide somewhere on the map: the pair seen most, and how often."""
    from ..diagnostics import SourceError

    line = summary_line(verdicts)
    if line is None or verdicts["collision_free_share"] == 1.0:
        return None
    first = next(p for p in verdicts["collision"] if p)
    component = first[0][: -len(".base")] if first[0].endswith(".base") else first[0]
    return SourceError(
        f"{line.strip()}: the controller refuses those poses (CollisionError); see"
        " docs/hardware.md (self-collision)",
        analysis.program.components[component].span,
        severity="warning",
    )


def _home_contacts(analysis, exact: ExactMeshes, data: dict):
    """The pairs of ``data`` that touch at home, and a warning at the first part's
    component (None where none do)."""
    from ..diagnostics import SourceError

    pairs = [(data["parts"][i], data["parts"][j]) for i, j in data["pairs"]]
    home = np.asarray(analysis.home, dtype=float)
    frames = {k: v[0] for k, v in frames_at(analysis, home).items()}
    at_home = exact.contacts(frames, pairs)

    def shared(pair) -> float:
        a, b = pair
        return max(exact.volume(frames, x, y) for x in exact.by_part[a] for y in exact.by_part[b])

    # Surfaces that meet with no volume in common (two plates side by side) are a contact,
    # not a collision: no warning for them (the first pair sharing volume is named; the
    # volumes cost milliseconds a pair, so no more are computed).
    first = next(((p, v) for p in at_home if (v := shared(p)) > TOUCH), None)
    if first is None:
        return set(at_home), None
    (a, b), volume = first
    component = a[: -len(".base")] if a.endswith(".base") else a
    more = f" ({len(at_home)} pairs touch in all)" if len(at_home) > 1 else ""
    return set(at_home), SourceError(
        f"the home pose collides: parts '{a}' and '{b}' share {volume:.3g} mm³{more};"
        " the controller does not check the pairs that touch at home; give Home(...) a pose"
        " where they are apart, or fix the parts (docs/hardware.md)",
        analysis.program.components[component].span,
        severity="warning",
    )


# --------------------------------------------------------------------------- audit
def random_configurations(analysis, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` random assembled configurations (rows): a serial robot's joints uniform in
    their limits (a turn at most); a closed loop's map configurations with their actuators
    moved at random (a tenth of their range) and the loops closed again by ``follow``."""
    kin = analysis.kinematics()
    lo, hi = np.maximum(kin.lo, -np.pi), np.minimum(kin.hi, np.pi)
    if not kin.closures:
        return rng.uniform(lo, hi, size=(count, kin.n))
    seeds = [x for x in (analysis.map_configurations or ()) if x is not None]
    seeds = seeds or [np.asarray(analysis.home, dtype=float)]
    return _nearby_configurations(kin, seeds, (lo, hi), rng, count)


def _nearby_configurations(kin, seeds: list, bounds, rng, count: int) -> np.ndarray:
    """``random_configurations`` of a closed loop (see there)."""
    lo, hi = bounds
    out: list[np.ndarray] = []
    # Closed-form legs first (a target they cannot follow to is drawn again: the closures'
    # solver costs a hundred times more), the closures' ``follow`` for the rest.
    for legs_only in (True, False) if kin.legs is not None else (False,):
        draws = (_one_nearby(kin, seeds, lo, hi, rng, legs_only) for _ in range(20 * count))
        for y in draws:
            if len(out) == count:
                break
            out += [] if y is None else [y]
    return np.array(out)


def _one_nearby(kin, seeds: list, lo, hi, rng, legs_only: bool) -> np.ndarray | None:
    """A seed with its actuators moved at random (a tenth of their range), assembled by the
    legs alone (``legs_only``) or by ``follow``; None where that fails."""
    act = kin.actuated
    x = np.array(seeds[rng.integers(len(seeds))], dtype=float)
    target = x.copy()
    target[act] = np.clip(
        x[act] + 0.1 * (hi - lo)[act] * rng.uniform(-1, 1, act.size), lo[act], hi[act]
    )
    if legs_only:
        return _by_legs(kin, x, target)
    y, _, ok = kin.follow(x, target, rng)
    return y if ok else None


def _by_legs(kin, x: np.ndarray, target: np.ndarray) -> np.ndarray | None:
    """``follow``'s closed-form part alone: the platform pose followed from ``x`` to the
    target's actuator values, and the legs' configuration there (None where it fails)."""
    act = kin.legs.actuators
    T = kin._follow_pose(*kin._here(x), x[act], target[act])
    return None if T is None else kin._legs_at(T, target)


@dataclass(frozen=True)
class Audit:
    """The boxes' verdicts against the exact meshes' over a set of configurations."""

    poses: int
    flagged: int  # the boxes said: two parts touch
    colliding: int  # the meshes said so
    missed: int  # the boxes said free where the meshes touch (must be 0)
    false_alarms: int  # the boxes flagged, the meshes are apart

    @property
    def false_alarm_share(self) -> float:
        return self.false_alarms / self.poses if self.poses else 0.0


def audit(analysis, bodies, data: dict, X: np.ndarray, mm: float) -> Audit:
    """Every pair of ``data`` tested with the boxes and with the exact meshes at each
    configuration of ``X`` (the meshes only where the pair's bodies' world boxes meet)."""
    model = CollisionModel(data)
    exact = ExactMeshes(list(bodies), mm)
    T = frames_at(analysis, X)
    flagged = model.first_contacts(np.stack([T[f] for f in model.frames], axis=1))
    pairs = [(data["parts"][i], data["parts"][j]) for i, j in data["pairs"]]
    counts = {"flagged": 0, "colliding": 0, "missed": 0, "false_alarms": 0}
    for row in range(len(X)):
        frames = {f: T[f][row] for f in model.frames}
        near = [p for p in pairs if _world_boxes_meet(exact, frames, *p)]
        touching = bool(exact.contacts(frames, near, first=True))
        counts["flagged"] += flagged[row] is not None
        counts["colliding"] += touching
        counts["missed"] += touching and flagged[row] is None
        counts["false_alarms"] += flagged[row] is not None and not touching
    return Audit(len(X), **counts)


def _world_boxes_meet(exact: ExactMeshes, frames, a: str, b: str) -> bool:
    """Whether the world bounding boxes of any body of ``a`` and of ``b`` overlap (from
    their triangles' bounds in their frames: never smaller than the bodies)."""

    def box(body):
        _, lo, hi = exact._triangles(body)
        corners = np.array(
            [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
        )
        T = exact._pose(frames, body)
        pts = corners @ T[:3, :3].T + T[:3, 3]
        return pts.min(axis=0), pts.max(axis=0)

    for x in exact.by_part.get(a, []):
        lo_x, hi_x = box(x)
        for y in exact.by_part.get(b, []):
            lo_y, hi_y = box(y)
            if np.all(np.minimum(hi_x, hi_y) > np.maximum(lo_x, lo_y)):
                return True
    return False
