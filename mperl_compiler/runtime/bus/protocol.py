"""The node bus's wire protocol: commands, statuses, flags, node kinds, the CRC, frames
and their parser, micro-units, and the replies' meaning.

The protocol is ``docs/protocol.md``; ``tests/vectors/protocol_vectors.json`` holds the frames
that this module and the C firmware must both agree on.  Positions cross the bus as signed
32-bit micro-units, 1e-6 rad or 1e-6 m."""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from ..errors import FrameError
from ..hardware import (  # noqa: F401
    BROADCAST,
    HOST,
    KIND_CODES,
    KIND_UNITS,
    MAX_NODE,
    MICRO,
    STEPPER_KINDS,
    UNIT_CODES,
)

# ----------------------------------------------------------------------------- protocol
PROTO_VERSION = 1
SOF = 0xA5
MAX_PAYLOAD = 32
REPLY = 0x80
BYTE_TIMEOUT = 0.005  # s: a longer gap inside a frame drops it (node and host alike)

PING, SET_TARGET, READ_STATE, READ_SENSOR, SET_LIMITS, STOP, HOME = range(1, 8)
COMMAND_NAMES = {
    PING: "PING",
    SET_TARGET: "SET_TARGET",
    READ_STATE: "READ_STATE",
    READ_SENSOR: "READ_SENSOR",
    SET_LIMITS: "SET_LIMITS",
    STOP: "STOP",
    HOME: "HOME",
}

OK = 0x00
UNKNOWN_COMMAND = 0x01
BAD_LENGTH = 0x02
OUT_OF_LIMITS = 0x03
BUSY = 0x04
NOT_HOMED = 0x05
UNSUPPORTED = 0x06
FAULT = 0x07
BAD_ARGUMENT = 0x08
STATUS_NAMES = {
    OK: "OK",
    UNKNOWN_COMMAND: "UNKNOWN_COMMAND",
    BAD_LENGTH: "BAD_LENGTH",
    OUT_OF_LIMITS: "OUT_OF_LIMITS",
    BUSY: "BUSY",
    NOT_HOMED: "NOT_HOMED",
    UNSUPPORTED: "UNSUPPORTED",
    FAULT: "FAULT",
    BAD_ARGUMENT: "BAD_ARGUMENT",
}

FLAG_HOMED = 0x0001
FLAG_MOVING = 0x0002
FLAG_HOMING = 0x0004
FLAG_STOPPED = 0x0008
FLAG_ENDSTOP = 0x0010
FLAG_COMM_LOST = 0x0020
FLAG_FAULT = 0x0040
FLAG_SENSOR_FAULT = 0x0080
FLAG_OUT_OF_RANGE = 0x0100
FLAG_WATCHDOG_RESET = 0x0200

KINDS = dict(KIND_CODES)  # the hardware table's numbering (the C enum is rendered from it)
KIND_NAMES = {v: k for k, v in KINDS.items()}
UNITS = dict(UNIT_CODES)
UNIT_NAMES = {v: k for k, v in UNITS.items()}


# ----------------------------------------------------------------------------- framing
def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE: polynomial 0x1021, initial 0xFFFF, no reflection, no final xor."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


@dataclass(frozen=True)
class Frame:
    """One frame: destination, source, command (bit 7 set in a reply) and payload."""

    dst: int
    src: int
    cmd: int
    payload: bytes = b""

    @property
    def status(self) -> int:
        """A reply's status byte."""
        return self.payload[0] if self.payload else -1


def encode_frame(frame: Frame) -> bytes:
    """``A5 DST SRC CMD LEN PAYLOAD CRC_HI CRC_LO``, the CRC over DST..PAYLOAD."""
    for name in ("dst", "src", "cmd"):
        value = getattr(frame, name)
        if not 0 <= value <= 0xFF:
            raise ValueError(f"frame {name} {value} is not a byte")
    if len(frame.payload) > MAX_PAYLOAD:
        raise ValueError(f"payload of {len(frame.payload)} bytes exceeds {MAX_PAYLOAD}")
    body = bytes((frame.dst, frame.src, frame.cmd, len(frame.payload))) + bytes(frame.payload)
    return bytes((SOF,)) + body + crc16(body).to_bytes(2, "big")


def decode_frame(data: bytes) -> Frame:
    """Decode exactly one whole frame; raises FrameError on anything malformed."""
    data = bytes(data)
    if len(data) < 7:
        raise FrameError(f"truncated frame: {len(data)} bytes, at least 7 needed")
    if data[0] != SOF:
        raise FrameError(f"bad start byte 0x{data[0]:02x}, expected 0x{SOF:02x}")
    length = data[4]
    if length > MAX_PAYLOAD:
        raise FrameError(f"bad length {length}: at most {MAX_PAYLOAD}")
    if len(data) != length + 7:
        raise FrameError(f"bad length {length}: the frame has {len(data) - 7} payload bytes")
    got = int.from_bytes(data[-2:], "big")
    want = crc16(data[1:-2])
    if got != want:
        raise FrameError(f"bad CRC 0x{got:04x}, expected 0x{want:04x}")
    return Frame(data[1], data[2], data[3], data[5:-2])


class FrameParser:
    """Byte-at-a-time frame parser, the same state machine as the firmware's."""

    def __init__(self) -> None:
        self.errors = 0  # frames dropped: bad CRC, bad length or truncated
        self._buf = bytearray()
        self._last = 0.0

    def reset(self) -> None:
        self._buf.clear()

    def feed(self, data: bytes, now: float | None = None) -> list[Frame]:
        """Feed received bytes (``now`` in seconds drives the truncation timeout)."""
        frames: list[Frame] = []
        if now is not None:
            if self._buf and now - self._last > BYTE_TIMEOUT:
                self._buf.clear()
                self.errors += 1
            self._last = now
        for byte in data:
            frame = self._take(byte)
            if frame is not None:
                frames.append(frame)
        return frames

    def _take(self, byte: int) -> Frame | None:
        """One byte more: the frame it completes, if any (bytes before a SOF are skipped)."""
        buf = self._buf
        if not buf:
            if byte == SOF:
                buf.append(byte)
            return None
        buf.append(byte)
        frame = None
        if len(buf) == 5 and buf[4] > MAX_PAYLOAD:
            buf.clear()
            self.errors += 1
        elif len(buf) >= 5 and len(buf) == buf[4] + 7:
            try:
                frame = decode_frame(bytes(buf))
            except FrameError:
                self.errors += 1
            buf.clear()
        return frame


def _i32(value: int) -> bytes:
    return struct.pack("<i", value)


def to_micro(value_si: float) -> int:
    """SI units to the wire's micro-units; ValueError where 32 bits cannot hold it."""
    if not math.isfinite(value_si):
        raise ValueError(f"{value_si!r} is not a finite position")
    micro = round(value_si * MICRO)
    if not -(2**31) <= micro < 2**31:
        raise ValueError(f"{value_si!r} is outside the bus range (+-2147 rad or m)")
    return micro


def from_micro(micro: int) -> float:
    return micro / MICRO


# ----------------------------------------------------------------------------- replies
@dataclass(frozen=True)
class NodeInfo:
    """What PING tells: the node's build (kind, unit, compiled limits and home, in SI)."""

    address: int
    version: int
    kind: str
    unit: str
    lo: float
    hi: float
    home: float


@dataclass(frozen=True)
class NodeState:
    """READ_STATE: position (SI), velocity (SI/s), flags, dropped-frame count and the node's
    boot count (None from firmware older than the field)."""

    position: float
    velocity: float
    flags: int
    rx_errors: int
    boot: int | None = None

    @property
    def homed(self) -> bool:
        return bool(self.flags & FLAG_HOMED)

    @property
    def moving(self) -> bool:
        return bool(self.flags & FLAG_MOVING)

    @property
    def stopped(self) -> bool:
        return bool(self.flags & FLAG_STOPPED)


@dataclass(frozen=True)
class SensorReading:
    """READ_SENSOR: the raw reading (ADC/HX711 counts, or steps) and its calibrated value."""

    raw: int
    value: float
