"""``"parts"`` in ``<module>.json`` and ``robot.frames()``: placing every STL in its frame at
home rebuilds ``<module>_assembly.stl``, triangle for triangle, for every example."""

from __future__ import annotations

import numpy as np
import pytest

from mperl_compiler.frontend import load

from .builds import (
    EXAMPLES,
    OTHERS,
    build,
    controller,
    report,
    source_path,
    stl_triangles,
    volume,
)


def _print_mm(stem: str) -> float:
    """Millimetres of the assembly STL per model metre (the source's print scale)."""
    program = load(str(source_path(stem)))
    return 1000.0 * float(program.options.get("scale") or 0.1)


@pytest.mark.parametrize("stem", EXAMPLES + OTHERS)
def test_parts_placed_by_frames_rebuild_the_assembly(stem):
    folder, data = build(stem), report(stem)
    robot = controller(stem).Robot()
    frames = robot.frames()
    placed = []
    for part in data["parts"]:
        M = np.asarray(part["mesh_to_frame"])
        assert M.shape == (4, 4) and np.allclose(M[3], (0, 0, 0, 1))
        tris = stl_triangles(folder / part["stl"])
        world = frames[part["frame"]] @ M
        placed.append(tris @ world[:3, :3].T + world[:3, 3])
    placed = np.concatenate(placed) * _print_mm(stem)
    assembly = stl_triangles(folder / f"{data['module']}_assembly.stl")
    assert placed.shape == assembly.shape
    # float32 STL coordinates: ~1e-4 mm at a metre of print
    assert np.max(np.abs(placed - assembly)) < 2e-3
    assert volume(placed) == pytest.approx(volume(assembly), rel=1e-6)
    assert np.allclose(placed.min(axis=(0, 1)), assembly.min(axis=(0, 1)), atol=2e-3)
    assert np.allclose(placed.max(axis=(0, 1)), assembly.max(axis=(0, 1)), atol=2e-3)


@pytest.mark.parametrize("stem", EXAMPLES)
def test_every_stl_is_placed_once(stem):
    """Each single-piece part's file and each piece of a multi-piece part has one entry."""
    folder, data = build(stem), report(stem)
    listed = [p["stl"] for p in data["parts"]]
    assert len(listed) == len(set(listed))
    files = {str(p.relative_to(folder)) for p in (folder / "meshes").rglob("*.stl")}
    multi = {p.split("/")[-1].rsplit(".", 2)[0] for p in listed if p.startswith("meshes/pieces/")}
    expected = {f for f in files if f.startswith("meshes/pieces/")} | {
        f for f in files if "/pieces/" not in f and f[len("meshes/") : -len(".stl")] not in multi
    }
    assert set(listed) == expected


def test_frames_follow_the_configuration():
    """``frames(q)`` at other actuator values: the end effector's output frame is the pose
    ``forward`` gives, the anchored frames stay put, and the state does not change."""
    robot = controller("dual_scara").Robot()
    before = robot.configuration
    q = {"R0.yaw": 0.9, "Arm2.R0.yaw": -0.9}
    frames = robot.frames(q)
    assert np.allclose(frames["R2:out"], robot.forward(q), atol=1e-12)
    assert np.allclose(frames["R0"], robot.frames()["R0"])
    # the tool's joint R2 sits where both arms' last beams end
    assert np.allclose(frames["B1:out"][:3, 3], frames["Arm2.B1:out"][:3, 3], atol=1e-9)
    assert robot.configuration == before
