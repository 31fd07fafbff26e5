"""The host side of the node bus: frames, CRC, simulated nodes and the serial transport.

Self-contained (the standard library and numpy; pyserial only when a ``SerialBus`` is
opened), so that the controller backend can inline it into the generated module.  The wire
protocol is ``docs/protocol.md``; ``tests/vectors/protocol_vectors.json`` holds the frames
that this module and the C firmware must both agree on.

Positions cross the bus as signed 32-bit micro-units, 1e-6 rad or 1e-6 m; every public
method here takes and returns SI units (rad, m).
"""

from __future__ import annotations

import math
import struct
import threading
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from .hardware import BROADCAST, HOST, KIND_UNITS, MAX_NODE, MICRO, STEPPER_KINDS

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

KINDS = {
    "rotary_stepper": 1,
    "linear_stepper": 2,
    "spool": 3,
    "rotary_encoder": 4,
    "linear_encoder": 5,
    "load_cell": 6,
}
KIND_NAMES = {v: k for k, v in KINDS.items()}
UNITS = {"rad": 0, "m": 1}
UNIT_NAMES = {v: k for k, v in UNITS.items()}


# ----------------------------------------------------------------------------- errors
# inline: strip-begin
from .core import MperlError  # noqa: E402 (an inlined controller has it above)

# inline: strip-end


class BusError(MperlError):
    """Something went wrong on the node bus."""


class FrameError(BusError):
    """Bytes that are not a well-formed frame."""


class NodeTimeout(BusError):
    """A node did not answer, even after the retries; every node has been sent STOP."""

    def __init__(self, message: str, address: int, name: str | None, command: int) -> None:
        super().__init__(message)
        self.address = address
        self.name = name
        self.command = command


class NodeError(BusError):
    """A node answered, and refused the command (``status`` says why); or the host found
    the node in a state it did not put it in (``NodeRestarted``)."""

    def __init__(
        self, message: str, address: int, name: str | None, command: int, status: int
    ) -> None:
        super().__init__(message)
        self.address = address
        self.name = name
        self.command = command
        self.status = status


class NodeRestarted(NodeError):
    """A node restarted (its boot count changed, or it reports a watchdog reset) or lost its
    reference (homed before, unhomed now, no HOME sent): its position is no longer the one
    the host knows.  Every node has been sent STOP.  ``status`` is -1: the node refused
    nothing; the host found it so."""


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
            buf = self._buf
            if not buf:
                if byte == SOF:
                    buf.append(byte)
                continue
            buf.append(byte)
            if len(buf) == 5 and buf[4] > MAX_PAYLOAD:
                buf.clear()
                self.errors += 1
            elif len(buf) >= 5 and len(buf) == buf[4] + 7:
                try:
                    frames.append(decode_frame(bytes(buf)))
                except FrameError:
                    self.errors += 1
                buf.clear()
        return frames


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


# ----------------------------------------------------------------------------- virtual node
_F32 = np.float32


def _round_f32(x: np.float32) -> int:
    """The firmware's round_to_i32: add or subtract 0.5f in single precision, truncate."""
    if x >= _F32(2147483520.0):
        return 2**31 - 1
    if x <= _F32(-2147483520.0):
        return -(2**31)
    return int(x + _F32(0.5)) if x >= 0 else int(x - _F32(0.5))


class VirtualNode:
    """A simulated node: it speaks the protocol (``handle``) with the firmware's semantics.

    Positions are kept in steps (``steps_per_unit``; None: one step per micro-unit) and
    converted in single precision exactly as the firmware does.  ``instant=True`` moves to an
    accepted target at once; otherwise the position follows a trapezoidal profile at
    ``max_speed``/``max_accel`` (SI units) as ``advance(dt)`` is called.  A stepper with
    ``endstop=True`` starts unhomed; a virtual HOME is instantaneous.
    """

    def __init__(
        self,
        address: int,
        kind: str = "rotary_stepper",
        lo: float = -math.pi,
        hi: float = math.pi,
        home: float = 0.0,
        *,
        unit: str | None = None,
        steps_per_unit: float | None = None,
        max_speed: float = math.inf,
        max_accel: float = math.inf,
        instant: bool = True,
        endstop: bool = False,
        name: str | None = None,
        boot: int = 0,
    ) -> None:
        if kind not in KINDS:
            raise ValueError(f"unknown node kind {kind!r} (kinds: {', '.join(KINDS)})")
        if not 1 <= address <= MAX_NODE:
            raise ValueError(f"address {address} is outside 1..{MAX_NODE}")
        self.address = address
        self.kind = kind
        self.unit = unit or KIND_UNITS[kind]
        self.name = name
        self.stepper = kind in STEPPER_KINDS
        self.cfg_lo, self.cfg_hi, self.cfg_home = to_micro(lo), to_micro(hi), to_micro(home)
        if not self.cfg_lo <= self.cfg_home <= self.cfg_hi or self.cfg_lo >= self.cfg_hi:
            raise ValueError(f"node {address}: need lo < hi and home in [lo, hi]")
        spu = _F32(steps_per_unit if steps_per_unit is not None else MICRO)
        self._steps_per_micro = spu / _F32(MICRO)
        self._micro_per_step = _F32(MICRO) / spu
        self.steps_per_unit = float(spu)
        self.max_speed = max_speed * float(spu)  # steps/s
        self.max_accel = max_accel * float(spu)  # steps/s^2
        self.instant = instant
        self.has_endstop = self.stepper and endstop
        self.alive = True  # False: the node no longer answers (a pulled cable)
        self.boot = boot & 0xFFFF  # READ_STATE's boot count (the firmware's hal_boot_count)
        self._power_up()

    def _power_up(self) -> None:
        """The state at power-up: compiled limits, at home, unhomed if it has an endstop."""
        self.lo, self.hi = self.cfg_lo, self.cfg_hi
        self._update_step_limits()
        self.home_steps = self._to_steps(self.cfg_home)
        self.pos = float(self.home_steps)  # steps; float while moving, whole at rest
        self.target = self.home_steps
        self.vel = 0.0  # steps/s
        self.latched = 0
        self.homed = not self.has_endstop
        self.sensor_raw = 0
        self.sensor_zero = 0
        self.rx_errors = 0
        self._parser = FrameParser()

    def restart(self) -> None:
        """A power cycle or reset: the node comes up at its home counter (wherever the motor
        really is), unhomed if it has an endstop, with the next boot count."""
        raw = self.sensor_raw  # the hardware still reads what it reads; the node re-zeroes
        self.boot = (self.boot + 1) & 0xFFFF
        self._power_up()
        self.sensor_raw = self.sensor_zero = raw

    # -- conversions, in single precision like the firmware
    def _to_steps(self, micro: int) -> int:
        return _round_f32(_F32(micro) * self._steps_per_micro)

    def _to_micro(self, steps: float) -> int:
        return _round_f32(_F32(steps) * self._micro_per_step)

    def _update_step_limits(self) -> None:
        self.lo_steps = self._to_steps(self.lo)
        if self._to_micro(self.lo_steps) < self.lo:
            self.lo_steps += 1
        self.hi_steps = self._to_steps(self.hi)
        if self._to_micro(self.hi_steps) > self.hi:
            self.hi_steps -= 1

    # -- the simulated world
    @property
    def position(self) -> float:
        """The position (or sensor value) in SI units."""
        return from_micro(self._position_micro())

    def _position_micro(self) -> int:
        if self.stepper:
            return self._to_micro(round(self.pos))
        counts = min(max(self.sensor_raw - self.sensor_zero, -(2**31)), 2**31 - 1)
        delta = _F32(counts) * self._micro_per_step
        return min(max(self.cfg_home + _round_f32(delta), -(2**31)), 2**31 - 1)  # saturates

    def set_sensor(self, value_si: float) -> None:
        """Make the sensor read ``value_si`` (sets the raw counts accordingly)."""
        counts = (to_micro(value_si) - self.cfg_home) * float(self._steps_per_micro)
        self.sensor_raw = self.sensor_zero + round(counts)

    def set_raw(self, raw: int) -> None:
        self.sensor_raw = raw

    @property
    def moving(self) -> bool:
        return self.stepper and (self.vel != 0.0 or self.pos != self.target)

    def advance(self, dt: float) -> None:
        """Let ``dt`` seconds pass: the motor follows its trapezoidal profile."""
        if not self.moving:
            return
        if self.instant or math.isinf(self.max_speed) or math.isinf(self.max_accel):
            self.pos, self.vel = float(self.target), 0.0
            return
        h = 0.001
        steps = max(1, math.ceil(dt / h))
        h = dt / steps
        a, vmax = self.max_accel, self.max_speed
        for _ in range(steps):
            d = self.target - self.pos
            if abs(d) < 0.5 and abs(self.vel) <= a * h * 2:
                self.pos, self.vel = float(self.target), 0.0
                return
            want = math.copysign(min(vmax, math.sqrt(2 * a * abs(d))), d)
            self.vel += max(-a * h, min(a * h, want - self.vel))
            self.pos += self.vel * h

    # -- the protocol
    def handle(self, data: bytes) -> bytes | None:
        """Bytes in, reply bytes out (None: no reply), exactly as the firmware answers."""
        if not self.alive:
            return None
        out = b""
        before = self._parser.errors
        for frame in self._parser.feed(data):
            reply = self.respond(frame)
            if reply is not None:
                out += encode_frame(reply)
        self.rx_errors = min(255, self.rx_errors + self._parser.errors - before)
        return out or None

    def respond(self, req: Frame) -> Frame | None:
        """One decoded request; the reply frame, or None where the node stays silent."""
        if req.cmd & REPLY or req.src != HOST or not self.alive:
            return None
        if req.dst == BROADCAST:
            if req.cmd == STOP and not req.payload:
                self._stop()
            return None
        if req.dst != self.address:
            return None
        payload = self._command(req.cmd, req.payload)
        return Frame(HOST, self.address, req.cmd | REPLY, payload)

    def _stop(self) -> None:
        if self.stepper:
            self.target = round(self.pos)
            if self.instant or not self.moving:
                self.pos, self.vel = float(self.target), 0.0
        self.latched |= FLAG_STOPPED

    def flags(self) -> int:
        f = self.latched
        if self.homed:
            f |= FLAG_HOMED
        if self.moving:
            f |= FLAG_MOVING
        pos = self._position_micro()
        if pos < self.lo or pos > self.hi:
            f |= FLAG_OUT_OF_RANGE
        return f

    def _command(self, cmd: int, p: bytes) -> bytes:
        n = len(p)
        if cmd == PING:
            if n:
                return bytes((BAD_LENGTH,))
            head = bytes((OK, PROTO_VERSION, KINDS[self.kind], UNITS[self.unit]))
            return head + _i32(self.cfg_lo) + _i32(self.cfg_hi) + _i32(self.cfg_home)
        if cmd == SET_TARGET:
            if n != 4:
                return bytes((BAD_LENGTH,))
            if not self.stepper:
                return bytes((UNSUPPORTED,))
            if self.latched & FLAG_FAULT:
                return bytes((FAULT,))
            if not self.homed:
                return bytes((NOT_HOMED,))
            (target,) = struct.unpack("<i", p)
            if not self.lo <= target <= self.hi:
                return bytes((OUT_OF_LIMITS,))
            steps = min(max(self._to_steps(target), self.lo_steps), self.hi_steps)
            self.target = steps
            self.latched &= ~(FLAG_STOPPED | FLAG_COMM_LOST)
            if self.instant:
                self.pos, self.vel = float(steps), 0.0
            return bytes((OK,))
        if cmd == READ_STATE:
            if n:
                return bytes((BAD_LENGTH,))
            if self.stepper:
                vel = _round_f32(_F32(int(self.vel)) * self._micro_per_step)
            else:
                vel = 0
            flags = struct.pack("<H", self.flags())
            return (
                bytes((OK,))
                + _i32(self._position_micro())
                + _i32(vel)
                + flags
                + bytes((self.rx_errors,))
                + struct.pack("<H", self.boot)
            )
        if cmd == READ_SENSOR:
            if n:
                return bytes((BAD_LENGTH,))
            raw = round(self.pos) if self.stepper else self.sensor_raw
            return bytes((OK,)) + _i32(raw) + _i32(self._position_micro())
        if cmd == SET_LIMITS:
            if n != 8:
                return bytes((BAD_LENGTH,))
            lo, hi = struct.unpack("<ii", p)
            if lo > hi:
                return bytes((BAD_ARGUMENT,))
            if lo < self.cfg_lo or hi > self.cfg_hi:
                return bytes((OUT_OF_LIMITS,))
            if self.moving:
                return bytes((BUSY,))
            self.lo, self.hi = lo, hi
            self._update_step_limits()
            return bytes((OK,))
        if cmd == STOP:
            if n:
                return bytes((BAD_LENGTH,))
            self._stop()
            return bytes((OK,))
        if cmd == HOME:
            if n:
                return bytes((BAD_LENGTH,))
            if not self.stepper:
                self.sensor_zero = self.sensor_raw
                return bytes((OK,))
            if self.moving:
                return bytes((BUSY,))
            self.latched &= ~(FLAG_STOPPED | FLAG_COMM_LOST | FLAG_FAULT)
            self.pos, self.vel, self.target = float(self.home_steps), 0.0, self.home_steps
            self.homed = True
            return bytes((OK,))
        return bytes((UNKNOWN_COMMAND,))


# ----------------------------------------------------------------------------- buses
class Bus:
    """What the controller asks of the nodes, in SI units, over any transport.

    A subclass provides ``_exchange`` (one request, its reply, with retries; NodeTimeout when
    the node stays silent) and ``_broadcast``.  A node that does not answer makes the bus
    send STOP to every node before the NodeTimeout reaches the caller.
    """

    def __init__(self, names: Mapping[int, str] | None = None) -> None:
        self.names: dict[int, str] = dict(names or {})
        self._seen: set[int] = set()  # nodes that have answered
        # What READ_STATE last said of each node, to see a restart: its boot count, whether
        # it reported a watchdog reset, whether it was homed (and not sent HOME since).
        self._boots: dict[int, int] = {}
        self._watchdog: dict[int, bool] = {}
        self._homed: dict[int, bool] = {}

    # -- transport, for subclasses
    def _exchange(self, address: int, cmd: int, payload: bytes) -> Frame:
        raise NotImplementedError

    def _broadcast(self, cmd: int, payload: bytes = b"") -> None:
        raise NotImplementedError

    def close(self) -> None:
        """Release the transport."""

    # -- naming and errors
    def describe(self, address: int) -> str:
        name = self.names.get(address)
        return f"node {name!r} (address {address})" if name else f"node at address {address}"

    def request(self, address: int, cmd: int, payload: bytes = b"") -> bytes:
        """Send one command; the reply's payload after its OK status byte.

        Raises NodeError when the node refuses, NodeTimeout (after sending STOP to every
        node) when it does not answer.
        """
        if not 1 <= address <= MAX_NODE:
            raise ValueError(f"address {address} is outside 1..{MAX_NODE}")
        try:
            reply = self._exchange(address, cmd, payload)
        except BusError:  # silent node, or a failed port: stop everything that still listens
            self._emergency_stop(address)
            raise
        self._seen.add(address)
        if reply.status != OK:
            what = STATUS_NAMES.get(reply.status, f"status 0x{reply.status:02x}")
            raise NodeError(
                f"{self.describe(address)} refused {COMMAND_NAMES.get(cmd, hex(cmd))}: {what}",
                address,
                self.names.get(address),
                cmd,
                reply.status,
            )
        return reply.payload[1:]

    def _reply(self, address: int, cmd: int, payload: bytes, size: int) -> bytes:
        """``request``, checking that the reply carries at least ``size`` bytes after its
        status (a short reply is a FrameError, never a struct.error)."""
        p = self.request(address, cmd, payload)
        if len(p) < size:
            raise FrameError(
                f"{self.describe(address)} answered {COMMAND_NAMES.get(cmd, hex(cmd))} with"
                f" {len(p)} bytes, {size} expected"
            )
        return p

    def _timeout(self, address: int, cmd: int, attempts: int) -> NodeTimeout:
        return NodeTimeout(
            f"{self.describe(address)} did not answer {COMMAND_NAMES.get(cmd, hex(cmd))}"
            f" after {attempts} attempts; STOP was sent to every node",
            address,
            self.names.get(address),
            cmd,
        )

    def _emergency_stop(self, silent: int) -> None:
        """Stop everything, best effort: broadcast, then each node that still answers."""
        for addr in sorted(self._seen - {silent}):
            try:
                self._exchange(addr, STOP, b"")
            except BusError:
                pass
        try:
            self._broadcast(STOP)
            self._broadcast(STOP)
        except (BusError, OSError):
            pass

    # -- the operations
    def ping(self, address: int) -> NodeInfo:
        """The node's kind, unit and compiled limits."""
        p = self._reply(address, PING, b"", 15)
        version, kind, unit = p[0], p[1], p[2]
        lo, hi, home = struct.unpack("<iii", p[3:15])
        return NodeInfo(
            address,
            version,
            KIND_NAMES.get(kind, f"kind {kind}"),
            UNIT_NAMES.get(unit, f"unit {unit}"),
            from_micro(lo),
            from_micro(hi),
            from_micro(home),
        )

    def set_target(self, address: int, value_si: float) -> None:
        """Move an actuator to ``value_si`` (rad or m); NodeError(OUT_OF_LIMITS) if refused."""
        self.request(address, SET_TARGET, _i32(to_micro(value_si)))

    def state(self, address: int) -> NodeState:
        """Position, velocity and flags of a node.

        Raises ``NodeRestarted`` (after sending STOP to every node) when the node has
        restarted since the last READ_STATE -- its boot count changed, it newly reports a
        watchdog reset -- or lost its reference: homed then, unhomed now, without a HOME
        sent since.  Once: the next READ_STATE takes the node as it now is."""
        p = self._reply(address, READ_STATE, b"", 11)
        pos, vel, flags, errors = struct.unpack("<iiHB", p[:11])
        boot = struct.unpack("<H", p[11:13])[0] if len(p) >= 13 else None
        state = NodeState(from_micro(pos), from_micro(vel), flags, errors, boot)
        why = self._restarted(address, state)
        if why:
            self.stop_all()
            raise NodeRestarted(
                f"{self.describe(address)} {why}: its position is no longer known (STOP was"
                " sent to every node; home the robot again)",
                address,
                self.names.get(address),
                READ_STATE,
                -1,
            )
        return state

    def forget(self, addresses: Iterable[int] | None = None) -> None:
        """Take these nodes (all: None) as they will next report themselves: after a
        deliberate restart, before homing again, no ``NodeRestarted``."""
        for table in (self._boots, self._watchdog, self._homed):
            for address in list(table) if addresses is None else list(addresses):
                table.pop(address, None)

    def _restarted(self, address: int, state: NodeState) -> str:
        """Why ``state`` shows a node restarted since its last READ_STATE ("" if it did not);
        records ``state`` as the last seen."""
        boot, watchdog = state.boot, bool(state.flags & FLAG_WATCHDOG_RESET)
        homing = bool(state.flags & FLAG_HOMING)
        why = ""
        if address in self._boots and boot is not None and boot != self._boots[address]:
            why = f"restarted (boot count {self._boots[address]} -> {boot})"
        elif watchdog and self._watchdog.get(address) is False:
            why = "was reset by its watchdog"
        elif self._homed.get(address) and not state.homed and not homing:
            why = "lost its reference (it is no longer homed)"
        if boot is not None:
            self._boots[address] = boot
        self._watchdog[address] = watchdog
        self._homed[address] = state.homed
        return why

    def read_state(self, address: int) -> float:
        """The node's position (a sensor node's reading) in SI units."""
        return self.state(address).position

    def read_sensor(self, address: int) -> SensorReading:
        """The raw and calibrated reading of a node's sensor (a stepper: its step counter)."""
        raw, value = struct.unpack("<ii", self._reply(address, READ_SENSOR, b"", 8)[:8])
        return SensorReading(raw, from_micro(value))

    def set_limits(self, address: int, lo: float, hi: float) -> None:
        """Narrow a node's limits (never beyond the ones compiled into it)."""
        self.request(address, SET_LIMITS, _i32(to_micro(lo)) + _i32(to_micro(hi)))

    def home(self, address: int) -> None:
        """Start homing (steppers with an endstop), or declare the present pose home."""
        self.request(address, HOME)
        self._homed[address] = False  # unhomed while it seeks its switch: not a restart

    def wait(
        self, addresses: Iterable[int], timeout: float = 10.0, poll: float = 0.02
    ) -> dict[int, NodeState]:
        """Poll until no node in ``addresses`` is moving or homing; their last states."""
        addrs = list(addresses)
        deadline = time.monotonic() + timeout
        while True:
            states = {a: self.state(a) for a in addrs}
            if not any(s.moving for s in states.values()):
                return states
            if time.monotonic() > deadline:
                busy = [self.describe(a) for a, s in states.items() if s.moving]
                self.stop_all()
                raise BusError(f"still moving after {timeout:g} s: {', '.join(busy)}")
            self.advance(poll)

    def advance(self, dt: float) -> None:
        """Let ``dt`` seconds pass (real time on hardware; simulated for virtual nodes)."""
        time.sleep(dt)

    def stop(self, address: int) -> None:
        """Stop one node (it decelerates and holds)."""
        self.request(address, STOP)

    def stop_all(self) -> None:
        """Stop every node: a broadcast STOP (sent twice: it is never acknowledged)."""
        self._broadcast(STOP)
        self._broadcast(STOP)


class VirtualBus(Bus):
    """A bus of simulated nodes; every command still goes through the frame codec."""

    def __init__(
        self,
        nodes: Iterable[VirtualNode] | Mapping[int, VirtualNode],
        names: Mapping[int, str] | None = None,
    ) -> None:
        items = nodes.values() if isinstance(nodes, Mapping) else nodes
        self.nodes: dict[int, VirtualNode] = {n.address: n for n in items}
        merged = {a: n.name for a, n in self.nodes.items() if n.name}
        merged.update(names or {})
        super().__init__(merged)

    def _exchange(self, address: int, cmd: int, payload: bytes) -> Frame:
        node = self.nodes.get(address)
        reply = node.handle(encode_frame(Frame(address, HOST, cmd, payload))) if node else None
        if reply is None:
            raise self._timeout(address, cmd, 1)
        return decode_frame(reply)

    def _broadcast(self, cmd: int, payload: bytes = b"") -> None:
        frame = encode_frame(Frame(BROADCAST, HOST, cmd, payload))
        for node in self.nodes.values():
            node.handle(frame)

    def advance(self, dt: float) -> None:
        for node in self.nodes.values():
            node.advance(dt)


class PosixSerial:
    """The few pyserial calls ``SerialBus`` makes, on a POSIX terminal device with the
    standard library alone (``termios``: raw 8N1 at ``baud``), for machines without
    pyserial (a Raspberry Pi's stock Python)."""

    def __init__(self, port: str, baudrate: int, timeout: float) -> None:
        import os
        import termios

        speed = getattr(termios, f"B{int(baudrate)}", None)
        if speed is None:
            raise ValueError(f"the terminal has no {baudrate} baud setting")
        self._os, self._termios = os, termios
        self.fd = os.open(port, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        try:
            attrs = termios.tcgetattr(self.fd)
            attrs[0] = 0  # iflag: no translation, no flow control
            attrs[1] = 0  # oflag: raw output
            attrs[2] = termios.CS8 | termios.CREAD | termios.CLOCAL  # 8N1, no modem lines
            attrs[3] = 0  # lflag: no echo, no canonical lines, no signals
            attrs[4] = attrs[5] = speed
            attrs[6][termios.VMIN], attrs[6][termios.VTIME] = 0, 0
            termios.tcsetattr(self.fd, termios.TCSANOW, attrs)
        except termios.error as e:  # not a terminal, or one refusing 8N1 at this speed
            os.close(self.fd)
            raise ValueError(f"{port} cannot be set to raw 8N1 at {baudrate} baud: {e}") from e
        self.timeout = timeout
        self.write_timeout = 1.0  # s, as pyserial's is set

    @property
    def in_waiting(self) -> int:
        import fcntl

        return struct.unpack("i", fcntl.ioctl(self.fd, self._termios.FIONREAD, b"\0" * 4))[0]

    def read(self, size: int) -> bytes:
        """Up to ``size`` bytes, waiting at most ``timeout`` seconds for the first."""
        import select

        out = b""
        deadline = time.monotonic() + (self.timeout or 0.0)
        while len(out) < size:
            remaining = deadline - time.monotonic()
            if remaining <= 0 and out:
                break
            ready, _, _ = select.select([self.fd], [], [], max(remaining, 0.0))
            if not ready:
                break
            chunk = self._os.read(self.fd, size - len(out))
            if not chunk:
                break
            out += chunk
        return out

    def write(self, data: bytes) -> int:
        import select

        view = memoryview(data)
        deadline = time.monotonic() + self.write_timeout
        while view:
            remaining = deadline - time.monotonic()
            if remaining <= 0:  # nobody is reading: as pyserial's SerialTimeoutException
                raise TimeoutError(f"write timed out with {len(view)} bytes unsent")
            select.select([], [self.fd], [], remaining)
            try:
                view = view[self._os.write(self.fd, view) :]
            except BlockingIOError:
                continue
        return len(data)

    def flush(self) -> None:
        self._termios.tcdrain(self.fd)

    def reset_input_buffer(self) -> None:
        self._termios.tcflush(self.fd, self._termios.TCIFLUSH)

    def close(self) -> None:
        self._os.close(self.fd)


def open_serial(port: str, baud: int, timeout: float):
    """The serial port: through pyserial where it is installed, else ``PosixSerial``."""
    try:
        import serial  # pyserial: any platform
    except ImportError:
        try:
            import termios  # noqa: F401  (POSIX)
        except ImportError:
            raise BusError(
                f"cannot open {port}: this platform needs pyserial (pip install pyserial)"
            ) from None
        return PosixSerial(port, baud, timeout)
    return serial.Serial(port, baudrate=baud, timeout=timeout, write_timeout=1.0)


class SerialBus(Bus):
    """Nodes on a serial line (RS-485 half duplex, or a UART): through pyserial where it is
    installed, else the standard library's ``termios`` (POSIX: Linux, macOS).

    Each request is sent up to ``1 + retries`` times.  The first try waits ``timeout``
    seconds for the reply, each retry ``backoff`` times longer than the one before (at most
    ``max_timeout``), after a short pause that grows the same way (a garbled line settles).
    With the defaults a silent node is given up after 0.25 + 0.5 + 1 + 2 = 3.75 s.  Why so
    long: a reply needs 2 ms on the wire at 115200 baud and the node answers within a
    millisecond, but the host's own scheduling is the slow part -- a loaded Raspberry Pi (or
    a busy CI machine running node simulators on ptys) has delivered replies 0.4-1.6 s late.
    A shorter ``timeout`` only makes the first try cheaper; the back-off keeps it working.

    Every command of the protocol is idempotent -- a repeated SET_TARGET, HOME, STOP or
    SET_LIMITS does what one does, and the queries PING, READ_STATE, READ_SENSOR change
    nothing -- so every command is retried and a late reply to an earlier try is as good as
    the awaited one.  The STOPs sent after a silent node get one try each, so that an
    emergency stop is quick.  ``echo=True`` discards the bytes an RS-485 adapter echoes back
    of its own transmission.
    """

    def __init__(
        self,
        port: str,
        baud: int = 115200,
        timeout: float = 0.25,
        retries: int = 3,
        *,
        names: Mapping[int, str] | None = None,
        echo: bool = False,
        backoff: float = 2.0,
        max_timeout: float = 2.0,
    ) -> None:
        super().__init__(names)
        self.port = port
        self.timeout = timeout
        self.retries = retries
        self.backoff = backoff
        self.max_timeout = max_timeout
        self.echo = echo
        self._lock = threading.RLock()
        self._hurry = False  # during an emergency stop: one quick try per node
        try:
            self._serial = open_serial(port, baud, timeout)
        except (OSError, ValueError) as e:  # pyserial's SerialException is an OSError
            raise BusError(f"cannot open serial port {port}: {e}") from e

    def close(self) -> None:
        self._serial.close()

    def _send(self, frame: bytes) -> None:
        self._serial.write(frame)
        self._serial.flush()
        if self.echo:
            self._serial.read(len(frame))

    def _exchange(self, address: int, cmd: int, payload: bytes) -> Frame:
        request = encode_frame(Frame(address, HOST, cmd, payload))
        attempts = 1 if self._hurry else 1 + max(0, self.retries)
        wait = self.timeout
        with self._lock:
            for attempt in range(attempts):
                if attempt:
                    time.sleep(min(wait, 0.01 * self.backoff**attempt))
                    wait = min(max(wait, wait * self.backoff), max(self.max_timeout, self.timeout))
                try:
                    self._serial.reset_input_buffer()  # bytes of an earlier, garbled try
                    self._send(request)
                    reply = self._await_reply(address, cmd | REPLY, wait)
                except OSError as e:  # pyserial's SerialException is an OSError
                    raise BusError(
                        f"serial port {self.port} failed talking to {self.describe(address)}: {e}"
                    ) from e
                if reply is not None:
                    return reply
        raise self._timeout(address, cmd, attempts)

    def _emergency_stop(self, silent: int) -> None:
        with self._lock:
            self._hurry = True
            try:
                super()._emergency_stop(silent)
            finally:
                self._hurry = False

    def _await_reply(self, address: int, cmd: int, wait: float | None = None) -> Frame | None:
        parser = FrameParser()
        deadline = time.monotonic() + (self.timeout if wait is None else wait)
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            self._serial.timeout = remaining
            data = self._serial.read(max(1, self._serial.in_waiting))
            for frame in parser.feed(data, time.monotonic()):
                if frame.dst == HOST and frame.src == address and frame.cmd == cmd:
                    return frame

    def _broadcast(self, cmd: int, payload: bytes = b"") -> None:
        with self._lock:
            try:
                self._send(encode_frame(Frame(BROADCAST, HOST, cmd, payload)))
            except OSError as e:
                raise BusError(f"serial port {self.port} failed: {e}") from e


class MixedBus(Bus):
    """Virtual nodes at some addresses, a physical bus for the rest."""

    def __init__(
        self,
        virtual: Mapping[int, VirtualNode] | VirtualBus,
        physical: Bus,
        names: Mapping[int, str] | None = None,
    ) -> None:
        self.virtual = virtual if isinstance(virtual, VirtualBus) else VirtualBus(virtual)
        self.physical = physical
        merged = {**physical.names, **self.virtual.names, **(names or {})}
        super().__init__(merged)
        self.physical.names = self.names
        self.virtual.names = self.names

    def _exchange(self, address: int, cmd: int, payload: bytes) -> Frame:
        if address in self.virtual.nodes:
            return self.virtual._exchange(address, cmd, payload)
        return self.physical._exchange(address, cmd, payload)

    def _broadcast(self, cmd: int, payload: bytes = b"") -> None:
        self.virtual._broadcast(cmd, payload)
        self.physical._broadcast(cmd, payload)

    def advance(self, dt: float) -> None:
        self.virtual.advance(0.0)
        self.physical.advance(dt)
        self.virtual.advance(dt)

    def close(self) -> None:
        self.physical.close()
