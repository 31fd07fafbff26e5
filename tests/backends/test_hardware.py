"""The one hardware table: the firmware header, the controller, the bus and the C firmware
read the same numbers."""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from mperl_compiler import pipeline
from mperl_compiler.backends import firmware, firmware_bridge
from mperl_compiler.frontend import load
from mperl_compiler.runtime import bus, hardware

from ..robots import import_controller

ROOT = Path(__file__).resolve().parents[2]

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
    # The bus numbers the kinds and units as the table does (the C enums are the table's).
    assert bus.KINDS == hardware.KIND_CODES and bus.UNITS == hardware.UNIT_CODES


def test_the_checked_in_c_table_is_the_python_table():
    """``firmware/src/mperl_hardware.h`` is what the table renders (regenerate it with
    ``python -m mperl_compiler.backends.firmware``), and the firmware's own headers take their
    numbers from it instead of writing them again."""
    checked_in = (ROOT / firmware.HARDWARE_HEADER).read_text()
    assert _without_compiler(checked_in) == _without_compiler(firmware.hardware_header())
    src = ROOT / "firmware" / "src"
    for header in ("node_config.h", "protocol.h", "stepper.h"):
        text = (src / header).read_text()
        assert '#include "mperl_hardware.h"' in text, header
        # no number of the table written again: no kind or unit enum, no address literal
        assert "typedef enum {\n    MPERL_KIND" not in text and "MPERL_UNIT_RAD =" not in text
        assert "0x7Fu" not in text and "0x7Eu" not in text and "10000L" not in text, header


def _without_compiler(text: str) -> str:
    return "\n".join(line for line in text.splitlines() if "Generated by" not in line)


def c_table(text: str) -> dict[str, int | float]:
    """The numbers of a C header: ``#define NAME number`` and ``NAME = number`` enumerators."""
    out: dict[str, int | float] = {}
    for name, value in re.findall(r"#define (MPERL_\w+) (0x[0-9A-Fa-f]+|[0-9.]+)[uLf]*\b", text):
        out[name] = int(value, 16) if value.startswith("0x") else float(value)
    for name, value in re.findall(r"\b(MPERL_(?:KIND|UNIT)_\w+) = (\d+)", text):
        out[name] = int(value)
    return out


@pytest.mark.parametrize("robot", ["every_kind", "cable_robot"])
def test_the_headers_numbers_are_the_imported_controllers_constants(robot, request):
    """Compile a robot, read its node header and the table header as C would (each kind's
    enumerator resolved through the enum), and compare every number with the constants of
    the imported controller (which inlines the table and the bus)."""
    a, folder = request.getfixturevalue(robot)
    ((_, header),) = firmware_bridge.emit(a).items()
    module = import_controller(a, str(folder), "hwc")
    table = c_table((ROOT / firmware.HARDWARE_HEADER).read_text())
    assert table["MPERL_MICRO"] == table["MPERL_MICRO_PER_UNIT"] == module.MICRO
    assert table["MPERL_BUS_BROADCAST"] == module.BROADCAST
    assert table["MPERL_BUS_HOST"] == module.HOST
    assert table["MPERL_BUS_FIRST_NODE"] == module.FIRST_NODE
    assert table["MPERL_BUS_MAX_NODE"] == module.MAX_NODE
    assert table["MPERL_STEPPER_TICK_HZ"] == hardware.STEPPER_TICK_HZ  # the firmware's alone
    for kind, code in module.KINDS.items():  # what a node's PING reply says it is
        assert table[f"MPERL_KIND_{kind.upper()}"] == code == module.KIND_CODES[kind]
    for unit, code in module.UNITS.items():
        assert table[f"MPERL_UNIT_{unit.upper()}"] == code
    nodes = _header_nodes(header)
    assert c_table(header)["MPERL_NODE_COUNT"] == len(module.Robot.MODEL["nodes"])
    for node in module.Robot.MODEL["nodes"]:
        h = nodes[node["address"]]
        assert table[h["kind"]] == module.KINDS[node["kind"]]
        assert table[h["unit"]] == module.UNITS[node["unit"]]
        assert int(h["has_endstop"]) == (node["kind"] in module.STEPPER_KINDS)
        assert FIRST <= node["address"] <= table["MPERL_BUS_MAX_NODE"]


FIRST = hardware.FIRST_NODE


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_the_compiled_header_says_what_the_controller_says(every_kind, tmp_path):
    """The same comparison as the C compiler sees it: a program built against the robot's
    header and the firmware's headers prints the numbers it was given."""
    a, folder = every_kind
    ((_, header),) = firmware_bridge.emit(a).items()
    (tmp_path / "robot_nodes.h").write_text(header)
    (tmp_path / "probe.c").write_text(PROBE)
    exe = tmp_path / "probe"
    src = ROOT / "firmware" / "src"
    subprocess.run(
        ["gcc", "-std=c99", "-Wall", "-Werror", f"-I{src}", f"-I{tmp_path}", "-o", str(exe),
         str(tmp_path / "probe.c")],
        check=True, capture_output=True, timeout=60,
    )  # fmt: skip
    out = json.loads(subprocess.run([str(exe)], check=True, capture_output=True).stdout)
    module = import_controller(a, str(folder), "hwp")
    assert out["micro"] == module.MICRO and out["host"] == module.HOST
    assert out["max_node"] == module.MAX_NODE and out["broadcast"] == module.BROADCAST
    limits = module.Robot().limits
    by_address = {n["address"]: n for n in module.Robot.MODEL["nodes"]}
    assert sorted(by_address) == [n["address"] for n in out["nodes"]]
    for n in out["nodes"]:
        node = by_address[n["address"]]
        assert n["kind"] == module.KINDS[node["kind"]]
        assert n["unit"] == module.UNITS[node["unit"]]
        assert n["stepper"] == (node["kind"] in module.STEPPER_KINDS)
        assert n["lo"] == round(limits[node["name"]][0] * module.MICRO)
        assert n["steps_per_unit"] == pytest.approx(node["steps_per_unit"], rel=1e-7)


PROBE = r"""
#include <stdio.h>
#include "node_config.h"
#include "protocol.h"
#include "robot_nodes.h"

int main(void) {
    const mperl_node_config_t nodes[] = MPERL_NODE_TABLE;
    printf("{\"micro\": %ld, \"host\": %u, \"max_node\": %u, \"broadcast\": %u, \"nodes\": [",
           (long)MPERL_MICRO, PROTO_ADDR_HOST, PROTO_ADDR_MAX_NODE, PROTO_ADDR_BROADCAST);
    for (int i = 0; i < MPERL_NODE_COUNT; i++) {
        printf("%s{\"address\": %u, \"kind\": %u, \"unit\": %u, \"stepper\": %s,"
               " \"lo\": %ld, \"steps_per_unit\": %.9g}",
               i ? ", " : "", nodes[i].address, nodes[i].kind, nodes[i].unit,
               MPERL_IS_STEPPER(nodes[i].kind) ? "true" : "false", (long)nodes[i].lo,
               (double)nodes[i].steps_per_unit);
    }
    printf("]}\n");
    return 0;
}
"""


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
