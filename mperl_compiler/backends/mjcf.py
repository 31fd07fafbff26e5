"""MJCF backend: ``<module>.xml``, the robot for MuJoCo, closed loops included.

The bodies are ``tree.body_tree``'s (named as ``robot.frames()`` names the frames). What a
script can rely on: a site ``end_effector`` at the end-effector frame, a joint and a position
actuator per actuated parameter named as in ``robot.actuators`` (``R0.yaw``), the keyframe
``home`` (every joint, active and passive, at the home configuration, and the actuators'
targets there: started elsewhere, MuJoCo may close a loop in another assembly mode).

Choices (see the README):

- a loop's closure is an equality constraint between sites at the two arrivals' frames:
  ``connect`` where a ball joint meets (position), ``weld`` where a rigid part meets (pose);
  where a revolute joint meets (position and axis), the other arrival gets a closing hinge
  about the shared axis (``<frame>~turn``, unlimited) and is welded: exactly the six
  equations, none repeated (two connects along the axis would repeat one);
- a joint variable used twice (a Parallelogram's ``-pitch``, ``-yaw``) is a second hinge
  ``C.pitch~2`` held equal to the first by a ``<joint>`` equality: its kinematic equivalent;
- a passive joint that turns all the way round has no range (a hard stop at ±π would jam a
  loop there);
- a Cable is a slide leg between two ball joints (three hinges each), as the controller's
  kinematics has it: its length is a joint that pushes as well as pulls, so the settled pose
  is the one the lengths fix (a tendon only limits a length from above and would need the
  platform's weight to hold it taut);
- the printed parts are visual mesh geoms (``density="0"``, no contacts); each body's mass
  and inertia are its parts' (printed volume × PLA, spread over the mesh at model scale),
  1 g for a body with a joint and nothing printed; each motor is a box of its size and mass
  where its housing holds it (``parts`` modules: ``Bought``);
- position actuators: ``kp`` 200 N·m/rad (hinges) or 2000 N/m (slides), ``kv`` a tenth of
  that, over joints with armature 0.01 and damping 0.05 and a 0.5 ms implicit step: the light
  printed links settle (every joint still to 1e-10 rad/s) within 13 simulated seconds (stiffer
  slides, 20000 N/m, make a cable's 1 g moving bodies blow up at this step);
- equality constraints as stiff as MuJoCo allows at that step (``solref`` 1 ms, twice the
  step; ``solimp`` 0.9999): MuJoCo's constraints are soft, so under gravity the loops of a
  platform robot give by about 1e-7 m (without gravity they hold to 1e-14; the tests).
"""

from __future__ import annotations

import contextlib
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .tree import BodyTree, add_masses, body_tree, number, numbers, quaternion, split_scale

STL_UNITS = {"mm": 1.0, "cm": 0.1, "m": 0.001}
KP = {"hinge": 200.0, "slide": 2000.0}
KV_RATIO = 0.1
TIMESTEP = 0.0005
ARMATURE = 0.01
DAMPING = 0.05  # every joint: a cable leg's spin about itself would never stop


def _pose(element: ET.Element, M: np.ndarray) -> None:
    """``pos``/``quat`` of a rigid 4x4 (left out where they are the identity's)."""
    if np.any(np.abs(M[:3, 3]) > 0):
        element.set("pos", numbers(M[:3, 3]))
    if not np.allclose(M[:3, :3], np.eye(3), atol=0, rtol=0):
        element.set("quat", numbers(quaternion(M[:3, :3])))


def _limited(j) -> bool:
    """Whether a joint gets a range: not a loop's closing hinge, nor a passive joint that
    turns all the way round (the controller wraps its angle; a range of exactly 2π would be
    a hard stop at ±π in MuJoCo, jamming a loop there)."""
    if j.lo is None or j.hi is None or not np.isfinite([j.lo, j.hi]).all():
        return False
    full_turn = j.kind == "hinge" and j.hi - j.lo >= 2 * np.pi - 1e-9
    return not (full_turn and j.role != "actuated")


def mjcf(analysis, tree: BodyTree, per_mm: float) -> str:
    """The MJCF text of ``tree`` (masses and meshes already on its bodies)."""
    module = analysis.program.module
    root = ET.Element("mujoco", model=module)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true", inertiafromgeom="false")
    ET.SubElement(root, "option", timestep=number(TIMESTEP), integrator="implicitfast")
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "joint", armature=number(ARMATURE), damping=number(DAMPING))
    ET.SubElement(default, "geom", contype="0", conaffinity="0", density="0", group="2")
    ET.SubElement(default, "equality", solref="0.001 1", solimp="0.9999 0.9999 0.001 0.5 2")
    ET.SubElement(default, "site", size="0.01", group="3")
    meshes = _assets(ET.SubElement(root, "asset"), tree)
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", pos="0 0 5", dir="0 0 -1", directional="true")
    elements: dict[str | None, ET.Element] = {None: world}
    for body in tree.bodies:
        elements[body.name] = _body(elements[body.parent], body, meshes)
    ET.SubElement(elements[tree.end_effector], "site", name="end_effector")
    _sites(tree, elements)
    _equalities(root, tree)
    _actuators(root, tree)
    _keyframe(root, tree)
    source = Path(analysis.program.path).name.replace("--", "- -")  # "--" ends a comment
    root.insert(
        0,
        ET.Comment(
            f" {module}: generated by mperlc from {source}; load it with"
            " mujoco.MjModel.from_xml_path and start from the keyframe 'home' "
        ),
    )
    return xml_text(root)


def xml_text(root: ET.Element) -> str:
    """``root`` indented and serialised.  ElementTree does both recursively, a few Python
    frames per level of nesting, and MJCF nests every body in its parent: a long chain
    (a body per joint) would pass Python's recursion limit, so the limit is raised for the
    call to what the depth needs (Python 3.11+ grows no C stack for these frames)."""
    depth, level = 0, [(root, 1)]
    while level:
        element, d = level.pop()
        depth = max(depth, d)
        level.extend((child, d + 1) for child in element)
    with _recursion_room(4 * depth + 200):
        ET.indent(root, space="  ")
        return ET.tostring(root, encoding="unicode") + "\n"


@contextlib.contextmanager
def _recursion_room(frames: int):
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, frames))
    try:
        yield
    finally:
        sys.setrecursionlimit(old)


def _assets(asset: ET.Element, tree: BodyTree) -> dict[str, str]:
    """A ``mesh`` asset per STL (its scale: the STL unit); the assets' names by STL."""
    meshes: dict[str, str] = {}
    for body in tree.bodies:
        for part in body.meshes:
            if part["stl"] in meshes:
                continue
            scale, _ = split_scale(np.asarray(part["mesh_to_frame"], dtype=float))
            name = part["stl"].removeprefix("meshes/").removesuffix(".stl")
            meshes[part["stl"]] = name
            ET.SubElement(
                asset, "mesh", name=name, file=part["stl"], scale=numbers([scale] * 3, 12)
            )
    return meshes


def _body(parent: ET.Element, body, meshes: dict[str, str]) -> ET.Element:
    """One body: its pose, inertia, joint, meshes and motor boxes."""
    el = ET.SubElement(parent, "body", name=body.name)
    _pose(el, body.offset)
    if body.mass > 0:
        inertial = ET.SubElement(
            el, "inertial", pos=numbers(body.com, 9), mass=number(body.mass, 9)
        )
        J = body.inertia
        inertial.set(
            "fullinertia", numbers([J[0, 0], J[1, 1], J[2, 2], J[0, 1], J[0, 2], J[1, 2]], 9)
        )
    j = body.joint
    if j is not None:
        joint = ET.SubElement(el, "joint", name=j.name, type=j.kind, axis=numbers(j.axis))
        if _limited(j):
            joint.set("range", numbers([j.lo, j.hi]))
    for part in body.meshes:
        _, rigid = split_scale(np.asarray(part["mesh_to_frame"], dtype=float))
        geom = ET.SubElement(el, "geom", type="mesh", mesh=meshes[part["stl"]])
        geom.set("pos", numbers(rigid[:3, 3], 12))
        geom.set("quat", numbers(quaternion(rigid[:3, :3]), 12))
    for box in body.boxes:  # a bought motor (its mass is in the inertial above)
        pose = np.asarray(box["pose"], dtype=float)
        geom = ET.SubElement(el, "geom", type="box", size=numbers(np.array(box["size"]) / 2, 12))
        geom.set("pos", numbers(pose[:3, 3], 12))
        geom.set("quat", numbers(quaternion(pose[:3, :3]), 12))
        geom.set("rgba", "0.2 0.2 0.2 1")
    return el


def _sites(tree: BodyTree, elements: dict) -> None:
    """A site at each end of every closure (once per name)."""
    sited = set()
    for c in tree.closures:
        for name, body, origin in ((c.name_a, c.body_a, c.origin_a), (c.name_b, c.body_b, c.origin_b)):  # fmt: skip
            if name not in sited:
                sited.add(name)
                _pose(ET.SubElement(elements[body], "site", name=name), origin)


def _equalities(root: ET.Element, tree: BodyTree) -> None:
    """The loops' closures (connect or weld) and the coupled joints; none: no element."""
    equality = ET.SubElement(root, "equality")
    for c in tree.closures:
        ET.SubElement(
            equality, "connect" if c.kind == "position" else "weld", site1=c.name_a, site2=c.name_b
        )
    for j in tree.joints():
        if j.coupled_to is not None:
            ET.SubElement(
                equality,
                "joint",
                joint1=j.name,
                joint2=j.coupled_to,
                polycoef=f"0 {j.ratio:.12g} 0 0 0",
            )
    if not len(equality):
        root.remove(equality)


def _actuators(root: ET.Element, tree: BodyTree) -> None:
    actuator = ET.SubElement(root, "actuator")
    for j in tree.actuators:
        kp = KP[j.kind]
        ET.SubElement(
            actuator,
            "position",
            name=j.name,
            joint=j.name,
            kp=number(kp),
            kv=number(kp * KV_RATIO),
            ctrlrange=numbers([j.lo, j.hi]),
        )


def _keyframe(root: ET.Element, tree: BodyTree) -> None:
    keyframe = ET.SubElement(root, "keyframe")
    order = [el.get("name") for el in root.iter("joint") if el.get("type")]
    home = {j.name: j.home for j in tree.joints()}
    ET.SubElement(
        keyframe,
        "key",
        name="home",
        qpos=numbers([home[n] for n in order]),
        ctrl=numbers([j.home for j in tree.actuators]),
    )


def emit(analysis, files: dict, options: dict) -> dict[str, str]:
    """``{"<module>.xml": MJCF}``; ``files`` holds the meshes already built (their volumes
    give the masses)."""
    per_mm = STL_UNITS.get(str(options.get("units") or "mm"), 1.0)
    tree = body_tree(analysis)
    add_masses(tree, analysis.parts or [], files, per_mm, analysis.bought or [])
    return {f"{analysis.program.module}.xml": mjcf(analysis, tree, per_mm)}
