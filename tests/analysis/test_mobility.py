"""Degrees of freedom: Grübler–Kutzbach counts, idle freedoms, under- and redundant actuation."""

from __future__ import annotations

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.diagnostics import SourceError
from mperl_compiler.frontend import load
from tests.robots import ROOT, analysis


@pytest.mark.parametrize(
    ("stem", "gk", "planar", "idle", "dof", "status"),
    [
        ("single_scara", 3, False, 0, 3, "fully actuated"),
        ("dual_scara", 3, True, 1, 2, "fully actuated"),  # the tip joint's own spin is idle
        ("cable_robot", 14, False, 8, 6, "redundantly actuated"),  # 8 cables spin idly
        ("delta", 0, False, 0, 3, "fully actuated"),  # GK is fooled by the parallelograms
        ("gough_stewart", 6, False, 0, 6, "fully actuated"),
        ("arm6", 6, False, 0, 6, "fully actuated"),
        ("planar_3rpr", 3, True, 0, 3, "fully actuated"),
    ],
)
def test_example_mobility(stem, gk, planar, idle, dof, status):
    m = analysis(stem).mobility
    assert (m.gk, m.planar, m.idle, m.dof, m.status) == (gk, planar, idle, dof, status)


def _stewart_with_a_passive_leg() -> str:
    text = (ROOT / "examples" / "gough_stewart.mperl").read_text()
    lines = text.splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith("Leg6 ="))
    lines[i] = lines[i].replace(
        "Prismatic(x in (0.55, 1.3), actuated)", "Prismatic(x in (0.55, 1.3))"
    )
    return "\n".join(lines) + "\n"


def test_underactuated_is_an_error_naming_both_numbers_and_the_free_motion():
    program = load("stewart5.mperl", _stewart_with_a_passive_leg())
    with pytest.raises(SourceError) as info:
        pipeline.analyse(program, {})
    message = info.value.message
    assert "6 degrees of freedom but the 5 actuators control only 5" in message
    assert "translation along" in message or "rotation about" in message
    assert info.value.span is not None


def test_allow_underactuated_compiles_it():
    program = load("stewart5.mperl", _stewart_with_a_passive_leg())
    a = pipeline.analyse(program, {"allow_underactuated": True})
    assert a.mobility.underactuated and a.mobility.actuators == 5


def test_a_locked_mechanism_is_an_error():
    text = (
        "A = Revolute()\nX = A -> Beam()\nAnchor(A, (0,0,0))\nAnchor(X.tail, (1,0,0))\n"
        "EndEffector(A)\n"
    )
    with pytest.raises(SourceError):
        pipeline.analyse(load("locked.mperl", text), {})


# A two-link arm whose end effector is its forearm's tip, a wrist R2 after it (a gripper's
# joint): what comes after the end effector cannot move it.
ELBOW_EE = """
R0 = Revolute(yaw in (-pi, pi), actuated)
R1 = Revolute(yaw in (-2, 2), actuated)
R2 = Revolute(yaw in (-2, 2), FLAG)
Arm = R0 -> Beam(length=0.3) -> R1 -> Beam(length=0.3) -> R2 -> Beam(length=0.1)
Anchor(R0, (0, 0, 0))
EndEffector(Arm.Beam2)
Home(Arm.Beam2, (0.3, 0.3, 0))
"""


def test_a_motor_beyond_the_end_effector_is_a_tool(tmp_path):
    """A motor after the end effector (a gripper's) cannot move it: a warning at it; the
    controller drives it with ``actuate`` alone, inverse kinematics leaves it where it is,
    and the distance to a singularity is measured without it."""
    from tests.robots import import_controller

    a = pipeline.analyse(load("elbow.mperl", ELBOW_EE.replace("FLAG", "actuated")), {})
    (warning,) = [w for w in a.warnings if "after the end effector" in w.message]
    assert (
        warning.span.line == 4
        and "'R2' comes after the end effector 'Arm.Beam2'" in warning.message
    )
    assert (a.mobility.actuators, a.mobility.status) == (2, "fully actuated")  # the arm's
    robot = import_controller(a, str(tmp_path), "elbow").Robot()
    assert "R2.yaw" in robot.actuators
    assert robot.min_singular_value() > 0.05  # the two-link arm at home, not the tool's 0
    robot.actuate({**robot.configuration, "R2.yaw": 0.7})
    for target in ((0.35, 0.3, 0.0), (0.1, 0.5, 0.0)):
        robot.move(target)
        assert np.linalg.norm(robot.pose[:3, 3] - target) < 1e-9
        assert robot.configuration["R2.yaw"] == 0.7
    robot.trajectory([(0.1, 0.5, 0.0), (0.3, 0.4, 0.0)], steps=10)


def test_an_encoder_beyond_the_end_effector_is_a_warning_and_links_are_fine():
    a = pipeline.analyse(load("elbow.mperl", ELBOW_EE.replace("FLAG", "sensed")), {})
    assert [w.message for w in a.warnings if "after the end effector" in w.message] == [
        "'R2' comes after the end effector 'Arm.Beam2' and cannot move it: its encoder reads"
        " nothing the end effector's pose depends on"
    ]
    passive = pipeline.analyse(load("elbow.mperl", ELBOW_EE.replace(", FLAG", "")), {})
    assert not [w for w in passive.warnings if "after the end effector" in w.message]


def test_the_summary_names_the_graph():
    """CONTRACT §3: the summary names the graph's vertices and edges."""
    text = pipeline.summary_text(analysis("dual_scara"))
    assert "  vertices (10): B0, B1, R0, R1, R2, Arm2.R0, Arm2.B0, Arm2.R1, Arm2.B1, ground" in text
    edges = text.split("  edges (10): ")[1].split("\n  end effector")[0].replace("\n      ", " ")
    assert set(edges.split(", ")) == {
        "ground -> R0", "R0 -> B0", "B0 -> R1", "R1 -> B1", "B1 -> R2", "ground -> Arm2.R0",
        "Arm2.R0 -> Arm2.B0", "Arm2.B0 -> Arm2.R1", "Arm2.R1 -> Arm2.B1", "Arm2.B1 -> R2",
    }  # fmt: skip
