"""Motor loads at compile time: part masses from the meshes, the drives from the hardware
table, and the loads at home (``mperlc check``) and over the workspace map (the build).

``loads_at_home(analysis, options)`` gives ``MODEL["loads"]`` for the controller's data (the
frames the parts move with, their masses and centres of mass, gravity, payload, the drives),
the loads at home for the report, and a warning per motor that cannot hold the robot at
home.  ``workspace_loads`` gives the figures at every reachable point of the map.  The
mechanics are ``runtime/statics.py`` (shared with the controller's ``motor_loads``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..diagnostics import SourceError
from ..runtime import hardware
from ..runtime.statics import MotorLoads

DEFAULT_GRAVITY = (0.0, 0.0, -9.81)


def mass_properties(solid) -> tuple[float, np.ndarray, float]:
    """Volume (mm³), centre of mass (mm) and surface area (mm²) of a closed manifold, from
    its triangles (the divergence theorem: signed tetrahedra from the origin)."""
    mesh = solid.to_mesh()
    v = np.asarray(mesh.vert_properties, dtype=float)[:, :3]
    t = np.asarray(mesh.tri_verts, dtype=np.int64).reshape(-1, 3)
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    vol = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    volume = float(vol.sum())
    centre = (vol[:, None] * (a + b + c) / 4.0).sum(0) / volume if volume > 0 else np.zeros(3)
    area = float(0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum())
    return volume, centre, area


def printed_mass(volume_mm3: float, area_mm2: float, infill: float) -> float:
    """kg of PLA: solid perimeters over the surface (area × wall, at most the whole part),
    the rest at the infill share."""
    volume = volume_mm3 * 1e-9
    shell = min(volume, area_mm2 * 1e-6 * hardware.PERIMETER)
    return hardware.PLA_DENSITY * (shell + infill * (volume - shell))


def _frames_and_masses(analysis, options: dict):
    """The component frames (runtime form) and ``[frame, x, y, z, kg]`` rows: every printed
    body at its centre of mass in the frame it moves with, the bought parts of a component
    at its first body's centre (its housing or bar)."""
    from ..backends.mesh_bridge import check_sizes, part_specs
    from ..backends.parts import PartContext
    from ..backends.parts import dimensions as dim

    parts, _ = part_specs(analysis)
    check_sizes(analysis, parts, options)  # before modelling a part a mistake made huge
    scale = float(options.get("scale") or dim.DEFAULT_SCALE)
    infill = float(options.get("infill", hardware.DEFAULT_INFILL))
    mm = scale * 1000.0
    # The parts ride on the component frames (each relative to its parent): a component's
    # input frame ``C`` and its output ``C:out``.
    tree = analysis.controller.component_frames
    index = {f.name: i for i, f in enumerate(tree)}

    def frame_of(name: str, end: str) -> int:
        return index[name if end == "in" else f"{name}:out"]

    rows: list[list[float]] = []
    # Legs of a parallel robot are the same part many times: their solids (not their
    # placements, which follow the home pose) are weighed once.  Building a part is cheap
    # (manifold3d is lazy); turning it into triangles is what costs.
    weighed: dict[tuple, tuple[float, np.ndarray, float]] = {}
    # A long chain repeats one part at one home pose: the whole answer of a component
    # equal in everything a part is built from (its home pose relative to its input
    # frame included) is reused, not rebuilt (building was most of a 1,000-part chain).
    found: dict[tuple, list] = {}
    for spec in parts:
        motor = _motor(spec, options)
        key = (
            spec.kind,
            tuple(sorted(spec.statics.items())),
            tuple(sorted(spec.bounds.items())),
            # a slide's rail spans its travel and home: its solid depends on home
            tuple(sorted(spec.dynamics.items())) if _home_shaped(spec.kind) else (),
            spec.flag,
            spec.axis,
            spec.axis_vector,
            spec.geometry,
            spec.anchored,
            bool(spec.before),
            motor.name,
        )
        same = (key, tuple(sorted(spec.dynamics.items())), _relative(spec))
        if same not in found:
            ctx = PartContext(scale=scale, motor=motor)
            found[same] = _weigh(spec, ctx, infill, weighed, key)
        for end, point, kg in found[same]:
            rows.append([frame_of(spec.name, end), *(point[:3] / mm), kg])
    return _subtree(tree, rows)


def _relative(spec) -> tuple:
    """The output frame in the input frame at home and the ends' offsets (rounded): what a
    part's shape follows beyond its parameters."""
    from ..backends.parts import local_out

    out = np.asarray(local_out(spec), dtype=float).ravel()
    ends = np.asarray(spec.ends, dtype=float).ravel()  # (a Link's ends moved by the stacking)
    return tuple(np.round(np.concatenate([out, ends]), 12).tolist())


def _subtree(tree, rows: list[list[float]]) -> tuple[list[dict], list[list[float]]]:
    """The frames of ``tree`` that carry a part of ``rows`` and their ancestors (parents
    first, each relative to its parent), and ``rows`` with their frame indices renumbered
    to that list."""
    keep: set[int] = set()
    for row in rows:
        i = int(row[0])
        while i >= 0 and i not in keep:
            keep.add(i)
            i = tree[i].parent if tree[i].parent is not None else -1
    order = sorted(keep)
    new = {old: k for k, old in enumerate(order)}
    frames = []
    for i in order:
        d = tree[i].to_dict()
        d["parent"] = new.get(d.get("parent", -1), -1)
        frames.append(d)
    return frames, [[new[int(r[0])], *r[1:]] for r in rows]


def _home_shaped(kind_name: str) -> bool:
    """Whether a part of this kind has a solid that depends on the home configuration."""
    from ..kinds import kind_of

    kind = kind_of(kind_name)
    return kind is not None and kind.part_depends_on_home


def _weigh(spec, ctx, infill: float, weighed: dict, key: tuple) -> list:
    """A component's masses: (frame end, centre in that frame in mm, kg) per body, its
    bought parts with its first body (at the joint where it has none); ``weighed`` holds
    the mass properties of solids already weighed, by ``key`` and body."""
    from ..backends.parts import as_matrix, build_part, load_geometry, local_out

    part = build_part(spec, ctx)
    if spec.geometry:
        body = load_geometry(spec.geometry, None, spec.name)
        part = type(part)([body], dict(part.hardware) if part else {}, [])
    if part is None:
        return []
    out_mm = as_matrix(local_out(spec)).copy()
    out_mm[:3, 3] *= ctx.mm
    to_out = np.linalg.inv(out_mm)
    bought = sum(hardware.item_mass(item) * n for item, n in part.hardware.items())
    origin = np.array([0.0, 0.0, 0.0, 1.0])
    found: list[tuple[str, np.ndarray, float]] = []
    if not part.bodies:  # a bare hinge: its bolt at the joint
        found.append(("in", origin, bought))
    for k, body in enumerate(part.bodies):
        if (key, k) not in weighed:
            weighed[(key, k)] = mass_properties(body.solid)
        volume, centre, area = weighed[(key, k)]
        kg = printed_mass(volume, area, infill) + (bought if k == 0 else 0.0)
        at = body.placement @ np.append(centre, 1.0)  # mm, in the input frame at home
        if body.moves_with == "out":
            found.append(("out", to_out @ at, kg))
        elif body.moves_with:  # turned by the component's own joints (a parallelogram's
            # rods, a universal's cross): a two-force piece, half its weight at either end
            found += [("in", origin, kg / 2), ("out", origin, kg / 2)]
        else:
            found.append(("in", at, kg))
    return found


def _motor(spec, options: dict):
    """The motor a component's part is built around: ``motors`` per component, ``motor``
    for all, else the hardware table's default for its kind."""
    from ..backends.parts import dimensions as dim

    name = (options.get("motors") or {}).get(spec.name) or options.get("motor")
    if name is None:
        from ..backends.meshes import kind_motor

        name = kind_motor(spec.kind)
    return dim.motor_named(str(name)) or dim.BYJ48


def drives(analysis, options: dict) -> list[dict]:
    """Per actuator, in the order of the actuators: its node kind, motor and rated value."""
    out = []
    by_name = {n.name: n for n in analysis.nodes}
    for name in analysis.model.actuators:
        node = by_name[name]
        component = analysis.program.components[name.rsplit(".", 1)[0]]
        motor = (options.get("motors") or {}).get(component.name) or options.get("motor")
        motor = None if motor is None else _motor_key(str(motor))
        train = hardware.drive_train(node.kind, motor)
        out.append(
            {
                "name": name,
                "kind": node.kind,
                "motor": train.motor.name,
                "rated": train.rated,
                "unit": train.unit,
            }
        )
    return out


def _motor_key(name: str) -> str:
    return name.lower().replace("-", "").replace(" ", "").replace("_", "")


#: Motor loads are worked out for robots of at most this many components (past it the
#: summary says they were not).  The loads are linear in the robot's size (the frames'
#: tree: ``benchmarks/bench_statics.py``, about 0.5 ms a part), so this is a time budget,
#: not a limit of the method: no printable robot has more, and the 1,000-joint chain's
#: ``mperlc check`` (2,000 components, issue 14's 2 s) is kept from paying ~0.7 s for them.
MAX_WEIGHED_COMPONENTS = 1000


@dataclass(frozen=True)
class HomeLoads:
    """``MODEL["loads"]``, the report's ``motor_loads`` at home, and the warnings."""

    data: dict
    report: dict
    warnings: tuple[SourceError, ...]


def loads_at_home(analysis, options: dict) -> HomeLoads | None:
    """The motors' loads at home (None for a robot past ``MAX_WEIGHED_COMPONENTS``) and a
    warning per motor that cannot hold the robot there."""
    if len(analysis.model.components) > MAX_WEIGHED_COMPONENTS:
        return None
    frames, masses = _frames_and_masses(analysis, options)
    gravity = [float(g) for g in options.get("gravity", DEFAULT_GRAVITY)]
    payload = float(options.get("payload", 0.0))
    data = {
        "frames": frames,
        "masses": masses,
        "gravity": gravity,
        "payload": payload,
        "scale": float(options.get("scale") or 0.1),
        "drives": drives(analysis, options),
    }
    home = MotorLoads(analysis.kinematics(), data).report(analysis.home)
    report = {
        "payload": payload,
        "gravity": gravity,
        "mass": float(sum(m[4] for m in masses)),
        "drives": data["drives"],
        "home": home,
    }
    drive_of = {d["name"]: d for d in data["drives"]}
    warnings = tuple(
        SourceError(
            f"the motor of {name} cannot hold the robot at home: it must deliver"
            f" {_value(load)}, {load['share']:.1f} times its rated {_rated(load)}"
            f" ({_drive(drive_of[name])}); see docs/hardware.md (motor loads)",
            analysis.program.components[name.rsplit(".", 1)[0]].span,
            severity="warning",
        )
        for name, load in home.items()
        if load["share"] > 1.0
    )
    return HomeLoads(data, report, warnings)


def _loads_per_point(statics: MotorLoads, configurations: list) -> list:
    """``statics.loads`` at each configuration (None where None), batched (``batch_loads``)."""
    from .batch_loads import loads_many

    reached = [x for x in configurations if x is not None]
    loads = iter(loads_many(statics, np.array(reached).reshape(len(reached), statics.kin.n)))
    return [None if x is None else [float(v) for v in next(loads)] for x in configurations]


def workspace_loads(
    analysis, points: list, configurations: list
) -> tuple[dict, tuple[SourceError, ...]]:
    """The loads at every reachable point of the map (``None`` where unreached), the share of
    those points where each motor is overloaded and the worst (the report's
    ``motor_loads["workspace"]``); a warning per motor that is overloaded somewhere."""
    statics = MotorLoads(analysis.kinematics(), analysis.runtime["loads"])
    names = list(analysis.model.actuators)
    per_point = _loads_per_point(statics, configurations)
    reached = np.array([p for p in per_point if p is not None]).reshape(-1, len(names))
    summary = _overloads(names, analysis.motor_loads["drives"], reached)
    workspace = {
        "points": [[float(v) for v in p] for p in points],
        "loads": per_point,
        "actuators": names,
        "summary": summary,
    }
    home = analysis.motor_loads["home"]
    warnings = tuple(
        _overloaded_somewhere(analysis, name, s, home[name])
        for name, s in summary.items()
        if s["overloaded_share"] > 0 and home[name]["share"] <= 1.0
    )
    return workspace, warnings


def _overloads(names: list[str], drives_: list[dict], reached: np.ndarray) -> dict:
    """Per motor: the share of reached points where it is overloaded, and the worst."""
    if not reached.size:
        return {}
    rated = np.array([d["rated"] for d in drives_])
    summary = {}
    for k, name in enumerate(names):
        shares = np.abs(reached[:, k]) / rated[k]
        worst = int(np.argmax(shares))
        summary[name] = {
            "overloaded_share": float(np.mean(shares > 1.0)),
            "worst_load": float(reached[worst, k]),
            "worst_share": float(shares[worst]),
        }
    return summary


def _overloaded_somewhere(analysis, name: str, s: dict, home: dict) -> SourceError:
    component = analysis.program.components[name.rsplit(".", 1)[0]]
    unit = home["unit"]
    return SourceError(
        f"the motor of {name} cannot hold the robot at"
        f" {100 * s['overloaded_share']:.0f} % of the mapped reachable points (worst"
        f" {abs(s['worst_load']):.3g} {unit}, {s['worst_share']:.1f} times its rated"
        f" {home['rated']:.3g} {unit})",
        component.span,
        severity="warning",
    )


def summary_line(analysis) -> str:
    """``mperlc check``'s line on the motors: each one's load at home against its rating."""
    loads = analysis.motor_loads
    if loads is None:
        if len(analysis.model.components) > MAX_WEIGHED_COMPONENTS:
            return f"  motors: loads not worked out (more than {MAX_WEIGHED_COMPONENTS} components)"
        return ""
    home = loads["home"]
    weak = [n for n, v in home.items() if v["share"] > 1.0]
    each = ", ".join(
        f"{n} {abs(v['load']):.3g}/{v['rated']:.3g} {v['unit']}" for n, v in home.items()
    )
    verdict = "the motors hold it at home" if not weak else _what_to_do(loads, weak)
    g = ", ".join(f"{v:g}" for v in loads["gravity"])
    return (
        f"  motor loads at home (parts {loads['mass']:.3g} kg, payload {loads['payload']:g} kg,"
        f" gravity ({g})): {each or '-'}; {verdict}"
    )


def _what_to_do(loads: dict, weak: list[str]) -> str:
    """The plain verdict where motors are overloaded at home, and what would help: the
    strongest drive of the hardware table, where its rating covers today's load (it is
    heavier, so check again), else a smaller print or a lighter payload."""
    home, kinds = loads["home"], {d["name"]: d["kind"] for d in loads["drives"]}
    said = ", ".join(f"{n} needs {home[n]['share']:.1f} times its rating" for n in weak)
    strongest = {
        n: max(
            (hardware.drive_train(kinds[n], key) for key in hardware.MOTORS),
            key=lambda t: t.rated,
        )
        for n in weak
    }
    fits = [n for n in weak if strongest[n].rated >= abs(home[n]["load"])]
    advice = _advice(fits, [n for n in weak if n not in fits], strongest)
    return f"the motors do NOT hold it: {said}; " + "; ".join(advice)


def _advice(fits: list[str], beyond: list[str], strongest: dict) -> list[str]:
    """What to do: a stronger drive for the motors one would hold, a smaller print or a
    lighter load for the others."""
    advice = []
    if fits:
        keys = sorted({strongest[n].motor.key for n in fits})
        advice.append(
            f"give {', '.join(fits)} a stronger drive (Settings(motor="
            f'"{keys[0]}") or motors={{...}}; it is heavier: check again)'
        )
    if beyond:
        advice.append(
            f"{', '.join(beyond)}: no motor of the table holds that; print smaller"
            " (Settings(scale=...)), lighten the payload or the arm"
        )
    return advice


def _value(load: dict) -> str:
    return f"{abs(load['load']):.3g} {load['unit']}"


def _rated(load: dict) -> str:
    return f"{load['rated']:.3g} {load['unit']}"


def _drive(drive: dict) -> str:
    return f"{drive['motor']}, {drive['kind'].replace('_', ' ')}"
