"""From the analysis to the mesh backend's part list: each component at its home pose."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..analysis.collision import PlacedBody
from ..diagnostics import SourceError, Span
from ..model.build import component_poses
from ..runtime.se3 import pose_matrix


def _flat(M) -> tuple:
    return tuple(tuple(float(v) for v in row) for row in M)


def part_specs(analysis):
    from .meshes import AnchorSpec, PartSpec

    program, model = analysis.program, analysis.model
    kin = analysis.kinematics()
    poses = component_poses(model, analysis.statics, analysis.home)
    source_dir = Path(program.path).resolve().parent
    before: dict[str, list[str]] = {}
    for u, v in analysis.robot_edges():
        if not u.startswith("@anchor"):
            before.setdefault(v, []).append(u)
    anchored = {a.component for a in program.anchors}
    parts = []
    for name in model.components:
        c = program.components[name]
        T_in, T_out = poses[name]
        geometry = c.geometry
        if geometry is not None and not Path(geometry).is_absolute():
            geometry = str(source_dir / geometry)
        parts.append(
            PartSpec(
                name=name,
                kind=c.kind,
                statics={
                    p.local: float(analysis.statics[p.name]) for p in c.params if not p.dynamic
                },
                dynamics={
                    p.local: float(analysis.home[kin.index[p.name]]) for p in c.params if p.dynamic
                },
                flag=c.attrs.get("flag"),
                axis=c.attrs.get("axis"),
                geometry=geometry,
                world_in=_flat(T_in),
                world_out=_flat(T_out),
                bounds={p.local: (float(p.lo), float(p.hi)) for p in c.params if p.dynamic},
                before=tuple(before.get(name, ())),
                anchored=name in anchored,
                axis_vector=c.attrs.get("axis_vector"),  # type: ignore[arg-type]
            )
        )
    anchors = [
        AnchorSpec(a.component, _flat(pose_matrix(a.position, a.rpy)))
        for a in program.anchors
        if a.component in set(model.components)
    ]
    return parts, anchors


# Beyond this many print beds a part is a mistake in the source (metres typed as millimetres,
# a huge scale), not something to model: building its bolt holes alone would take minutes.
TOO_BIG_BEDS = 8


def check_sizes(analysis, parts, options: dict) -> None:
    """SourceError at the first part longer than ``TOO_BIG_BEDS`` print beds."""
    from .parts import UNPRINTED_SPAN
    from .parts import dimensions as dim

    scale = options.get("scale") or dim.DEFAULT_SCALE
    bed = max(options.get("bed") or dim.DEFAULT_BED)
    for part in parts:
        c = analysis.program.components[part.name]
        metres = [0.0]
        metres += [
            abs(v)
            for p in c.params
            if p.unit == "m" and not p.dynamic
            for v in [analysis.statics[p.name]]
        ]
        if part.kind not in UNPRINTED_SPAN:  # the printed part spans its ends
            T_in, T_out = np.array(part.world_in), np.array(part.world_out)
            metres.append(float(np.linalg.norm(T_out[:3, 3] - T_in[:3, 3])))
            metres += [max(abs(p.lo), abs(p.hi)) for p in c.params if p.unit == "m" and p.dynamic]
        size = max(metres) * 1000.0 * float(scale)
        if not np.isfinite(size) or size > TOO_BIG_BEDS * bed:
            raise SourceError(
                f"{part.name} would print {size:.0f} mm long at scale {float(scale):g}, more than"
                f" {TOO_BIG_BEDS} print beds ({bed:g} mm); lengths are in metres — check the"
                " numbers, or lower the scale with Settings(scale=...) or --scale",
                c.span,
            )


def preflight(analysis, options: dict) -> None:
    """The mesh backend's checks that write nothing, for ``mperlc check`` (and ``build``,
    before the slow stages): every part's size against the print bed, every ``geometry=``
    file found, readable and a printable solid.  Raises SourceError at the component."""
    from types import SimpleNamespace

    from .parts import load_geometry

    program, model = analysis.program, analysis.model
    poses = component_poses(model, analysis.statics, analysis.home)
    # What the size check reads of a part, without building the parts' specifications.
    parts = [
        SimpleNamespace(
            name=name,
            kind=program.components[name].kind,
            world_in=poses[name][0],
            world_out=poses[name][1],
            geometry=program.components[name].geometry,  # as written, for the message
        )
        for name in model.components
    ]
    check_sizes(analysis, parts, options)
    source_dir = str(Path(program.path).resolve().parent)
    for part in parts:
        if part.geometry:
            try:
                load_geometry(part.geometry, source_dir, part.name)
            except SourceError as e:
                e.span = e.span or program.components[part.name].span
                raise


def home_frames(analysis) -> dict[str, np.ndarray]:
    """Every component frame's world pose at home (``model/frames.py`` names them)."""
    from ..runtime.frames import KinematicFrame
    from ..runtime.robot import component_poses

    data = analysis.runtime["component_frames"]
    frames = [KinematicFrame(f, len(analysis.home)) for f in data]
    return component_poses(frames, data, np.asarray(analysis.home, dtype=float))


def frame_name(component: str, moves_with: str) -> str:
    """The name ``robot.frames()`` gives the frame a piece of ``component`` moves with."""
    return component + {"": "", "out": ":out"}.get(moves_with, f":{moves_with}")


def bodies_in_frames(files, frames_home: dict[str, np.ndarray], mm: float) -> list[PlacedBody]:
    """The mesh backend's placed bodies (``MeshFiles.placed``, world mm at home) in their
    frames (``MeshFiles.placed_frames``)."""
    out = []
    for (part, _, solid), (component, moves_with) in zip(files.placed, files.placed_frames):
        frame = frame_name(component, moves_with)
        if frame not in frames_home:
            frame = f"{component}:out"
        T = np.array(frames_home[frame], dtype=float)
        T[:3, 3] *= mm
        out.append(PlacedBody(part, component, frame, solid.transform(np.linalg.inv(T)[:3, :])))
    return out


def placements(frames: dict[str, np.ndarray], written, mm: float) -> list[dict]:
    """``<module>.json``'s ``"parts"``: per STL its frame and the 4x4 from STL units to that
    frame in model metres (the inverse of the print scale, ``mm`` per metre, included)."""
    to_metres = np.diag([1.0 / mm] * 3 + [1.0])
    out = []
    for p in written:
        frame = frame_name(p.component, p.moves_with)
        if frame not in frames:  # a piece of a kind without that stage: its output frame
            frame = f"{p.component}:out"
        M = np.linalg.inv(frames[frame]) @ to_metres @ p.stl_to_world
        M[3] = (0.0, 0.0, 0.0, 1.0)
        out.append({"stl": p.stl, "frame": frame, "mesh_to_frame": np.round(M, 12).tolist()})
    return out


def bought_placements(frames: dict[str, np.ndarray], bought, mm: float) -> list[dict]:
    """The motors as boxes: ``{"item", "mass" (kg), "size" (model metres), "frame", "pose"
    (4x4 of the box's centre in that frame, model metres)}``."""
    out = []
    for item, component, world_mm in bought:
        frame = frame_name(component, item.moves_with)
        world = np.array(world_mm, dtype=float)
        world[:3, 3] /= mm
        pose = np.linalg.inv(frames[frame]) @ world
        size = [float(s) / mm for s in item.size]
        out.append(
            {"item": item.item, "mass": item.mass, "size": size, "frame": frame, "pose": pose}
        )
    return out


@dataclass(frozen=True)
class MeshOutput:
    """The mesh backend's files, where each STL and motor goes, and its warnings."""

    files: dict
    parts: list[dict]
    bought: list[dict]
    warnings: tuple[SourceError, ...]
    frames: dict | None = None  # every component frame at home (the page reuses them)
    bodies: tuple = ()  # every printed body in its frame (analysis/collision.PlacedBody)


def _at_component(error: SourceError, spans: dict[str, Span]) -> SourceError:
    """``error`` at its component's line where it has no position: the mesh backend names
    the component first (``"Arm2.B0: part ..."``, ``"Arm2.B0: geometry file ..."``)."""
    if error.span is None:
        error.span = spans.get(error.message.split(":", 1)[0])
    return error


def emit(analysis, options: dict) -> MeshOutput:
    from .meshes import emit_meshes
    from .parts import dimensions as dim

    parts, anchors = part_specs(analysis)
    check_sizes(analysis, parts, options)
    spans = {name: c.span for name, c in analysis.program.components.items()}
    try:
        files = emit_meshes(analysis.program.module, parts, anchors, options)
    except SourceError as e:
        raise _at_component(e, spans) from None
    frames = home_frames(analysis)  # every component frame at home, evaluated once
    mm = 1000.0 * float(options.get("scale") or dim.DEFAULT_SCALE)
    warnings = tuple(
        _at_component(SourceError(text, None, severity="warning"), spans) for text in files.warnings
    )
    return MeshOutput(
        {**files, **_assembly_picture(analysis.program.module, parts, files)},
        placements(frames, files.placements, mm),
        bought_placements(frames, files.bought, mm),
        warnings,
        frames=frames,
        bodies=tuple(bodies_in_frames(files, frames, mm)),
    )


def _assembly_picture(module: str, parts, files) -> dict[str, bytes]:
    """``<module>_assembly.png``: the parts at home along the main hinge axis and across."""
    from .assembly_picture import main_axis, render
    from .parts.stack import hinge_axis, stacking

    axes = [hinge_axis(s) for s in parts if stacking(s) == "hinge"]
    if not files.placed:
        return {}
    return {f"{module}_assembly.png": render(files.placed, main_axis(axes), module)}
