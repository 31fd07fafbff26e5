"""The host's buses: what the controller asks of the nodes in SI units (``Bus``), over
simulated nodes (``VirtualBus``), a serial line (``SerialBus``) or both (``MixedBus``).

Self-contained (the standard library and numpy; pyserial only when a ``SerialBus`` is
opened); every public method takes and returns SI units (rad, m)."""

from __future__ import annotations

import struct
import threading
import time
from collections.abc import Iterable, Mapping

from ..errors import BusError, FrameError, NodeError, NodeRestarted, NodeTimeout
from ..hardware import BROADCAST, HOST, MAX_NODE
from .emulator import VirtualNode
from .protocol import (
    COMMAND_NAMES,
    FLAG_HOMING,
    FLAG_WATCHDOG_RESET,
    HOME,
    KIND_NAMES,
    OK,
    PING,
    READ_SENSOR,
    READ_STATE,
    REPLY,
    SET_LIMITS,
    SET_TARGET,
    STATUS_NAMES,
    STOP,
    UNIT_NAMES,
    Frame,
    FrameParser,
    NodeInfo,
    NodeState,
    SensorReading,
    _i32,
    decode_frame,
    encode_frame,
    from_micro,
    to_micro,
)
from .transports import open_serial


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
