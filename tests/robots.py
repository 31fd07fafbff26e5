"""Shared helpers for the kinematics tests: compile an example, import its controller, and
draw reachable targets without using the IK under test."""

from __future__ import annotations

import atexit
import importlib.util
import shutil
import sys
import tempfile
from functools import cache
from pathlib import Path

import numpy as np

from mperl_compiler import pipeline
from mperl_compiler.backends import controller
from mperl_compiler.frontend import load
from mperl_compiler.runtime.kinematics import Kinematics

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted((ROOT / "examples").glob("*.mperl"))
# The examples with a fixed design (synthesis chooses its own), in the order tables list them.
ROBOTS = [
    "single_scara",
    "dual_scara",
    "cable_robot",
    "delta",
    "gough_stewart",
    "arm6",
    "planar_3rpr",
]


@cache
def analysis(stem: str):
    path = ROOT / "examples" / f"{stem}.mperl"
    return pipeline.analyse(load(str(path)), {})


@cache
def _controllers() -> str:
    """This process's folder for generated controllers (its own: runs side by side, or one
    after a change, never read each other's), removed at exit."""
    folder = tempfile.mkdtemp(prefix="mperl-test-controllers-")
    atexit.register(shutil.rmtree, folder, True)
    return folder


@cache
def controller_module(stem: str, tmp: str | None = None):
    """Generate ``<stem>.py`` and import it the way a user would."""
    return import_controller(analysis(stem), tmp or _controllers(), "gen")


def import_controller(a, tmp: str, prefix: str):
    """Write the controller of analysis ``a`` into ``tmp`` and import it (as ``prefix_<module>``)."""
    out = Path(tmp)
    out.mkdir(parents=True, exist_ok=True)
    ((name, text),) = controller.emit(a, pipeline.VERSION).items()
    path = out / name
    path.write_text(text)
    spec = importlib.util.spec_from_file_location(f"{prefix}_{a.program.module}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def random_configurations(stem: str, count: int, seed: int = 0, spread: float = 0.5):
    """Random assembled configurations near home: every solvable variable perturbed, then
    projected back onto the closure constraints (by the closure solver alone, not by IK)."""
    a = analysis(stem)
    kin = Kinematics(a.runtime)
    rng = np.random.default_rng(seed)
    out = []
    span = np.where(np.isfinite(kin.hi - kin.lo), kin.hi - kin.lo, 2.0)
    tries = 0
    while len(out) < count and tries < count * 20:
        tries += 1
        x = a.home.copy()
        x[kin.solvable] += rng.uniform(-0.5, 0.5, kin.solvable.size) * spread * span[kin.solvable]
        x, ok = kin.project(np.clip(x, kin.lo, kin.hi))
        if not ok:
            continue
        # At a singular configuration the forward kinematics is not unique (a five-bar with
        # its elbows together lets the tip swing freely): such targets are not used.
        inside = np.all(x >= kin.lo - 1e-12) and np.all(x <= kin.hi + 1e-12)
        if inside and kin.min_singular_value(x) > 1e-3 and same_mode(kin, a.home, x):
            out.append(x)
    return kin, out


def same_mode(kin: Kinematics, home: np.ndarray, x: np.ndarray) -> bool:
    """Whether ``x`` is in home's assembly mode: its actuator values, reached from home with
    the passive joints following (as ``forward`` does), give ``x``'s end-effector pose back."""
    if not kin.closures:
        return True
    start = home.copy()
    start[kin.actuated] = x[kin.actuated]
    assembled, _, ok = kin.follow(home, start, np.random.default_rng(0))
    return bool(ok and kin.same_task_pose(kin.pose(assembled), kin.pose(x)))
