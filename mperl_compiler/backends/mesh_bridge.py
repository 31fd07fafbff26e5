"""From the analysis to the mesh backend's part list: each component at its home pose."""

from __future__ import annotations

from pathlib import Path

from ..diagnostics import SourceError
from ..model.build import component_poses
from ..runtime.core import pose_matrix


def _flat(M) -> tuple:
    return tuple(tuple(float(v) for v in row) for row in M)


def part_specs(analysis):
    from .meshes import AnchorSpec, PartSpec

    program, model = analysis.program, analysis.model
    kin = analysis.kinematics()
    poses = component_poses(model, analysis.statics, analysis.home)
    source_dir = Path(program.path).resolve().parent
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
            )
        )
    anchors = [
        AnchorSpec(a.component, _flat(pose_matrix(a.position, a.rpy)))
        for a in program.anchors
        if a.component in set(model.components)
    ]
    return parts, anchors


def emit(analysis, options: dict) -> dict[str, bytes]:
    from .meshes import emit_meshes

    parts, anchors = part_specs(analysis)
    try:
        files = emit_meshes(analysis.program.module, parts, anchors, options)
    except SourceError as e:
        if e.span is None:  # attach the component's position (custom geometry problems)
            for part in parts:
                if part.name in e.message:
                    e.span = analysis.program.components[part.name].span
                    break
        raise
    # Warnings name their component first ("Arm2.B0: part ... is bigger than the bed"): point
    # them at the component's line.
    for text in files.warnings:
        name = text.split(":", 1)[0]
        component = analysis.program.components.get(name)
        analysis.warnings.append(
            SourceError(text, component.span if component else None, severity="warning")
        )
    return files
