"""``mperlc`` killed with SIGTERM mid-build leaves no hidden temporary folder, and the next
run sweeps the ones a harder kill (SIGKILL, a crash) left behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mperl_compiler import cli

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(os.name != "posix", reason="POSIX signals")


def hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_sigterm_mid_build_removes_the_temporary_folder(tmp_path):
    out = tmp_path / "build"
    proc = subprocess.Popen(
        [sys.executable, "-m", "mperl_compiler.cli", str(ROOT / "examples" / "delta.mperl")]
        + ["-o", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},
    )
    deadline = time.monotonic() + 120
    while not hidden(tmp_path) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    assert hidden(tmp_path), "the build never started writing"
    time.sleep(0.05)  # well into the writing
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    if proc.returncode == 0:  # the build won the race: nothing to test this time
        pytest.skip("the build finished before SIGTERM arrived")
    assert proc.returncode == 143, err
    assert "terminated" in err and "Traceback" not in err
    assert hidden(tmp_path) == [] and not out.exists()


def test_stale_temporary_folders_are_swept(tmp_path, monkeypatch):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".build.new-{dead.pid}-x1y2"  # its process is gone
    stale.mkdir()
    (stale / "half.stl").write_text("solid")
    alive = tmp_path / f".build.new-{os.getpid()}-a1b2"  # a build still running: kept
    alive.mkdir()
    other = tmp_path / ".other.new-1-zz"  # another output's: not ours to sweep
    other.mkdir()
    seen: list[list[str]] = []
    cli.write_atomically(tmp_path / "build", lambda fresh: seen.append(hidden(tmp_path)))
    assert stale.name not in seen[0] and not stale.exists()
    assert alive.exists() and other.exists()
    assert (tmp_path / "build" / cli.MARKER).exists()
