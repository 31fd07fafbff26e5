"""``<module>.urdf``: written exactly for the robots whose graph is a tree; every one loads in
pinocchio and in yourdfpy, whose forward kinematics agrees with the controller's
``forward`` to 1e-9 on 200 random configurations."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.frontend import load

from .builds import EXAMPLES, OTHERS, build, controller, report, source_path


def _is_tree(data: dict) -> bool:
    """Every component reached by exactly one edge (from an anchor or another component)."""
    indegree = Counter(b for _, b in data["graph"]["edges"])
    components = [v["name"] for v in data["graph"]["vertices"] if v["kind"] != "Anchor"]
    return all(indegree[c] == 1 for c in components)


# (chosen by the analysis, which is quick; the JSON's graph says the same: the next test)
TREES = [s for s in EXAMPLES if not pipeline.analyse(load(str(source_path(s)))).model.closures]


def test_some_examples_are_trees():
    assert {"arm6", "single_scara"} <= set(TREES)


@pytest.mark.parametrize("source", EXAMPLES + OTHERS)
def test_urdf_only_for_trees(source):
    data = report(source)
    written = (build(source) / f"{data['module']}.urdf").exists()
    assert written == _is_tree(data)


def _configurations(robot, count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield {n: float(rng.uniform(*robot.limits[n])) for n in robot.actuators}


@pytest.mark.parametrize("stem", TREES)
def test_pinocchio_agrees_with_forward(stem):
    pin = pytest.importorskip("pinocchio")
    data = report(stem)
    robot = controller(stem).Robot()
    model = pin.buildModelFromUrdf(str(build(stem) / f"{data['module']}.urdf"))
    pdata = model.createData()
    frame = model.getFrameId("end_effector")
    assert set(robot.actuators) <= set(model.names)
    state = robot.state
    worst = 0.0
    for q in _configurations(robot, 200, seed=3):
        x = pin.neutral(model)
        for i in range(1, model.njoints):
            name = model.names[i]
            assert model.joints[i].nq == 1
            x[model.joints[i].idx_q] = q.get(name, state.get(name, 0.0))
        pin.framesForwardKinematics(model, pdata, x)
        T = pdata.oMf[frame].homogeneous
        worst = max(worst, float(np.max(np.abs(T - robot.forward(q)))))
    assert worst <= 1e-9


@pytest.mark.parametrize("stem", TREES)
def test_yourdfpy_agrees_with_forward(stem):
    yourdfpy = pytest.importorskip("yourdfpy")
    data = report(stem)
    robot = controller(stem).Robot()
    urdf = yourdfpy.URDF.load(
        str(build(stem) / f"{data['module']}.urdf"),
        load_meshes=False,
        build_collision_scene_graph=False,
    )
    assert set(robot.actuators) <= set(urdf.actuated_joint_names)
    worst = 0.0
    for q in _configurations(robot, 200, seed=4):
        urdf.update_cfg(q)
        T = urdf.get_transform("end_effector", "world")
        worst = max(worst, float(np.max(np.abs(T - robot.forward(q)))))
    assert worst <= 1e-9


@pytest.mark.parametrize("stem", TREES)
def test_urdf_meshes_and_inertias(stem):
    """Every link with a printed part has its meshes (visual and collision, files that
    exist) and a positive mass with a positive-definite inertia."""
    import xml.etree.ElementTree as ET

    folder = build(stem)
    root = ET.parse(folder / f"{report(stem)['module']}.urdf").getroot()
    placed = {p["frame"] for p in report(stem)["parts"]}
    for link in root.iter("link"):
        meshes = [m.get("filename") for m in link.iter("mesh")]
        assert (link.get("name") in placed) == bool(meshes)
        for filename in meshes:
            assert (folder / filename).is_file()
        inertial = link.find("inertial")
        if meshes:
            assert float(inertial.find("mass").get("value")) > 0
            i = inertial.find("inertia").attrib
            J = np.array(
                [
                    [i["ixx"], i["ixy"], i["ixz"]],
                    [i["ixy"], i["iyy"], i["iyz"]],
                    [i["ixz"], i["iyz"], i["izz"]],
                ],
                dtype=float,
            )
            assert np.all(np.linalg.eigvalsh(J) > 0)
