"""The controller and the bus under faults, on the host build of the node firmware over ptys.

- Homing after SET_LIMITS references the switch's real place (the simulated motor's true
  position is asked of node_host with its ``where`` control command).
- node_host exits when its pty closes.
- A node restarted mid-move is caught at once: ``NodeRestarted`` naming it, every motor
  stopped, the state unknown until ``home()``.
- A fault-injecting proxy between ``SerialBus`` and the nodes (bytes dropped, corrupted,
  duplicated, delayed, garbage; a node stopped or killed mid-move): after every ``move``,
  either it completed and the nodes are where the controller says, or it raised a plain
  ``MperlError``, every motor is stopped, and the controller's state is the nodes' real
  state or marked unknown.  The figures are printed (``pytest -s``) as a table.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import threading
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from tests.robots import analysis, controller_module, random_configurations
from tests.runtime.bus_hub import FIRMWARE, NODE_HOST, Node, PtyHub

serial = pytest.importorskip("serial")

FIGURES: dict[tuple[str, str], Counter] = {}  # (robot, scenario): outcomes


# ---------------------------------------------------------------- the firmware over ptys
def test_homing_after_set_limits_references_the_switch(built):
    from mperl_compiler.runtime import bus

    hub = PtyHub()
    node = Node(hub, 1)  # R0.yaw: an endstop at -pi/2, 509.3 steps/rad
    link = bus.SerialBus(hub.host_path, timeout=0.1)

    def where() -> tuple[int, int]:
        node.control("where")
        line = node.proc.stdout.readline().split()
        return int(line[1]), int(line[3])

    try:
        link.home(1)
        link.wait([1], timeout=20)
        link.set_limits(1, -0.5, 1.5)
        link.set_target(1, -0.4)
        link.wait([1], timeout=20)
        link.home(1)  # the switch is still at -pi/2, below the narrowed limit
        assert link.wait([1], timeout=20)[1].homed
        motor, counter = where()
        assert abs(motor - counter) <= 2, (motor, counter)
        link.set_target(1, 1.0)
        state = link.wait([1], timeout=20)[1]
        motor, counter = where()
        assert state.position == pytest.approx(1.0, abs=2 / 509.3)
        assert abs(motor - round(1.0 * 509.295818)) <= 2, motor  # truly at 1.0 rad
    finally:
        link.close()
        node.kill()
        hub.close()


def test_node_host_exits_when_its_pty_closes(built):
    master, slave = os.openpty()
    proc = subprocess.Popen(
        [str(NODE_HOST), "--node", "2", "--device", os.ttyname(slave)],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
    )
    try:
        proc.stdout.readline()
        os.close(slave)
        os.close(master)  # the host side hangs up
        assert proc.wait(timeout=5) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


# ---------------------------------------------------------------- a robot on a faulty bus
def byte_faults(kind: str, rate: float, rng: random.Random):
    """A fault function for ``PtyHub``."""

    def fault(data: bytes, from_host: bool):
        if kind == "delay":
            return [(data, rng.uniform(0.0, 0.3) if rng.random() < rate * 10 else 0.0)]
        if kind == "garbage":
            junk = bytes(rng.choice((0xA5, rng.randrange(256))) for _ in range(rng.randint(1, 9)))
            return [(junk, 0.0), (data, 0.0)] if rng.random() < rate * 10 else [(data, 0.0)]
        out = bytearray()
        for b in data:
            r = rng.random()
            if kind == "drop" and r < rate:
                continue
            if kind == "corrupt" and r < rate:
                b ^= 1 << rng.randrange(8)
            out.append(b)
            if kind == "duplicate" and r < rate:
                out.append(b)
        return [(bytes(out), 0.0)]

    return fault


def fast_header(stem: str, tmp: Path) -> Path:
    """The robot's node header with motors four times faster (homing and moves quick)."""
    import re

    from mperl_compiler.backends import firmware_bridge

    ((_, header),) = firmware_bridge.emit(analysis(stem)).items()

    def faster(m: re.Match) -> str:
        return f"{m.group(1)}{int(m.group(2)) * 4}"

    header = re.sub(r"(\.max_speed = )(\d+)", faster, header)
    header = re.sub(r"(\.max_accel = )(\d+)", faster, header)
    path = tmp / f"{stem}_fast_nodes.h"  # its own build folder, not the normal header's
    path.write_text(header)
    return path


class Rig:
    """A robot's nodes as node_host processes on a PtyHub, and a SerialBus to them."""

    def __init__(self, stem: str, tmp: Path) -> None:
        self.stem = stem
        header = fast_header(stem, tmp)
        build = subprocess.run(
            ["make", "-s", "-C", str(FIRMWARE), "sim", f"ROBOT_HEADER={header}"],
            capture_output=True,
            text=True,
        )
        assert build.returncode == 0, build.stdout + build.stderr
        self.executable = str(FIRMWARE / "build" / "sim" / header.stem / "node_host")
        self.mod = controller_module(stem)
        self.hub = PtyHub()
        self.addresses = [n["address"] for n in self.mod.MODEL["nodes"]]
        self.nodes = {
            a: Node(self.hub, a, executable=self.executable, control=False) for a in self.addresses
        }
        names = {n["address"]: n["name"] for n in self.mod.MODEL["nodes"]}
        self.link = self.mod.SerialBus(self.hub.host_path, timeout=0.1, names=names)

    def respawn(self, address: int) -> None:
        """Restart a node: a new process (a new boot count) on a new pty of the hub."""
        self.nodes[address].kill()
        self.nodes[address] = Node(self.hub, address, executable=self.executable, control=False)

    def close(self) -> None:
        self.link.close()
        for node in self.nodes.values():
            node.kill()
        self.hub.close()


ROBOTS = os.environ.get("MPERL_FAULT_ROBOTS", "dual_scara").split(",")


@pytest.fixture(scope="module", params=ROBOTS)
def rig(built, tmp_path_factory, request):
    r = Rig(request.param, tmp_path_factory.mktemp("faults"))
    try:
        yield r
    finally:
        r.close()
        mine = {k[1]: v for k, v in FIGURES.items() if k[0] == r.stem}
        if mine:
            print(f"\nfault injection on {r.stem} (runs per outcome):")
            for scenario, counts in mine.items():
                outcomes = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
                print(f"  {scenario:<12} {outcomes}")


def targets(rig: Rig, count: int, seed: int) -> list[tuple[float, float, float]]:
    """Reachable points: the end effector at random assembled configurations near home."""
    kin, xs = random_configurations(rig.stem, count, seed=seed, spread=0.6)
    return [tuple(float(v) for v in kin.pose(x)[:3, 3]) for x in xs]


def check_invariant(rig: Rig, robot, error: BaseException | None) -> str:
    """The invariant after one move; returns the outcome's name."""
    mod, link = rig.mod, rig.link
    rig.hub.fault = None  # look through a clean line
    deadline = time.monotonic() + 5
    states = {}
    while True:
        states = {}
        for a in rig.addresses:
            try:
                states[a] = link.state(a)
            except mod.MperlError:
                states[a] = None  # killed or stopped: it cannot be moving
        if not any(s is not None and s.moving for s in states.values()):
            break
        assert time.monotonic() < deadline, "a motor is still moving after the error"
        time.sleep(0.02)
    if error is not None:
        assert isinstance(error, mod.MperlError), repr(error)
        text = str(error)
        assert text and "\n" not in text and "Traceback" not in text
    try:
        config = robot.configuration
    except mod.StateUnknown:
        assert error is not None, "a successful move left the state unknown"
        return f"{type(error).__name__}, state unknown"
    for name, value in config.items():
        address = robot.nodes[name]["address"]
        state = states[address]
        assert state is not None, f"{name}: the controller claims a silent node's position"
        step = 1 / robot.nodes[name]["steps_per_unit"]
        assert abs(state.position - value) <= step + 2e-6, (name, state.position, value)
    return "completed" if error is None else f"{type(error).__name__}, state re-read"


def recover(rig: Rig, robot) -> None:
    rig.hub.fault = None
    for a, node in list(rig.nodes.items()):
        if node.proc.poll() is not None:
            rig.respawn(a)
        else:
            os.kill(node.proc.pid, signal.SIGCONT)
    time.sleep(0.05)
    try:
        _ = robot.configuration
    except rig.mod.StateUnknown:
        robot.home()


SCENARIOS = [
    ("drop", 0.02),
    ("corrupt", 0.02),
    ("duplicate", 0.05),
    ("delay", 0.05),
    ("garbage", 0.05),
    ("stop", 0.0),
    ("kill", 0.0),
]
RUNS = int(os.environ.get("MPERL_FAULT_RUNS", "3"))  # per scenario; more for the figures


@pytest.mark.slow
@pytest.mark.parametrize("scenario, rate", SCENARIOS, ids=[s for s, _ in SCENARIOS])
def test_a_move_under_faults_completes_or_fails_cleanly(rig, scenario, rate):
    robot = rig.mod.Robot(bus=rig.link)
    rng = random.Random(f"{scenario}-{rate}")
    counts = FIGURES.setdefault((rig.stem, scenario), Counter())
    for target in targets(rig, RUNS, seed=len(scenario)):
        timer = None
        if scenario in ("stop", "kill"):
            victim = rig.nodes[rng.choice(rig.addresses)]

            def strike(victim=victim):
                os.kill(victim.proc.pid, signal.SIGSTOP if scenario == "stop" else signal.SIGKILL)

            timer = threading.Timer(rng.uniform(0.0, 0.2), strike)
            timer.start()
        else:
            rig.hub.fault = byte_faults(scenario, rate, rng)
        error = None
        try:
            robot.move(target)
        except Exception as e:  # noqa: BLE001 - the invariant says which are allowed
            error = e
        if timer is not None:
            timer.join()
            time.sleep(0.05)
        outcome = check_invariant(rig, robot, error)
        counts[outcome] += 1
        recover(rig, robot)
    assert sum(counts.values()) == RUNS


def test_a_node_restarted_mid_move_is_caught_at_once(rig):
    if rig.stem != "dual_scara":
        pytest.skip("the long move below is the dual SCARA's")
    mod = rig.mod
    robot = mod.Robot(bus=rig.link)
    robot.move(targets(rig, 1, seed=7)[0])
    name = robot.actuators[0]
    address = robot.nodes[name]["address"]
    far = {**robot.configuration, name: robot.limits[name][1] - 0.05}
    threading.Timer(0.1, rig.respawn, (address,)).start()
    with pytest.raises(mod.NodeError) as err:
        robot.actuate(far)  # a long move: about a second
    assert isinstance(err.value, mod.NodeRestarted) or err.value.status == mod.NOT_HOMED
    assert name in str(err.value)
    with pytest.raises(mod.StateUnknown):
        _ = robot.configuration
    with pytest.raises(mod.StateUnknown):
        robot.move(targets(rig, 1, seed=7)[0])
    time.sleep(0.3)
    for a in rig.addresses:
        assert not rig.link.state(a).moving
    robot.home()  # re-homes the restarted node
    np.testing.assert_allclose(
        [robot.configuration[n] for n in robot.actuators],
        [rig.link.read_state(robot.nodes[n]["address"]) for n in robot.actuators],
        atol=2e-3,
    )
