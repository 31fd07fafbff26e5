"""``<module>.xml`` in MuJoCo: every example (and robots outside them) loads headless, starts
at home in our assembly mode, settles where the motors are sent, and there agrees with the
controller's ``forward`` and ``frames``; the loops stay closed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from .builds import EXAMPLES, OTHERS, build, controller, report

mujoco = pytest.importorskip("mujoco")


def _model(source: str):
    data = report(source)
    model = mujoco.MjModel.from_xml_path(str(build(source) / f"{data['module']}.xml"))
    return model, mujoco.MjData(model), data


def _rotation_angle(Ra: np.ndarray, Rb: np.ndarray) -> float:
    """The angle between two rotations (atan2: exact near zero, where arccos is not)."""
    R = Ra.T @ Rb
    s = np.linalg.norm([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2
    return float(np.arctan2(s, (np.trace(R) - 1) / 2))


def _steered_frames(robot) -> set[str]:
    """The frames that no free passive joint moves (a tool's joint no loop ties: MuJoCo lets
    it swing, the controller leaves it where it was)."""
    model = robot.MODEL
    roles = [v["role"] for v in model["variables"]]
    tied = {
        op[2]
        for c in model["closures"]
        for k in (c["a"], c["b"])
        for op in model["frames"][k]["ops"]
    }
    free = {i for i, r in enumerate(roles) if r in ("passive", "sensed") and i not in tied}
    return {f["name"] for f in model["component_frames"] if not free & {op[2] for op in f["ops"]}}


def _closure_errors(model, data) -> tuple[float, float]:
    """Largest position (m) and angle (rad) mismatch over the equality constraints."""
    dp = da = 0.0
    for k in range(model.neq):
        kind, s1, s2 = int(model.eq_type[k]), int(model.eq_obj1id[k]), int(model.eq_obj2id[k])
        if kind == int(mujoco.mjtEq.mjEQ_JOINT):
            a, b = model.jnt_qposadr[s1], model.jnt_qposadr[s2]
            da = max(da, abs(data.qpos[a] - data.qpos[b]))
            continue
        dp = max(dp, float(np.linalg.norm(data.site_xpos[s1] - data.site_xpos[s2])))
        if kind == int(mujoco.mjtEq.mjEQ_WELD):
            R1, R2 = data.site_xmat[s1].reshape(3, 3), data.site_xmat[s2].reshape(3, 3)
            da = max(da, _rotation_angle(R1, R2))
    return dp, da


def _site_pose(model, data, name: str) -> np.ndarray:
    i = model.site(name).id
    T = np.eye(4)
    T[:3, :3] = data.site_xmat[i].reshape(3, 3)
    T[:3, 3] = data.site_xpos[i]
    return T


def _drive(model, data, targets: dict, seconds: float = 2.0) -> None:
    """Move the actuators' targets from home straight to ``targets`` over ``seconds`` (as
    ``forward`` follows the motors; a jump would let the dynamics pick another way round a
    singularity, into another assembly mode), then hold them there."""
    start = data.ctrl.copy()
    end = start.copy()
    for name, value in targets.items():
        end[model.actuator(name).id] = value
    steps = int(seconds / model.opt.timestep)
    for k in range(1, steps + 1):
        data.ctrl[:] = start + (end - start) * (k / steps)
        mujoco.mj_step(model, data)


def _settle(model, data, max_seconds: float = 40.0) -> float:
    """Step until nothing moves (|qvel| < 1e-10); returns the simulated time taken."""
    steps = int(max_seconds / model.opt.timestep)
    for _ in range(0, steps, 200):
        mujoco.mj_step(model, data, nstep=200)
        if np.max(np.abs(data.qvel)) < 1e-10:
            return data.time
    raise AssertionError(
        f"not settled after {max_seconds} s (|qvel| {np.max(np.abs(data.qvel)):.3g})"
    )


def _targets(robot, rng, count: int, spread: float = 0.25, min_msv: float = 1e-2):
    """Random motor targets inside the limits, each one the robot can take from home (for a
    redundantly actuated robot: the motors of a random reachable pose near home), at least
    ``min_msv`` from a singularity."""
    out = []
    home = robot.configuration
    for _ in range(200 * count):
        if len(out) == count:
            break
        if robot.MODEL.get("redundant_actuation"):
            p = robot.pose[:3, 3] + rng.uniform(-0.1, 0.1, 3)
            try:
                q = robot.inverse(p)
            except Exception:
                continue
        else:
            q = {}
            for name in robot.actuators:
                lo, hi = robot.limits[name]
                width = min(hi - lo, 2 * np.pi)
                q[name] = float(np.clip(home[name] + rng.uniform(-1, 1) * spread * width, lo, hi))
        try:
            robot.forward(q)
            if robot.min_singular_value(q) < min_msv:
                continue
        except Exception:
            continue
        out.append(q)
    assert len(out) == count
    return out


def check_robot(source: str, count: int = 3, seed: int = 1, gravity: bool = False) -> None:
    """``gravity`` off, the kinematics must agree to 1e-6; on, MuJoCo's soft constraints give
    under the parts' weight, and the loops and the pose are held to 1e-5."""
    model, data, info = _model(source)
    tol = 1e-5 if gravity else 1e-6
    if not gravity:
        model.opt.gravity[:] = 0.0
    robot = controller(source).Robot()
    task_is_pose = info["mobility"]["task"] != "position"
    cables = {v["name"] for v in info["graph"]["vertices"] if v["kind"] == "Cable"}
    names = {model.actuator(i).name for i in range(model.nu)}
    assert names == set(robot.actuators)
    for name in robot.actuators:  # one joint per actuated parameter, named alike
        kind = int(model.jnt_type[model.joint(name).id])
        assert kind in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    key = model.key("home").id
    mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.mj_forward(model, data)
    # At home, before any step: our home pose, every loop closed
    assert np.allclose(_site_pose(model, data, "end_effector"), robot.pose, atol=1e-9)
    dp, da = _closure_errors(model, data)
    assert dp < 1e-9 and da < 1e-9
    frames = robot.frames()
    for name, T in frames.items():
        b = model.body(name).id
        assert np.allclose(data.xpos[b], T[:3, 3], atol=1e-9), name
        assert np.allclose(data.xmat[b].reshape(3, 3), T[:3, :3], atol=1e-9), name

    rng = np.random.default_rng(seed)
    # Under gravity the position servos give a little (mm): near a singularity that can tip
    # a platform across it, into another assembly (seen on the Stewart platform at 0.013).
    for q in _targets(robot, rng, count, min_msv=0.03 if gravity else 1e-2):
        mujoco.mj_resetDataKeyframe(model, data, key)
        _drive(model, data, q)
        _settle(model, data)
        settled = {
            n: float(data.qpos[model.jnt_qposadr[model.joint(n).id]]) for n in robot.actuators
        }
        dp, da = _closure_errors(model, data)
        assert dp <= tol and da <= tol, (dp, da)
        if gravity and robot.MODEL.get("redundant_actuation"):
            # More motors than freedoms, each giving a little under the weight: the settled
            # values disagree by ~1e-9 and forward (rightly) refuses them; the loops held.
            continue
        pose = robot.forward(settled)
        sim = _site_pose(model, data, "end_effector")
        assert np.linalg.norm(sim[:3, 3] - pose[:3, 3]) <= tol
        if task_is_pose:
            assert _rotation_angle(sim[:3, :3], pose[:3, :3]) <= tol
        # every body where the controller's frames() says, at the settled motors
        steered = _steered_frames(robot)
        for name, T in robot.frames(settled).items():
            if name not in steered:
                continue
            b = model.body(name).id
            assert np.linalg.norm(data.xpos[b] - T[:3, 3]) <= tol, name
            if name.split(":")[0] in cables:  # a cable may spin about its line: only the line
                if name.endswith(":length"):
                    line = data.xmat[b].reshape(3, 3)[:, 0]
                    assert np.linalg.norm(line - T[:3, 0]) <= tol, name
                continue
            assert _rotation_angle(data.xmat[b].reshape(3, 3), T[:3, :3]) <= 10 * tol, name


@pytest.mark.parametrize("stem", EXAMPLES)
def test_example_settles_where_forward_says(stem):
    check_robot(stem)


@pytest.mark.parametrize("path", OTHERS, ids=lambda p: Path(p).stem)
def test_other_robot_settles_where_forward_says(path):
    check_robot(path)


@pytest.mark.parametrize("stem", EXAMPLES)
def test_example_under_gravity_keeps_its_loops(stem):
    check_robot(stem, count=2, seed=2, gravity=True)


def test_names_are_escaped_and_the_file_is_xml():
    import xml.etree.ElementTree as ET

    folder = build("dual_scara")
    root = ET.parse(folder / "dual_scara.xml").getroot()
    sites = {s.get("name") for s in root.iter("site")}
    assert {"end_effector", "R2<-B1"} <= sites
    assert root.find("keyframe/key").get("name") == "home"


def test_the_readme_viewer_session_runs(monkeypatch):
    """The README's MuJoCo session, on the dual SCARA's build, with the viewer replaced by
    stepping headless: the motor it sends gets there."""
    import mujoco.viewer

    from .builds import ROOT

    text = (ROOT / "README.md").read_text()
    start = text.index("```python\nimport mujoco\n")
    session = text[start + len("```python\n") : text.index("```", start + 3)]
    folder = build("dual_scara")
    session = session.replace("build/dual_scara/dual_scara.xml", str(folder / "dual_scara.xml"))
    seen = {}

    def launch(model, data):  # the viewer: here, two simulated seconds
        mujoco.mj_step(model, data, nstep=4000)
        seen["R0.yaw"] = float(data.qpos[model.jnt_qposadr[model.joint("R0.yaw").id]])

    monkeypatch.setattr(mujoco.viewer, "launch", launch)
    exec(compile(session, "README.md", "exec"), {})
    assert abs(seen["R0.yaw"] - 1.2) < 0.01


@pytest.mark.parametrize("stem", EXAMPLES + OTHERS)
def test_motors_are_boxes_in_their_housings(stem):
    """One box per motor (a Revolute's, a slide's or a winch's), within or against the
    printed parts of its body, and its mass in the model: the printed parts weigh their
    volume of PLA, the motors theirs."""
    import xml.etree.ElementTree as ET

    from .builds import stl_triangles, volume

    folder, data = build(stem), report(stem)
    root = ET.parse(folder / f"{data['module']}.xml").getroot()
    motors = 0
    for body in root.iter("body"):
        placed = [
            (lambda M, t: t @ M[:3, :3].T + M[:3, 3])(
                np.asarray(p["mesh_to_frame"]), stl_triangles(folder / p["stl"])
            )
            for p in data["parts"]
            if p["frame"] == body.get("name")
        ]
        for geom in body.findall("geom[@type='box']"):
            motors += 1
            centre = np.array(geom.get("pos").split(), dtype=float)
            half = np.array(geom.get("size").split(), dtype=float)
            w, x, y, z = np.array(geom.get("quat").split(), dtype=float)
            R = np.array(
                [
                    [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                    [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                    [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
                ]
            )
            reach = np.abs(R) @ half  # the box's half extents along the frame's axes
            points = np.concatenate(placed).reshape(-1, 3)
            # in its housing, or (a slide's) bolted on outside its end block: touching it
            lo, hi = points.min(axis=0), points.max(axis=0)
            assert np.all(centre + reach >= lo - 1e-9) and np.all(centre - reach <= hi + 1e-9)
            assert np.all(centre >= lo - 2 * reach) and np.all(centre <= hi + 2 * reach)
    assert motors == len(controller(stem).Robot().actuators)
    model = mujoco.MjModel.from_xml_path(str(folder / f"{data['module']}.xml"))
    printed = sum(abs(volume(stl_triangles(folder / p["stl"]))) for p in data["parts"]) * 1.24e-6
    joints_only = sum(
        1
        for b in root.iter("body")
        if b.find("joint") is not None and not b.findall("geom") and b.find("inertial") is not None
    )
    # Each motor the drive train its node has (a 28BYJ-48 on a hinge, a NEMA 17 on a slide or
    # a winch: the hardware table's stock drives).
    from mperl_compiler.runtime.hardware import drive_train

    nodes = controller(stem).Robot.MODEL["nodes"]
    bought = sum(
        drive_train(n["kind"]).motor.mass for n in nodes if n["kind"].endswith(("stepper", "spool"))
    )
    expected = printed + bought
    assert model.body_subtreemass[0] == pytest.approx(expected + 1e-3 * joints_only, rel=1e-3)


def test_a_deep_chain_of_bodies_serialises():
    """MJCF nests each body in its parent; a chain of 3,000 bodies (past Python's default
    recursion limit in ElementTree's indent and serialiser) still writes, and the limit is
    restored afterwards."""
    import sys
    import xml.etree.ElementTree as ET

    from mperl_compiler.backends.mjcf import xml_text

    root = element = ET.Element("mujoco")
    for i in range(3000):
        element = ET.SubElement(element, "body", name=f"b{i}")
    limit = sys.getrecursionlimit()
    text = xml_text(root)
    assert sys.getrecursionlimit() == limit
    assert text.count("<body") == 3000 and '    <body name="b1">' in text
    assert ET.fromstring(text).find(".//body[@name='b2999']") is not None
