"""Several node simulators as processes on one emulated RS-485 bus, driven by SerialBus.

Each node_host process gets its own pseudo terminal; a hub thread joins them and the host's
pty into one multi-drop bus (every byte written by one party reaches all the others, as on
RS-485), so the host talks to all nodes through one SerialBus, with real pyserial I/O.
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Iterator

import pytest

from mperl_compiler.runtime import bus

from .bus_hub import Node, PtyHub

serial = pytest.importorskip("serial")

NAMES = {1: "R0.yaw", 2: "P1.x", 3: "S0.bend_pitch"}  # firmware/test/test_robot_nodes.h

pytestmark = pytest.mark.skipif(
    shutil.which("gcc") is None or shutil.which("make") is None, reason="needs gcc and make"
)


@pytest.fixture
def robot(built) -> Iterator[tuple[bus.SerialBus, dict[int, Node]]]:
    hub = PtyHub()
    nodes = {
        1: Node(hub, 1),
        2: Node(hub, 2),
        3: Node(hub, 3, "--sensor-raw", "5000"),
    }
    link = bus.SerialBus(hub.host_path, timeout=0.1, names=NAMES)  # generous: a busy CI
    try:
        yield link, nodes
    finally:
        link.close()
        for node in nodes.values():
            node.kill()
        hub.close()


def test_three_nodes_reach_their_targets(robot):
    link, nodes = robot
    kinds = {a: link.ping(a).kind for a in NAMES}
    assert kinds == {1: "rotary_stepper", 2: "linear_stepper", 3: "load_cell"}
    # R0.yaw has an endstop: it refuses targets until homed.
    with pytest.raises(bus.NodeError) as err:
        link.set_target(1, 0.7)
    assert err.value.status == bus.NOT_HOMED
    link.home(1)
    assert link.wait([1], timeout=10)[1].homed
    assert link.read_state(1) == pytest.approx(0.0, abs=2e-3)

    link.set_target(1, 0.7)
    link.set_target(2, 0.06)  # 1 cm at 1 cm/s
    assert link.state(1).moving
    states = link.wait([1, 2], timeout=10)
    step_rad, step_m = 1 / 509.295818, 1 / 400000
    assert states[1].position == pytest.approx(0.7, abs=step_rad)
    assert states[2].position == pytest.approx(0.06, abs=step_m)
    assert link.read_state(1) == pytest.approx(0.7, abs=step_rad)
    assert link.read_sensor(1).raw == round(0.7 * 509.295818)

    # A refused target leaves the others' motion and its own position alone.
    with pytest.raises(bus.NodeError) as err:
        link.set_target(1, 1.6)
    assert err.value.status == bus.OUT_OF_LIMITS
    assert link.read_state(1) == pytest.approx(0.7, abs=step_rad)

    # The load cell was zeroed at power-up; 250000 counts later it reads 0.25 rad.
    nodes[3].control("raw 255000")
    deadline = time.monotonic() + 2
    while link.read_sensor(3).raw != 255000 and time.monotonic() < deadline:
        time.sleep(0.01)
    reading = link.read_sensor(3)
    assert (reading.raw, reading.value) == (255000, pytest.approx(0.25))
    with pytest.raises(bus.NodeError) as err:
        link.set_target(3, 0.1)
    assert err.value.status == bus.UNSUPPORTED


def test_killed_node_times_out_and_the_others_stop(robot):
    link, nodes = robot
    link.set_target(2, 0.2)  # a long move: 0.15 m at 0.01 m/s
    link.read_sensor(3)
    time.sleep(0.3)
    moving = link.state(2)
    assert moving.moving and not moving.stopped
    nodes[3].kill()
    start = time.monotonic()
    with pytest.raises(bus.NodeTimeout) as err:
        link.read_sensor(3)
    elapsed = time.monotonic() - start
    assert err.value.address == 3 and err.value.name == "S0.bend_pitch"
    message = str(err.value)
    assert "'S0.bend_pitch' (address 3)" in message and "READ_SENSOR" in message
    assert "STOP" in message
    assert elapsed < 3.0  # 4 attempts of 0.1, 0.2, 0.4, 0.8 s, and one quick STOP each
    assert link.state(2).stopped
    time.sleep(0.3)
    after = link.state(2)
    assert not after.moving
    assert 0.05 < after.position < 0.2  # it stopped part-way
    assert link.state(1).stopped
