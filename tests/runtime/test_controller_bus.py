"""The generated dual-SCARA controller drives node firmware over the real protocol.

The host build of the node firmware, compiled against the robot's generated header, runs as
one process per actuator on pseudo terminals joined into one bus; ``Robot(bus=SerialBus(...))``
homes them, ``move()`` sends targets, and the positions read back over the wire match the
inverse kinematics (to one motor step).
"""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

from tests.robots import analysis, controller_module
from tests.runtime.bus_hub import FIRMWARE, Node, PtyHub

serial = pytest.importorskip("serial")
pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc and make")


@pytest.fixture
def dual_scara_on_bus(tmp_path):
    from mperl_compiler.backends import firmware_bridge

    ((name, header),) = firmware_bridge.emit(analysis("dual_scara")).items()
    path = tmp_path / "dual_scara_nodes.h"
    path.write_text(header)
    build = subprocess.run(
        ["make", "-s", "-C", str(FIRMWARE), "sim", f"ROBOT_HEADER={path}"],
        capture_output=True,
        text=True,
    )
    assert build.returncode == 0, build.stdout + build.stderr
    executable = FIRMWARE / "build" / "sim" / "dual_scara_nodes" / "node_host"
    mod = controller_module("dual_scara")
    hub = PtyHub()
    nodes = [
        Node(hub, n["address"], executable=str(executable), control=False)
        for n in mod.MODEL["nodes"]
    ]
    names = {n["address"]: n["name"] for n in mod.MODEL["nodes"]}
    link = mod.SerialBus(hub.host_path, timeout=0.1, names=names)
    try:
        yield mod, link, nodes
    finally:
        link.close()
        for node in nodes:
            node.kill()
        hub.close()


def test_move_over_the_bus(dual_scara_on_bus):
    mod, link, nodes = dual_scara_on_bus
    robot = mod.Robot(bus=link)
    step = 2 * np.pi / 4096  # one half-step of the default 28BYJ-48, in radians
    for target in [(1.0, 1.1, 0.0), (0.8, 1.4, 0.0), (1.2, 1.3, 0.0)]:
        pose = robot.move(target)
        np.testing.assert_allclose(pose[:3, 3], target, atol=1e-9)
        for name, value in robot.configuration.items():
            address = robot.nodes[name]["address"]
            assert link.read_state(address) == pytest.approx(value, abs=step)


def test_node_refuses_what_the_controller_would_not_send(dual_scara_on_bus):
    mod, link, nodes = dual_scara_on_bus
    mod.Robot(bus=link)
    with pytest.raises(mod.NodeError) as err:
        link.set_target(1, 3.0)  # beyond R0.yaw's compiled limit of pi/2
    assert err.value.status == mod.OUT_OF_LIMITS


def test_unanswered_node_stops_the_robot(dual_scara_on_bus):
    mod, link, nodes = dual_scara_on_bus
    robot = mod.Robot(bus=link)
    nodes[1].kill()
    with pytest.raises(mod.NodeTimeout):
        robot.move((0.9, 1.2, 0.0))
