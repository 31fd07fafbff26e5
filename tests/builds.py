"""Shared helper for the tests of the build's outputs: compile a source with ``mperlc`` into
the test run's folder (once per source and run, whichever worker asks first: the others wait
for it and read the same build) and import the controller it wrote."""

from __future__ import annotations

import atexit
import fcntl
import importlib.util
import json
import os
import shutil
import sys
import tempfile
from functools import cache
from pathlib import Path

import numpy as np

from mperl_compiler import cli

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted(p.stem for p in (ROOT / "examples").glob("*.mperl"))
# Robots outside the examples (a 3-RRR, a linear delta, another 8-cable robot), as paths.
OTHERS = sorted(str(p) for p in (ROOT / "tests" / "other_robots").glob("*.mperl"))


@cache
def _folder() -> Path:
    """The run's build folder (``MPERL_TEST_BUILDS``, made and removed by ``conftest.py``
    in the main process and inherited by xdist's workers), else one of this process."""
    if os.environ.get("MPERL_TEST_BUILDS"):
        return Path(os.environ["MPERL_TEST_BUILDS"])
    folder = Path(tempfile.mkdtemp(prefix="mperl-test-builds-"))
    atexit.register(shutil.rmtree, folder, True)
    return folder


@cache
def build(source: str) -> Path:
    """The build folder of ``source`` (an example's stem, or a path to a ``.mperl`` file)."""
    path = source_path(source)
    out = _folder() / path.stem
    # One worker compiles, the others wait on the lock: mperlc writes the folder whole
    # (atomically), so one that exists is complete.
    with open(out.with_name(f"{out.name}.lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not out.is_dir():
            code = cli.main([str(path), "-o", str(out)])
            assert code == 0, f"mperlc {path} failed ({code})"
    return out


def source_path(source: str) -> Path:
    return ROOT / "examples" / f"{source}.mperl" if "/" not in source else Path(source)


def report(source: str) -> dict:
    folder = build(source)
    (path,) = [p for p in folder.glob("*.json")]
    return json.loads(path.read_text())


@cache
def controller(source: str):
    """The build's ``<module>.py``, imported as ``built_<module>``."""
    folder = build(source)
    module = report(source)["module"]
    spec = importlib.util.spec_from_file_location(f"built_{module}", folder / f"{module}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


_RECORD = np.dtype([("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attr", "<u2")])


def stl_triangles(path: Path) -> np.ndarray:
    """A binary STL's triangles, ``(m, 3, 3)`` float64 (read here, not by the code under test)."""
    raw = path.read_bytes()
    (count,) = np.frombuffer(raw[80:84], dtype="<u4")
    records = np.frombuffer(raw[84:], dtype=_RECORD, count=int(count))
    return records["vertices"].astype(np.float64)


def volume(tris: np.ndarray) -> float:
    """The enclosed volume of closed shells (sum of signed tetrahedra)."""
    return float(np.sum(np.einsum("ij,ij->i", tris[:, 0], np.cross(tris[:, 1], tris[:, 2]))) / 6)
