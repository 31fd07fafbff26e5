"""An emulated RS-485 bus for tests: pseudo terminals joined by a hub thread (every byte
one party writes reaches all the others), the firmware's ``node_host`` processes on them,
and the fixture that builds the firmware.  The hub takes an optional fault hook on the
host's line (``PtyHub.fault``), which the fault-injection tests set."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import threading
import time
import tty
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FIRMWARE = ROOT / "firmware"
NODE_HOST = FIRMWARE / "build" / "node_host"


class PtyHub:
    """A multi-drop bus of pseudo terminals, forwarded by a thread.

    ``fault`` (None: a clean line) maps each chunk of bytes read from a party, and whether
    it came from the host, to ``(chunk, delay in seconds)`` pairs: bytes dropped, corrupted,
    split or held back.  Held chunks stay in order behind each other."""

    POLL = 0.02  # s: the select timeout of a clean line
    FAULT_POLL = 0.005  # s: with a fault hook, held chunks are released this promptly

    def __init__(self) -> None:
        self.fault = None
        self._held: list[tuple[float, int, bytes]] = []  # (due, from fd, data)
        self._parties: list[int] = []
        self._keep: list[int] = []
        self._lock = threading.Lock()
        self._running = True
        self.host_path = self._new_pty(keep=True)
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _new_pty(self, keep: bool) -> str:
        master, slave = os.openpty()
        tty.setraw(slave)
        os.set_blocking(master, False)
        path = os.ttyname(slave)
        with self._lock:
            self._parties.append(master)
        if keep:
            self._keep.append(slave)
        else:
            self._pending = slave
        return path

    def add_node(self) -> tuple[str, int]:
        """A new pty for a node: its path, and our copy of the slave end (close it once the
        node has opened the path, so that the node's death reads as EIO here)."""
        path = self._new_pty(keep=False)
        return path, self._pending

    def _run(self) -> None:
        while self._running:
            with self._lock:
                parties = list(self._parties)
            host = parties[0] if parties else None  # the first pty is the host's
            self._release(parties)
            try:
                poll = self.POLL if self.fault is None and not self._held else self.FAULT_POLL
                readable, _, _ = select.select(parties, [], [], poll)
            except (OSError, ValueError):
                continue
            for fd in readable:
                try:
                    data = os.read(fd, 4096)
                except BlockingIOError:
                    continue
                except OSError:  # EIO: the node at the far end is gone
                    self._drop(fd)
                    continue
                self._receive(fd, data, parties, fd == host)

    def _release(self, parties: list[int]) -> None:
        """Forward the held chunks that are due."""
        if not self._held:
            return
        now = time.monotonic()
        due = [h for h in self._held if h[0] <= now]
        self._held = [h for h in self._held if h[0] > now]
        for _, src, data in due:
            self._forward(src, data, parties)

    def _receive(self, fd: int, data: bytes, parties: list[int], from_host: bool) -> None:
        """Bytes read from ``fd``: forwarded at once on a clean line, else through ``fault``."""
        fault = self.fault
        if fault is None:
            self._forward(fd, data, parties)
            return
        last = max([h[0] for h in self._held], default=0.0)
        for chunk, delay in fault(data, from_host):
            if delay <= 0 and not self._held:
                self._forward(fd, chunk, parties)
            else:  # kept in order behind what is held already
                last = max(last, time.monotonic() + delay)
                self._held.append((last, fd, chunk))

    def _forward(self, src: int, data: bytes, parties: list[int]) -> None:
        for other in parties:
            if other != src:
                try:
                    os.write(other, data)
                except OSError:  # full or gone: that party misses the bytes
                    pass

    def _drop(self, fd: int) -> None:
        with self._lock:
            if fd in self._parties:
                self._parties.remove(fd)
        os.close(fd)

    def close(self) -> None:
        self._running = False
        self._thread.join(timeout=2)
        for fd in self._parties + self._keep:
            try:
                os.close(fd)
            except OSError:
                pass


class Node:
    """A ``node_host`` process on a fresh pty of the hub: the firmware's test build by
    default, or ``executable`` (a robot header's build); with ``control``, commands to the
    simulated hardware go to its stdin (``control``)."""

    def __init__(
        self,
        hub: PtyHub,
        address: int,
        *extra: str,
        executable: str | Path = NODE_HOST,
        control: bool = True,
    ) -> None:
        path, slave = hub.add_node()
        self.address = address
        flags = ["--control-stdin"] if control else []
        self.proc = subprocess.Popen(
            [str(executable), "--node", str(address), "--device", path, *flags, *extra],
            stdin=subprocess.PIPE if control else None,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        assert self.proc.stdout is not None
        assert self.proc.stdout.readline().strip() == path  # it has opened the device
        os.close(slave)

    def control(self, line: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def kill(self) -> None:
        if self.proc.poll() is None:  # (a stopped process is woken to die)
            os.kill(self.proc.pid, signal.SIGCONT)
            self.proc.kill()
        self.proc.wait(timeout=5)
