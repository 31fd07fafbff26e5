"""A Python emulator of one node's firmware (``VirtualNode``): the same commands, replies,
limits, homing and faults as the C firmware in ``firmware/``, for simulated buses and tests."""

from __future__ import annotations

import math
import struct

import numpy as np

from ..hardware import BROADCAST, HOST, KIND_UNITS, MAX_NODE, MICRO, STEPPER_KINDS
from .protocol import (
    BAD_ARGUMENT,
    BAD_LENGTH,
    BUSY,
    FAULT,
    FLAG_COMM_LOST,
    FLAG_FAULT,
    FLAG_HOMED,
    FLAG_MOVING,
    FLAG_OUT_OF_RANGE,
    FLAG_STOPPED,
    HOME,
    KINDS,
    NOT_HOMED,
    OK,
    OUT_OF_LIMITS,
    PING,
    PROTO_VERSION,
    READ_SENSOR,
    READ_STATE,
    REPLY,
    SET_LIMITS,
    SET_TARGET,
    STOP,
    UNITS,
    UNKNOWN_COMMAND,
    UNSUPPORTED,
    Frame,
    FrameParser,
    _i32,
    encode_frame,
    from_micro,
    to_micro,
)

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
        """The reply payload of command ``cmd``: its payload's length checked first, as the
        firmware does, then its handler (``_HANDLERS``)."""
        if cmd not in _HANDLERS:
            return bytes((UNKNOWN_COMMAND,))
        size, handler = _HANDLERS[cmd]
        if len(p) != size:
            return bytes((BAD_LENGTH,))
        return handler(self, p)

    def _ping(self, p: bytes) -> bytes:
        head = bytes((OK, PROTO_VERSION, KINDS[self.kind], UNITS[self.unit]))
        return head + _i32(self.cfg_lo) + _i32(self.cfg_hi) + _i32(self.cfg_home)

    def _set_target(self, p: bytes) -> bytes:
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

    def _read_state(self, p: bytes) -> bytes:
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

    def _read_sensor(self, p: bytes) -> bytes:
        raw = round(self.pos) if self.stepper else self.sensor_raw
        return bytes((OK,)) + _i32(raw) + _i32(self._position_micro())

    def _set_limits(self, p: bytes) -> bytes:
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

    def _stop_command(self, p: bytes) -> bytes:
        self._stop()
        return bytes((OK,))

    def _home(self, p: bytes) -> bytes:
        if not self.stepper:
            self.sensor_zero = self.sensor_raw
            return bytes((OK,))
        if self.moving:
            return bytes((BUSY,))
        self.latched &= ~(FLAG_STOPPED | FLAG_COMM_LOST | FLAG_FAULT)
        self.pos, self.vel, self.target = float(self.home_steps), 0.0, self.home_steps
        self.homed = True
        return bytes((OK,))


# Each command's payload length and handler (the firmware's dispatch table).
_HANDLERS = {
    PING: (0, VirtualNode._ping),
    SET_TARGET: (4, VirtualNode._set_target),
    READ_STATE: (0, VirtualNode._read_state),
    READ_SENSOR: (0, VirtualNode._read_sensor),
    SET_LIMITS: (8, VirtualNode._set_limits),
    STOP: (0, VirtualNode._stop_command),
    HOME: (0, VirtualNode._home),
}
