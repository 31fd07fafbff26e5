"""Page backend: ``<module>.html``, the offline 3-D page of the robot.

One self-contained file (no network at view time): the bundled script (``page_assets/
page.min.js``, three.js included, built from ``web/`` by ``npm run build``) and one JSON block
with everything it shows:

- ``model``: the controller's model, the same dict the controller backend writes as ``MODEL``
  (variables, frames, closures, the component frames, home), so the page's kinematics are the
  controller's: frames evaluated from their constant matrices and joint motions, the passive
  joints solved by Newton from the current state (``web/src/kinematics.js``);
- ``parts``: one entry per STL of ``<module>.json``'s ``"parts"`` (its frame and
  ``mesh_to_frame``), with the index of its mesh and a colour by component kind;
- ``meshes``: each distinct STL once, indexed, its vertices quantised to 16 bits over its box;
- ``motors`` (the bought motors as boxes), ``cables`` (strings drawn between two frames), and
  the workspace and singularity map of the report.
"""

from __future__ import annotations

import base64
import hashlib
import json
import math
from pathlib import Path, PurePath

import numpy as np

from ..kinds import kind_of
from ..resources import VERSION
from ..templating import render

ASSETS = Path(__file__).resolve().parent / "page_assets"

BASE_COLOUR = "#8d939c"  # base plates (each kind's own colour is ``ComponentKind.colour``)


def _pulls_only(kind_name: str) -> bool:
    """A cable's kind (drawn as a string from its spool to its end, not as a part)."""
    kind = kind_of(kind_name)
    return kind is not None and kind.pulls_only


# Of the controller's model, what the page runs on.
MODEL_KEYS = (
    "variables",
    "frames",
    "closures",
    "end_effector",
    "component_frames",
    "home",
    "tolerance",
    "redundant_actuation",
)


def stl_triangles(content: bytes) -> np.ndarray:
    """The triangles ``(T, 3, 3)`` of a binary STL (what the mesh backend writes)."""
    count = int.from_bytes(content[80:84], "little")
    if len(content) != 84 + 50 * count:  # an ASCII STL (a user's geometry, copied as is)
        import io

        import trimesh

        mesh = trimesh.load(io.BytesIO(content), file_type="stl", force="mesh")
        return np.asarray(mesh.triangles, dtype=np.float64)
    record = np.dtype([("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attr", "<u2")])
    return np.frombuffer(content, dtype=record, count=count, offset=84)["vertices"].astype(float)


def mesh_data(triangles: np.ndarray) -> dict:
    """One mesh for the page: shared vertices quantised to 16 bits over its box (a 100 mm
    part to 2 µm; a quarter of the STL's size, which matters for a robot of many parts)."""
    corners = triangles.reshape(-1, 3)
    if corners.size == 0:
        corners = np.zeros((3, 3))
    lo, hi = corners.min(0), corners.max(0)
    size = np.where(hi > lo, hi - lo, 1.0)
    quantised = np.round((corners - lo) / size * 65535).astype("<u2")
    vertices, index = np.unique(quantised, axis=0, return_inverse=True)
    index = index.reshape(-1)
    wide = len(vertices) > 65535
    return {
        "lo": lo.tolist(),
        "hi": (lo + size).tolist(),
        "vertices": base64.b64encode(vertices.astype("<u2").tobytes()).decode("ascii"),
        "indices": base64.b64encode(index.astype("<u4" if wide else "<u2").tobytes()).decode(
            "ascii"
        ),
        "wide": wide,
    }


def page_data(analysis, files: dict) -> dict:
    """Everything the page shows, as plain data (see the module docstring)."""
    program = analysis.program
    full = analysis.runtime  # the MODEL the controller is written with
    model = {k: full[k] for k in MODEL_KEYS if k in full}
    parts, meshes = _parts(analysis, files)
    motors = [
        {"frame": b["frame"], "size": b["size"], "pose": np.asarray(b["pose"]).tolist()}
        for b in analysis.bought or []
    ]
    centre, scale, floor = _extent(analysis, model)
    smap = analysis.singularity_map
    return {
        "module": program.module,
        "source": PurePath(program.path).name,
        "model": model,
        "parts": parts,
        "meshes": meshes,
        "motors": motors,
        "cables": _cables(analysis, model),
        "centre": centre,
        "scale": scale,
        "floor": floor,
        "singularity_map": None
        if smap is None
        else {k: smap[k] for k in ("points", "msv", "threshold") if k in smap},
    }


def _parts(analysis, files: dict) -> tuple[list[dict], list[dict]]:
    """The printed parts (mesh, frame, placement, colour) and their meshes, each shape once
    (the same part in another leg shares its mesh)."""
    components = analysis.program.components
    meshes: list[dict] = []
    seen: dict[str, int] = {}
    parts = []
    for p in analysis.parts or []:
        content = files.get(p["stl"])
        if content is None:
            continue
        key = hashlib.sha1(content[80:]).hexdigest()
        if key not in seen:
            seen[key] = len(meshes)
            meshes.append(mesh_data(stl_triangles(content)))
        component = p["frame"].split(":", 1)[0]
        kind = kind_of(components[component].kind) if component in components else None
        base = p["stl"].endswith(".base.stl")
        parts.append(
            {
                "mesh": seen[key],
                "frame": p["frame"],
                "mesh_to_frame": p["mesh_to_frame"],
                "colour": BASE_COLOUR if base or kind is None else kind.colour,
            }
        )
    return parts, meshes


def _cables(analysis, model: dict) -> list[list[str]]:
    """The cables, as the pairs of frames each runs between (its input and output)."""
    names = {f["name"] for f in model["component_frames"]}
    components = analysis.program.components
    return [
        [c, f"{c}:out"]
        for c in analysis.model.components
        if _pulls_only(components[c].kind) and c in names and f"{c}:out" in names
    ]


def _extent(analysis, model: dict) -> tuple[list[float], float, float]:
    """Where the camera looks (the middle of the frames at home), how big the robot is, and
    the height of the floor grid (the lowest frame)."""
    from .mesh_bridge import home_frames

    # The mesh backend's (build), evaluated once; evaluated here only without it.
    frames = analysis.home_frames if analysis.home_frames is not None else home_frames(analysis)
    points = np.array([T[:3, 3] for T in frames.values()] or [np.zeros(3)])
    lo, hi = points.min(0), points.max(0)
    scale = float(np.max(hi - lo)) if points.size else 1.0
    if not math.isfinite(scale) or scale <= 0:
        scale = 1.0
    return ((lo + hi) / 2).tolist(), scale, float(lo[2])


def _finite(value):
    """JSON has no infinity: an unbounded limit becomes a huge number."""
    if isinstance(value, float) and not math.isfinite(value):
        return math.copysign(1e300, value) if not math.isnan(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def script() -> str:
    """The bundled script, safe inside ``<script>``."""
    text = (ASSETS / "page.min.js").read_text("utf-8")
    return text.replace("</script", "<\\/script")


def emit(analysis, files: dict) -> dict[str, str]:
    """``<module>.html``; ``files`` are the outputs so far (the meshes are read from them)."""
    data = json.dumps(_finite(page_data(analysis, files)), separators=(",", ":"), allow_nan=False)
    data = data.replace("<", "\\u003c")  # nothing in it can close the script element
    module = analysis.program.module
    html = render(
        "page.html.j2",
        module=module,
        version=VERSION,
        data=data,
        script=script(),
    )
    return {f"{module}.html": html}
