"""The bus protocol in Python: the shared vectors, corruption, round trips, virtual nodes."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from mperl_compiler.runtime import bus
from mperl_compiler.runtime.bus import (
    Frame,
    FrameError,
    FrameParser,
    MixedBus,
    NodeError,
    NodeTimeout,
    VirtualBus,
    VirtualNode,
    decode_frame,
    encode_frame,
)

VECTORS = json.loads(
    (Path(__file__).parent.parent / "vectors" / "protocol_vectors.json").read_text()
)


def corruptions(raw: bytes):
    for i in range(len(raw)):
        for bit in range(8):
            c = bytearray(raw)
            c[i] ^= 1 << bit
            yield i, bit, bytes(c)


def test_crc_check_value():
    crc = VECTORS["crc"]
    assert bus.crc16(crc["input_ascii"].encode()) == int(crc["crc"], 16) == 0x29B1


@pytest.mark.parametrize("vec", VECTORS["frames"], ids=lambda v: v["name"])
def test_vector_frames_decode_and_encode(vec):
    raw = bytes.fromhex(vec["frame"])
    frame = decode_frame(raw)
    assert (frame.dst, frame.src, frame.cmd) == (vec["dst"], vec["src"], vec["cmd"])
    assert frame.payload == bytes.fromhex(vec["payload"])
    assert encode_frame(frame) == raw
    assert FrameParser().feed(raw) == [frame]


def test_vector_meanings():
    by_name = {v["name"]: v for v in VECTORS["frames"]}
    target = decode_frame(bytes.fromhex(by_name["set target node 1"]["frame"]))
    assert target.cmd == bus.SET_TARGET
    assert bus.from_micro(int.from_bytes(target.payload, "little", signed=True)) == 0.5
    state = by_name["state reply"]
    payload = bytes.fromhex(state["payload"])
    assert int.from_bytes(payload[1:5], "little", signed=True) == state["fields"]["position_micro"]
    assert decode_frame(bytes.fromhex(by_name["broadcast stop"]["frame"])).dst == bus.BROADCAST


@pytest.mark.parametrize("vec", VECTORS["frames"], ids=lambda v: v["name"])
def test_every_single_bit_corruption_is_rejected(vec):
    raw = bytes.fromhex(vec["frame"])
    for i, bit, bad in corruptions(raw):
        with pytest.raises(FrameError):
            decode_frame(bad)
        parser = FrameParser()
        assert parser.feed(bad, now=0.0) == [], f"bit {bit} of byte {i}"
        # ... and the stream parser recovers for the next frame, after a pause.
        assert parser.feed(raw, now=1.0) == [decode_frame(raw)], f"bit {bit} of byte {i}"


@pytest.mark.parametrize("vec", VECTORS["invalid"], ids=lambda v: v["name"])
def test_invalid_frames_are_rejected(vec):
    raw = bytes.fromhex(vec["frame"])
    with pytest.raises(FrameError):
        decode_frame(raw)
    assert FrameParser().feed(raw) == []


def test_exchanges_match_the_virtual_node():
    """The conversation the C node also reproduces byte for byte (firmware/test)."""
    spec = VECTORS["node"]
    node = VirtualNode(
        spec["address"],
        spec["kind"],
        spec["lo"],
        spec["hi"],
        spec["home"],
        steps_per_unit=spec["steps_per_unit"],
        instant=False,
        endstop=spec["endstop"],
    )
    for ex in VECTORS["exchanges"]:
        reply = node.handle(bytes.fromhex(ex["request"]))
        assert (reply or b"").hex() == ex["reply"], ex["name"]


frames = st.builds(
    Frame,
    st.integers(0, 255),
    st.integers(0, 255),
    st.integers(0, 255),
    st.binary(max_size=bus.MAX_PAYLOAD),
)


@given(frames)
def test_encode_decode_round_trip(frame):
    raw = encode_frame(frame)
    assert len(raw) == len(frame.payload) + 7
    assert decode_frame(raw) == frame


@given(st.lists(frames, max_size=8), st.binary(max_size=20))
def test_stream_parser_splits_back_to_back_frames(items, junk):
    # Junk before the first frame (without a start byte) is skipped.
    junk = junk.replace(bytes((bus.SOF,)), b"")
    stream = junk + b"".join(encode_frame(f) for f in items)
    parser = FrameParser()
    got = []
    for i in range(0, len(stream), 5):  # arbitrary chunking
        got += parser.feed(stream[i : i + 5])
    assert got == items


def test_encode_refuses_oversized():
    with pytest.raises(ValueError):
        encode_frame(Frame(1, bus.HOST, bus.PING, bytes(33)))
    with pytest.raises(ValueError):
        encode_frame(Frame(256, bus.HOST, bus.PING))


def test_micro_units():
    assert bus.to_micro(0.5) == 500_000
    assert bus.to_micro(-1e-6) == -1
    for bad in (math.nan, math.inf, 2148.0, -2148.0):
        with pytest.raises(ValueError):
            bus.to_micro(bad)


# ----------------------------------------------------------------------------- virtual nodes
def robot_bus(**kw) -> VirtualBus:
    return VirtualBus(
        [
            VirtualNode(1, "rotary_stepper", -1.5, 1.5, 0.0, name="R0.yaw", **kw),
            VirtualNode(2, "linear_stepper", 0.0, 0.2, 0.05, name="P1.x", **kw),
            VirtualNode(3, "load_cell", -0.5, 0.5, 0.0, name="S0.bend_pitch"),
        ]
    )


def test_virtual_bus_moves_instantly_and_refuses_out_of_limits():
    b = robot_bus()
    assert b.ping(1).kind == "rotary_stepper"
    assert b.ping(2).unit == "m"
    b.set_target(1, 0.25)
    assert b.read_state(1) == pytest.approx(0.25, abs=1e-6)
    with pytest.raises(NodeError) as err:
        b.set_target(1, 1.6)
    assert err.value.status == bus.OUT_OF_LIMITS
    assert "R0.yaw" in str(err.value) and "address 1" in str(err.value)
    assert b.read_state(1) == pytest.approx(0.25, abs=1e-6)
    with pytest.raises(NodeError) as err:
        b.set_target(3, 0.1)
    assert err.value.status == bus.UNSUPPORTED


def test_virtual_node_follows_a_trapezoid():
    node = VirtualNode(1, "rotary_stepper", -2, 2, 0, instant=False, max_speed=1.0, max_accel=4.0)
    b = VirtualBus([node])
    b.set_target(1, 1.0)
    t, last_v, peak = 0.0, 0.0, 0.0
    while b.state(1).moving and t < 5:
        b.advance(0.01)
        t += 0.01
        v = node.vel / node.steps_per_unit
        assert abs(v) <= 1.0 + 1e-9
        assert abs(v - last_v) <= 4.0 * 0.01 + 1e-6
        peak, last_v = max(peak, abs(v)), v
    assert b.read_state(1) == pytest.approx(1.0, abs=1e-6)
    assert peak == pytest.approx(1.0, rel=1e-3)
    assert t == pytest.approx(1.0 / 1.0 + 1.0 / 4.0, abs=0.05)  # d/v + v/a


def test_virtual_sensor_reading():
    b = robot_bus()
    b.nodes[3].set_sensor(0.125)
    reading = b.read_sensor(3)
    assert reading.value == pytest.approx(0.125)
    assert reading.raw == 125_000  # one count per micro-radian by default
    assert b.read_state(3) == pytest.approx(0.125)
    b.home(3)  # tare
    assert b.read_sensor(3).value == 0.0


def test_homing_required_where_there_is_an_endstop():
    b = VirtualBus([VirtualNode(1, endstop=True)])
    with pytest.raises(NodeError) as err:
        b.set_target(1, 0.1)
    assert err.value.status == bus.NOT_HOMED
    b.home(1)
    b.set_target(1, 0.1)
    assert b.state(1).homed


def test_silent_node_times_out_and_everything_stops():
    b = robot_bus(instant=False, max_speed=0.01, max_accel=1.0)
    b.set_target(1, 1.0)
    b.set_target(2, 0.15)
    b.advance(0.1)
    b.nodes[2].alive = False
    with pytest.raises(NodeTimeout) as err:
        b.read_state(2)
    assert err.value.address == 2 and err.value.name == "P1.x"
    assert "'P1.x' (address 2)" in str(err.value) and "STOP" in str(err.value)
    state = b.state(1)
    assert state.stopped
    b.advance(1.0)
    assert not b.state(1).moving


def test_unknown_address_times_out():
    with pytest.raises(NodeTimeout, match="address 9"):
        robot_bus().ping(9)


def test_mixed_bus_routes_by_address():
    physical = VirtualBus([VirtualNode(2, "linear_stepper", 0.0, 0.2, 0.05)], names={2: "P1.x"})
    virtual = {1: VirtualNode(1, "rotary_stepper", -1, 1, 0)}
    b = MixedBus(virtual, physical, names={1: "R0.yaw"})
    b.set_target(1, 0.5)
    b.set_target(2, 0.1)
    assert b.read_state(1) == pytest.approx(0.5)
    assert b.read_state(2) == pytest.approx(0.1)
    assert physical.nodes[2].position == pytest.approx(0.1)
    b.stop_all()
    assert b.state(1).stopped and b.state(2).stopped
    assert b.describe(2) == "node 'P1.x' (address 2)"


def test_set_limits_narrows_only():
    b = robot_bus()
    b.set_limits(1, -0.5, 0.5)
    with pytest.raises(NodeError):
        b.set_target(1, 0.6)
    with pytest.raises(NodeError) as err:
        b.set_limits(1, -2.0, 0.5)
    assert err.value.status == bus.OUT_OF_LIMITS
    b.set_limits(1, -1.5, 1.5)  # back to the compiled limits
    b.set_target(1, 0.6)
