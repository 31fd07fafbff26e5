"""The one hardware table: the firmware header, the controller, the bus and the C firmware
read the same numbers."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from mperl_compiler import pipeline
from mperl_compiler.backends import firmware_bridge
from mperl_compiler.frontend import load
from mperl_compiler.runtime import bus, hardware

from .robots import import_controller

ROOT = Path(__file__).resolve().parents[1]

# Every node kind but the spool (the cable robot has those): a motor on a joint and on a
# slide, encoders on a joint and a slide, a FlexBeam's load cells.
EVERY_KIND = """
R0 = Revolute(yaw in (-1, 1), actuated)
F = FlexBeam(length=0.5)
R1 = Revolute(yaw in (-2, 2), sensed)
B = Beam(length=0.4)
P = Prismatic(z in (0, 0.3), actuated)
S = Prismatic(x in (0, 0.2), sensed)
Arm = R0 -> F -> R1 -> B -> P -> S
Anchor(R0, (0, 0, 0))
EndEffector(S)
"""


def _header_nodes(text: str) -> dict[int, dict[str, str]]:
    nodes = {}
    for block in re.findall(r"#define MPERL_NODE_\d+ \{(.*?)\}", text, re.S):
        fields = dict(re.findall(r"\.(\w+) = ([^,\\]+)", block))
        nodes[int(fields["address"])] = {k: v.strip() for k, v in fields.items()}
    return nodes


@pytest.fixture(scope="module")
def every_kind(tmp_path_factory):
    folder = tmp_path_factory.mktemp("every_kind")
    source = folder / "every_kind.mperl"
    source.write_text(EVERY_KIND)
    a = pipeline.analyse(load(str(source)), {"allow_underactuated": True})
    return a, folder


@pytest.fixture(scope="module")
def cable_robot(tmp_path_factory):
    a = pipeline.analyse(load(str(ROOT / "examples" / "cable_robot.mperl")), {})
    return a, tmp_path_factory.mktemp("cable_robot")


def test_the_robots_have_every_node_kind(every_kind, cable_robot):
    kinds = {n.kind for a, _ in (every_kind, cable_robot) for n in a.nodes}
    assert kinds == set(hardware.KIND_UNITS)


@pytest.mark.parametrize("robot", ["every_kind", "cable_robot"])
def test_header_numbers_equal_the_controllers(robot, request):
    a, folder = request.getfixturevalue(robot)
    ((_, header),) = firmware_bridge.emit(a).items()
    module = import_controller(a, str(folder), "hw")
    robot = module.Robot()
    in_header = _header_nodes(header)
    model_nodes = module.Robot.MODEL["nodes"]
    assert sorted(in_header) == [n["address"] for n in model_nodes]
    for node in model_nodes:
        h = in_header[node["address"]]
        assert h["kind"] == f"MPERL_KIND_{node['kind'].upper()}"
        # The header's float is the controller's value to the 9 digits C floats keep.
        assert float(h["steps_per_unit"].rstrip("f")) == pytest.approx(
            node["steps_per_unit"], rel=1e-8
        )
        lo, hi = robot.limits[node["name"]]
        assert int(h["lo"]) == round(lo * module.MICRO)
        assert int(h["hi"]) == round(hi * module.MICRO)
        assert int(h["home"]) == round(robot.state[node["name"]] * module.MICRO)
        # The generated module's table is the compiler's.
        assert node["steps_per_unit"] == pytest.approx(
            hardware.steps_per_unit(node["kind"]), rel=1e-12
        )


def test_the_linear_encoder_is_the_100_mm_slide_pot(every_kind):
    a, _ = every_kind
    (node,) = [n for n in a.nodes if n.kind == "linear_encoder"]
    assert node.steps_per_unit == pytest.approx(1024 / 0.1)  # 10 bits over 100 mm
    (rotary,) = [n for n in a.nodes if n.kind == "rotary_encoder"]
    assert rotary.steps_per_unit == pytest.approx(1024 / (1.5 * math.pi))  # over 270°


def test_bus_and_c_firmware_share_the_table():
    assert bus.MICRO is hardware.MICRO and bus.MAX_NODE == hardware.MAX_NODE == 126
    assert bus.KIND_UNITS is hardware.KIND_UNITS and set(bus.KINDS) == set(hardware.KIND_UNITS)
    config = (ROOT / "firmware" / "src" / "node_config.h").read_text()
    (micro,) = re.findall(r"#define MPERL_MICRO_PER_UNIT ([0-9.e]+)f", config)
    assert float(micro) == hardware.MICRO


def test_drive_ratings():
    # A 28BYJ-48 on the joint holds its own torque; a NEMA 17 on a T8 screw pushes
    # 2π·η·T/lead; on a 15 mm spool it pulls T/r.
    assert hardware.drive_train("rotary_stepper").rated == pytest.approx(0.0343)
    slide = hardware.drive_train("linear_stepper")
    assert slide.rated == pytest.approx(2 * math.pi * 0.4 * 0.40 / 0.008)
    assert hardware.drive_train("spool").rated == pytest.approx(0.40 / 0.015)
    assert hardware.drive_train("rotary_stepper", "nema17").steps_per_unit == pytest.approx(
        3200 / (2 * math.pi)
    )
    with pytest.raises(ValueError):
        hardware.drive_train("rotary_stepper", "nema23")


def test_item_masses():
    assert hardware.item_mass("8 mm smooth rod, 240 mm") == pytest.approx(0.395 * 0.24)
    assert hardware.item_mass(hardware.NEMA17.name) == hardware.NEMA17.mass
    assert hardware.item_mass("something unknown") == 0.0
