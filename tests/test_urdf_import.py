"""``mperlc import``: URDF → ``.mperl``, checked against pinocchio's forward kinematics of the
URDF itself (an independent implementation) on real arms from ``example-robot-data`` and on
generated URDFs with negative, oblique and prismatic axes; and the errors of bad URDFs."""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.diagnostics import SourceError
from mperl_compiler.frontend import load
from mperl_compiler.importers.urdf import import_urdf

from .robots import import_controller

pin = pytest.importorskip("pinocchio")


def _robots_dir() -> Path | None:
    """example-robot-data's ``robots`` folder (installed by pip under cmeel.prefix)."""
    for entry in map(Path, sys.path):
        candidate = entry / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if candidate.is_dir():
            return candidate
    return None


ERD = _robots_dir()
# Real arms shipped by example-robot-data: (URDF under robots/, the end-effector link).
ARMS = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand"),
    "kinova": ("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", None),
    "z1": ("z1_description/urdf/z1.urdf", None),
    "so101": ("so_arm_description/urdf/so101.urdf", "gripper_frame_link"),
    "romeo_arm": ("romeo_description/urdf/romeo_small.urdf", "l_wrist"),
}


def pinocchio_pose(model, data, imported, values: dict[str, float]) -> np.ndarray:
    """The tip's world pose by pinocchio at the URDF joint values ``values`` (a continuous
    joint's configuration is (cos, sin) there)."""
    q = pin.neutral(model)
    for joint_name, value in values.items():
        joint = model.joints[model.getJointId(joint_name)]
        if joint.nq == 2:
            q[joint.idx_q : joint.idx_q + 2] = math.cos(value), math.sin(value)
        else:
            q[joint.idx_q] = value
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId(imported.tip)].homogeneous


def compile_imported(path: Path, tip, tmp_path: Path):
    imported = import_urdf(path.read_text(), str(path), tip)
    source = tmp_path / f"{path.stem}.mperl"
    source.write_text(imported.source)
    module = import_controller(pipeline.analyse(load(str(source)), {}), str(tmp_path), "urdf")
    return imported, module


def check_forward(path: Path, tip, tmp_path: Path, count: int = 200, seed: int = 0):
    """``forward()`` of the imported source against pinocchio's FK of the URDF."""
    imported, module = compile_imported(path, tip, tmp_path)
    robot = module.Robot()
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    rng = np.random.default_rng(seed)
    assert set(robot.actuators) == set(imported.parameters.values())
    worst = 0.0
    for _ in range(count):
        urdf_values, ours = {}, {}
        for joint_name, parameter in imported.parameters.items():
            lo, hi = robot.limits[parameter]
            urdf_values[joint_name] = ours[parameter] = float(rng.uniform(lo, hi))
        T = pinocchio_pose(model, data, imported, urdf_values)
        worst = max(worst, float(np.abs(robot.forward(ours) - T).max()))
    assert worst < 1e-9, worst
    return imported, module


@pytest.mark.skipif(ERD is None, reason="example-robot-data is not installed")
@pytest.mark.parametrize("arm", sorted(ARMS))
def test_real_arm_forward_matches_pinocchio(arm, tmp_path):
    relative, tip = ARMS[arm]
    imported, _ = check_forward(ERD / relative, tip, tmp_path)
    assert f"imported from {Path(relative).name}" in imported.source


# ---------------------------------------------------------------- generated URDFs
def random_urdf(seed: int, joints: int = 6) -> str:
    """A chain with random origins and random joint axes: unit axes of either sign, oblique
    ones, some prismatic, continuous and fixed joints."""
    rng = np.random.default_rng(seed)
    parts = [f'<robot name="random{seed}">', '  <link name="l0"/>']
    for k in range(joints):
        choice = rng.integers(4)
        if choice == 0:
            axis = np.eye(3)[rng.integers(3)] * rng.choice([-1.0, 1.0])
        elif choice == 1:
            axis = rng.normal(size=3)
        elif choice == 2:  # in a coordinate plane: one zero entry
            axis = rng.normal(size=3)
            axis[rng.integers(3)] = 0.0
        else:
            axis = np.array([0.0, 0.0, -1.0])
        kind = rng.choice(["revolute", "revolute", "continuous", "prismatic", "fixed"])
        xyz = " ".join(f"{v:.6f}" for v in rng.uniform(-0.3, 0.3, 3))
        rpy = " ".join(f"{v:.6f}" for v in rng.uniform(-math.pi, math.pi, 3))
        limit = (
            '<limit lower="-0.2" upper="0.4" effort="1" velocity="1"/>'
            if kind == "prismatic"
            else '<limit lower="-2.5" upper="2.0" effort="1" velocity="1"/>'
        )
        parts += [
            f'  <link name="l{k + 1}"/>',
            f'  <joint name="j{k + 1}" type="{kind}">',
            f'    <parent link="l{k}"/><child link="l{k + 1}"/>',
            f'    <origin xyz="{xyz}" rpy="{rpy}"/>',
            f'    <axis xyz="{" ".join(repr(float(v)) for v in axis)}"/>',
            f"    {limit}",
            "  </joint>",
        ]
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


@pytest.mark.parametrize("seed", range(6))
def test_random_axes_forward_matches_pinocchio(seed, tmp_path):
    path = tmp_path / f"random{seed}.urdf"
    text = random_urdf(seed, joints=7)
    if text.count('type="fixed"') == 7:  # nothing to move: drawn again
        text = random_urdf(seed + 100, joints=7)
    path.write_text(text)
    check_forward(path, None, tmp_path, count=50, seed=seed)


def test_negative_and_oblique_axes_are_one_component_per_joint():
    imported = import_urdf(
        """<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
        <joint name="neg" type="revolute"><parent link="a"/><child link="b"/>
          <axis xyz="0 -1 0"/><limit lower="-1" upper="1"/></joint>
        <joint name="odd" type="prismatic"><parent link="b"/><child link="c"/>
          <axis xyz="1 1 0"/><limit lower="0" upper="0.5"/></joint></robot>""",
        "r.urdf",
    )
    source = imported.source
    assert "neg = Revolute(-pitch in (-1, 1), actuated)" in source
    assert "odd = Prismatic(axis=(1, 1, 0), distance in (0, 0.5), actuated)" in source
    assert "Link(" not in source  # no turning Links around the joints
    assert imported.parameters == {"neg": "neg.pitch", "odd": "odd.distance"}
    program = load("r.mperl", source)
    assert sorted(program.components) == ["neg", "odd"]


@pytest.mark.skipif(ERD is None, reason="example-robot-data is not installed")
def test_romeo_arm_is_one_component_per_joint(tmp_path):
    """Romeo's arm (the LAAS model): 6 of its 7 joints about oblique axes, each one component
    now (it took 3-4 each), its FK still pinocchio's (``check_forward``)."""
    relative, tip = "romeo_description/urdf/romeo_laas_small.urdf", "l_wrist"
    imported, _ = check_forward(ERD / relative, tip, tmp_path, count=50)
    assert imported.source.count("Revolute(axis=(") == 6
    program = load("romeo.mperl", imported.source)
    joints = [c for c in program.components.values() if c.kind in ("Revolute", "Prismatic")]
    assert len(joints) == len(imported.parameters)
    origins = sum(1 for c in program.components.values() if c.kind == "Link")
    assert origins <= len(imported.parameters) + 2  # the joints' origins, no turning Links


# ---------------------------------------------------------------- errors
BAD = {
    "missing parent": (
        '<robot name="x">\n  <link name="a"/>\n  <link name="b"/>\n'
        '  <joint name="j" type="revolute">\n    <parent link="c"/><child link="b"/>\n'
        '    <limit lower="0" upper="1"/>\n  </joint>\n</robot>\n',
        4,
        "its parent link 'c' is not declared",
    ),
    "two parents": (
        '<robot name="x">\n  <link name="a"/>\n  <link name="b"/>\n  <link name="c"/>\n'
        '  <joint name="j" type="fixed"><parent link="a"/><child link="c"/></joint>\n'
        '  <joint name="k" type="fixed"><parent link="b"/><child link="c"/></joint>\n</robot>\n',
        6,
        "link 'c' has two parents",
    ),
    "cycle": (
        '<robot name="x">\n  <link name="a"/>\n  <link name="b"/>\n'
        '  <joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint>\n'
        '  <joint name="k" type="fixed"><parent link="b"/><child link="a"/></joint>\n</robot>\n',
        5,
        "closes a cycle",
    ),
    "bad number": (
        '<robot name="x">\n  <link name="a"/>\n  <link name="b"/>\n'
        '  <joint name="j" type="revolute"><parent link="a"/><child link="b"/>\n'
        '    <origin xyz="0 0 0.1" rpy="0 nan 0"/>\n'
        '    <limit lower="0" upper="1"/></joint>\n</robot>\n',
        5,
        "'nan' is not a number",
    ),
    "mimic": (
        '<robot name="x">\n  <link name="a"/>\n  <link name="b"/>\n  <link name="c"/>\n'
        '  <joint name="j" type="revolute"><parent link="a"/><child link="b"/>\n'
        '    <limit lower="0" upper="1"/></joint>\n'
        '  <joint name="k" type="revolute"><parent link="b"/><child link="c"/>\n'
        '    <limit lower="0" upper="1"/>\n    <mimic joint="j" multiplier="2"/></joint>\n'
        "</robot>\n",
        9,
        "mimics joint 'j'",
    ),
    "not xml": ('<robot name="x">\n  <link name="a"\n</robot>\n', 3, "not a URDF"),
    "limits": (
        '<robot name="x">\n  <link name="a"/>\n  <link name="b"/>\n'
        '  <joint name="j" type="revolute"><parent link="a"/><child link="b"/>\n'
        '    <limit lower="1" upper="-1"/></joint>\n</robot>\n',
        5,
        "lower limit 1 is not below its upper -1",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_urdf_is_reported_with_its_element(case):
    text, line, message = BAD[case]
    with pytest.raises(SourceError) as caught:
        import_urdf(text, "bad.urdf")
    assert message in caught.value.message
    assert caught.value.span.line == line


def test_command_line(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text(BAD["missing parent"][0])
    out = tmp_path / "out.mperl"
    run = [sys.executable, "-m", "mperl_compiler.cli", "import"]
    result = subprocess.run(run + [str(bad), "-o", str(out)], capture_output=True, text=True)
    assert result.returncode == 1
    assert f"{bad}:4:3: error: joint 'j': its parent link 'c' is not declared" in result.stderr
    assert "Traceback" not in result.stderr and not out.exists()
    good = tmp_path / "good.urdf"
    good.write_text(
        '<robot name="g"><link name="a"/><link name="b"/>'
        '<joint name="j" type="continuous"><parent link="a"/><child link="b"/>'
        '<origin xyz="0 0 0.5"/><axis xyz="0 0 1"/></joint></robot>'
    )
    result = subprocess.run(run + [str(good), "-o", str(out)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "j = Revolute(yaw, continuous, actuated)" in out.read_text()
    result = subprocess.run(
        run + [str(good), "-o", str(out), "--tip", "c"], capture_output=True, text=True
    )
    assert result.returncode == 1 and "no link 'c'" in result.stderr
    result = subprocess.run(run + [str(good)], capture_output=True, text=True)
    assert result.returncode == 2


@pytest.mark.skipif(ERD is None, reason="example-robot-data is not installed")
@pytest.mark.parametrize("arm", ["panda", "kinova", "xarm7", "z1", "romeo_arm"])
def test_real_arm_inverse_of_random_reachable_poses(arm, tmp_path):
    """``inverse()`` of 100 poses made by forward kinematics of random configurations inside
    the limits (so each is reachable), from a fresh ``Robot()``: every answer inside the
    limits, its pose (by pinocchio, not by our own FK) within 1e-9 of the target."""
    relative, tip = ARMS[arm]
    path = ERD / relative
    imported, module = compile_imported(path, tip, tmp_path)
    robot = module.Robot()
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    by_parameter = {v: k for k, v in imported.parameters.items()}
    rng = np.random.default_rng(5)
    solved = 0
    for _ in range(100):
        values = {p: float(rng.uniform(*robot.limits[p])) for p in robot.actuators}
        target = robot.forward(values)
        try:
            q = robot.inverse(target)
        except module.Unreachable:
            continue
        assert all(robot.limits[p][0] <= v <= robot.limits[p][1] for p, v in q.items())
        T = pinocchio_pose(model, data, imported, {by_parameter[p]: v for p, v in q.items()})
        solved += float(np.abs(T - target).max()) <= 1e-9
    assert solved >= 99, solved


# ---------------------------------------------------------------- one component = four
def four_component_form(source: str) -> tuple[str, dict[str, str]]:
    """``source`` with every joint about (along) a signed or oblique axis written the old
    way, about (along) z between Links that turn z onto the axis and back:
    ``Link(yaw=ψ) -> Link(pitch=θ) -> Revolute(yaw) -> Link(pitch=-θ) -> Link(yaw=-ψ)``
    with ψ = atan2(ay, ax), θ = acos(az) -- so Rz(ψ)·Ry(θ) turns z onto the axis.  Returns
    the text and the new name of each joint's variable."""
    program = load("robot.mperl", source)
    lines, renamed = source.splitlines(), {}
    for name, c in program.components.items():
        if c.kind not in ("Revolute", "Prismatic") or "axis_vector" not in c.attrs:
            continue  # (a positive unit axis, roll/pitch/yaw or x/y/z: one form already)
        ax, ay, az = c.attrs["axis_vector"]
        (p,) = c.params
        psi, theta = math.atan2(ay, ax), math.acos(max(-1.0, min(1.0, az)))
        new = "yaw" if c.kind == "Revolute" else "z"
        renamed[p.name] = f"{name}.{new}"
        role = ", actuated" if p.role == "actuated" else ""
        for k, line in enumerate(lines):
            if line.startswith(f"{name} = "):
                lines[k] = f"{name} = {c.kind}({new} in ({p.lo!r}, {p.hi!r}){role})"
            elif re.search(rf"(?<![\w.]){name}(?![\w.])", line) and " = " not in line:
                turn = f"Link(yaw={psi!r}) -> Link(pitch={theta!r})"
                back = f"Link(pitch={-theta!r}) -> Link(yaw={-psi!r})"
                lines[k] = re.sub(
                    rf"(?<![\w.]){name}(?![\w.])", f"{turn} -> {name} -> {back}", line
                )
    return "\n".join(lines) + "\n", renamed


def _forward_equal_to_four_components(source: str, tmp_path: Path, count: int = 60) -> float:
    """The largest entry of ``forward`` of ``source`` minus ``forward`` of its four-component
    form, over random joint values inside the limits."""
    four, renamed = four_component_form(source)
    assert four != source
    one = import_controller(load_analysed(source, tmp_path / "one.mperl"), str(tmp_path), "one")
    old = import_controller(load_analysed(four, tmp_path / "four.mperl"), str(tmp_path), "four")
    a, b = one.Robot(collisions=False), old.Robot(collisions=False)
    assert sorted(renamed.get(n, n) for n in a.actuators) == sorted(b.actuators)
    rng = np.random.default_rng(9)
    worst = 0.0
    for _ in range(count):
        q = {n: float(rng.uniform(*a.limits[n])) for n in a.actuators}
        Ta = a.forward(q)
        Tb = b.forward({renamed.get(n, n): v for n, v in q.items()})
        worst = max(worst, float(np.abs(Ta - Tb).max()))
    return worst


def load_analysed(source: str, path: Path):
    path.write_text(source)
    return pipeline.analyse(load(str(path)), {})


@pytest.mark.skipif(ERD is None, reason="example-robot-data is not installed")
def test_romeo_arm_one_component_per_joint_is_the_four_component_form(tmp_path):
    """Romeo's arm, imported one component per joint (6 oblique axes), has the forward
    kinematics of the same arm written four components per joint, to 1e-12."""
    relative, tip = "romeo_description/urdf/romeo_laas_small.urdf", "l_wrist"
    imported = import_urdf((ERD / relative).read_text(), relative, tip)
    assert imported.source.count("Revolute(axis=(") == 6
    assert _forward_equal_to_four_components(imported.source, tmp_path) < 1e-12


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_negative_and_oblique_axes_are_the_four_component_form(seed, tmp_path):
    """Random URDF chains (signed unit axes, oblique ones, slides), imported one component
    per joint: the same forward kinematics as the four-component form, to 1e-12."""
    imported = import_urdf(random_urdf(seed, joints=7), f"random{seed}.urdf", None)
    source = imported.source
    assert re.search(r"\(-(roll|pitch|yaw|x|y|z) in|axis=\(", source), source
    assert _forward_equal_to_four_components(source, tmp_path) < 1e-12
