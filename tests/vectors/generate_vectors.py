"""Regenerate protocol_vectors.json from the Python implementation (mperl_compiler.runtime.bus).

The JSON is checked in: the C unit tests and the Python tests both read it, so a change
here is a change of the wire protocol.  Run from the repository root:
    python tests/vectors/generate_vectors.py
"""

from __future__ import annotations

import json
import struct
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from mperl_compiler.runtime import bus  # noqa: E402

H = bus.HOST


def i32(v: int) -> bytes:
    return struct.pack("<i", v)


def frame(dst: int, src: int, cmd: int, payload: bytes = b"") -> bytes:
    return bus.encode_frame(bus.Frame(dst, src, cmd, payload))


def vector(name: str, raw: bytes, meaning: str, **fields: object) -> dict[str, object]:
    f = bus.decode_frame(raw)
    return {
        "name": name,
        "frame": raw.hex(),
        "dst": f.dst,
        "src": f.src,
        "cmd": f.cmd,
        "payload": f.payload.hex(),
        "meaning": meaning,
        "fields": fields,
    }


FRAMES = [
    vector("ping node 1", frame(1, H, bus.PING), "PING node 1", command="PING"),
    vector(
        "set target node 1",
        frame(1, H, bus.SET_TARGET, i32(500000)),
        "SET_TARGET node 1 to 0.5 rad",
        command="SET_TARGET",
        target_micro=500000,
        target_si=0.5,
    ),
    vector(
        "set negative target",
        frame(2, H, bus.SET_TARGET, i32(-1)),
        "SET_TARGET node 2 to -1e-6 m",
        command="SET_TARGET",
        target_micro=-1,
        target_si=-1e-6,
    ),
    vector("read state", frame(3, H, bus.READ_STATE), "READ_STATE node 3", command="READ_STATE"),
    vector(
        "state reply",
        frame(
            H,
            3,
            bus.READ_STATE | bus.REPLY,
            bytes((0,))
            + i32(-123456)
            + i32(2500)
            + struct.pack("<H", bus.FLAG_HOMED | bus.FLAG_MOVING)
            + bytes((4,))
            + struct.pack("<H", 0x0102),
        ),
        "node 3: OK, at -0.123456, moving at 0.0025/s, homed and moving, 4 frames dropped,"
        " boot count 258",
        command="READ_STATE",
        status="OK",
        position_micro=-123456,
        velocity_micro=2500,
        flags=bus.FLAG_HOMED | bus.FLAG_MOVING,
        rx_errors=4,
        boot=258,
    ),
    vector(
        "sensor reply",
        frame(H, 3, bus.READ_SENSOR | bus.REPLY, bytes((0,)) + i32(-8388608) + i32(-250000)),
        "node 3 load cell: raw -8388608 (HX711 full scale), calibrated -0.25 rad",
        command="READ_SENSOR",
        status="OK",
        raw_counts=-8388608,
        value_micro=-250000,
    ),
    vector(
        "set limits",
        frame(1, H, bus.SET_LIMITS, i32(-1000000) + i32(1000000)),
        "SET_LIMITS node 1 to [-1, 1] rad",
        command="SET_LIMITS",
        lo_micro=-1000000,
        hi_micro=1000000,
    ),
    vector(
        "broadcast stop",
        frame(bus.BROADCAST, H, bus.STOP),
        "STOP every node (no reply)",
        command="STOP",
    ),
    vector("home node 4", frame(4, H, bus.HOME), "HOME node 4", command="HOME"),
    vector(
        "refusal",
        frame(H, 1, bus.SET_TARGET | bus.REPLY, bytes((bus.OUT_OF_LIMITS,))),
        "node 1 refuses SET_TARGET: OUT_OF_LIMITS",
        command="SET_TARGET",
        status="OUT_OF_LIMITS",
    ),
    vector(
        "start bytes in payload",
        frame(5, H, bus.SET_TARGET, bytes((0xA5, 0xA5, 0xA5, 0x00))),
        "SET_TARGET node 5 to 0x00a5a5a5: payload bytes equal to SOF need no stuffing",
        command="SET_TARGET",
        target_micro=0x00A5A5A5,
    ),
    vector(
        "longest frame",
        frame(126, H, 0x42, bytes(range(32))),
        "command 0x42 (unknown) to node 126 with the largest payload, 32 bytes",
        command="0x42",
    ),
]

good = frame(1, H, bus.PING)
INVALID = [
    {
        "name": "bad crc",
        "frame": (good[:-1] + bytes((good[-1] ^ 0x01,))).hex(),
        "reason": "bad CRC",
    },
    {
        "name": "length over 32",
        "frame": (bytes((bus.SOF, 1, H, 0x42, 33)) + bytes(33) + b"\x00\x00").hex(),
        "reason": "bad length",
    },
    {
        "name": "truncated",
        "frame": frame(1, H, bus.SET_TARGET, i32(7))[:-3].hex(),
        "reason": "truncated",
    },
    {"name": "bad start byte", "frame": (bytes((0x5A,)) + good[1:]).hex(), "reason": "bad start"},
]

# A stateful conversation with one node (node 2 of firmware/test/test_robot_nodes.h).
NODE = {
    "address": 2,
    "kind": "linear_stepper",
    "unit": "m",
    "lo": 0.0,
    "hi": 0.2,
    "home": 0.05,
    "steps_per_unit": 400000.0,
    "endstop": False,
    "header": "firmware/test/test_robot_nodes.h",
}


def conversation() -> list[dict[str, object]]:
    node = bus.VirtualNode(
        NODE["address"],
        NODE["kind"],
        NODE["lo"],
        NODE["hi"],
        NODE["home"],
        steps_per_unit=NODE["steps_per_unit"],
        instant=False,
        endstop=NODE["endstop"],
    )
    a = NODE["address"]
    bad = bytearray(frame(a, H, bus.READ_STATE))
    bad[-1] ^= 0x80
    steps = [
        ("ping", frame(a, H, bus.PING)),
        ("state at power-up", frame(a, H, bus.READ_STATE)),
        ("sensor of a stepper: its step counter", frame(a, H, bus.READ_SENSOR)),
        ("ping with a payload", frame(a, H, bus.PING, b"\x00")),
        ("unknown command", frame(a, H, 0x42)),
        ("set target, 3-byte payload", frame(a, H, bus.SET_TARGET, b"\x01\x02\x03")),
        ("target above hi", frame(a, H, bus.SET_TARGET, i32(200001))),
        ("target below lo", frame(a, H, bus.SET_TARGET, i32(-1))),
        ("limits wider than compiled", frame(a, H, bus.SET_LIMITS, i32(0) + i32(300000))),
        ("limits lo > hi", frame(a, H, bus.SET_LIMITS, i32(100000) + i32(50000))),
        ("narrow the limits", frame(a, H, bus.SET_LIMITS, i32(20000) + i32(100000))),
        ("target outside the narrowed limits", frame(a, H, bus.SET_TARGET, i32(150000))),
        ("target at the narrowed hi", frame(a, H, bus.SET_TARGET, i32(100000))),
        ("limits while moving", frame(a, H, bus.SET_LIMITS, i32(20000) + i32(90000))),
        ("home while moving", frame(a, H, bus.HOME)),
        ("addressed to another node", frame(5, H, bus.PING)),
        ("not from the host", frame(a, 3, bus.PING)),
        ("a reply, not a request", frame(a, H, bus.PING | bus.REPLY, b"\x00")),
        ("broadcast stop", frame(bus.BROADCAST, H, bus.STOP)),
        ("state after stop", frame(a, H, bus.READ_STATE)),
        ("stop", frame(a, H, bus.STOP)),
        ("target back home", frame(a, H, bus.SET_TARGET, i32(50000))),
        ("home", frame(a, H, bus.HOME)),
        ("a frame with a bad crc", bytes(bad)),
        ("state counts the bad frame", frame(a, H, bus.READ_STATE)),
    ]
    out = []
    for name, req in steps:
        reply = node.handle(req)
        item: dict[str, object] = {
            "name": name,
            "request": req.hex(),
            "reply": reply.hex() if reply else "",
        }
        if reply:
            item["status"] = bus.STATUS_NAMES[bus.decode_frame(reply).status]
        out.append(item)
    return out


def main() -> None:
    data = {
        "protocol": "mperl node bus, version 1 (docs/protocol.md)",
        "crc": {"name": "CRC-16/CCITT-FALSE", "input_ascii": "123456789", "crc": "29b1"},
        "frames": FRAMES,
        "invalid": INVALID,
        "node": NODE,
        "exchanges": conversation(),
    }
    path = Path(__file__).with_name("protocol_vectors.json")
    path.write_text(json.dumps(data, indent=1) + "\n")


if __name__ == "__main__":
    main()
