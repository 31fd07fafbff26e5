"""The serial port a ``SerialBus`` talks through: pyserial where installed, else
``PosixSerial`` (the few calls it needs, on a POSIX terminal with the standard library)."""

from __future__ import annotations

import struct
import time

from ..errors import BusError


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
