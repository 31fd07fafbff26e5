"""Carriage legs (an end effector riding passive joints of its own, held by cables): a
planar cable robot whose plate slides on an x-y table with a turntable, and a gantry hung
from four winches -- recognised from the frames, not by name, solved in closed form and
checked against the cable lengths computed here, ``|anchor - (p + R·attachment)|``, and by
round trips through ``forward``."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.frontend import load
from tests.robots import import_controller

ROOT = Path(__file__).resolve().parents[2]
PLANAR = (ROOT / "benchmarks" / "robots" / "cable4_planar.mperl").read_text()
# Its winches and the plate's corners (each Link leads from a corner to the plate's centre,
# so the corner is the link's offset negated), cable by cable.
PLANAR_ANCHORS = [(1, 0.75, 0), (-1, 0.75, 0), (-1, -0.75, 0), (1, -0.75, 0)]
PLANAR_CORNERS = [(0.1, -0.05, 0), (-0.1, -0.05, 0), (-0.1, 0.05, 0), (0.1, 0.05, 0)]

# A gantry (x, y, z slides, no turn) carrying a box hung from four winches on a ceiling.
GANTRY = """
Top = Link()
Frame = Prismatic(x in (-0.5, 0.5)) -> Prismatic(y in (-0.4, 0.4)) -> Prismatic(z in (0.2, 1.2)) -> Top
C1 = Cable(length in (0.1, 3), actuated)
C2 = Cable(length in (0.1, 3), actuated)
C3 = Cable(length in (0.1, 3), actuated)
C4 = Cable(length in (0.1, 3), actuated)
Leg1 = C1 -> Link(x=-0.1, y=-0.1, z=-0.05) -> Top
Leg2 = C2 -> Link(x=0.1, y=-0.1, z=-0.05) -> Top
Leg3 = C3 -> Link(x=0.1, y=0.1, z=-0.05) -> Top
Leg4 = C4 -> Link(x=-0.1, y=0.1, z=-0.05) -> Top
Anchor(Frame.head, (0, 0, 0))
Anchor(C1, (1, 1, 2))
Anchor(C2, (-1, 1, 2))
Anchor(C3, (-1, -1, 2))
Anchor(C4, (1, -1, 2))
EndEffector(Top)
Home(Top, (0, 0, 0.6), rpy=(0, 0, 0))
"""
GANTRY_ANCHORS = [(1, 1, 2), (-1, 1, 2), (-1, -1, 2), (1, -1, 2)]
GANTRY_CORNERS = [(0.1, 0.1, 0.05), (-0.1, 0.1, 0.05), (-0.1, -0.1, 0.05), (0.1, -0.1, 0.05)]


# The planar robot with its table turned 0.3 rad about z on the floor (the carriage's frame
# is no longer the world's; the plate's home turned with it).
TURNED = PLANAR.replace(
    "Anchor(Table.head, (0, 0, 0))", "Anchor(Table.head, (0, 0, 0), rpy=(0, 0, 0.3))"
).replace("rpy=(0, 0, 0))", "rpy=(0, 0, 0.3))")


def _compile(tmp_path, name: str, text: str):
    a = pipeline.analyse(load(f"{name}.mperl", text), {})
    return a, import_controller(a, str(tmp_path), name)


def _planar_pose(rng) -> np.ndarray:
    x, y, yaw = rng.uniform(-0.5, 0.5), rng.uniform(-0.35, 0.35), rng.uniform(-0.6, 0.6)
    T = np.eye(4)
    T[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    T[:3, 3] = (x, y, 0.0)
    return T


def _turned_pose(rng) -> np.ndarray:
    """``Rz(0.3)`` (the table's turn) times a pose of the table's own x, y and turn."""
    c, s = np.cos(0.3), np.sin(0.3)
    table = np.eye(4)
    table[:2, :2] = [[c, -s], [s, c]]
    return table @ _planar_pose(rng)


def _gantry_pose(rng) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = rng.uniform((-0.45, -0.35, 0.3), (0.45, 0.35, 1.1))
    return T


def _lengths(T: np.ndarray, anchors, corners) -> np.ndarray:
    """The cable lengths of pose ``T``: each winch's distance to its corner."""
    ends = T[:3, 3] + np.asarray(corners, dtype=float) @ T[:3, :3].T
    return np.linalg.norm(np.asarray(anchors, dtype=float) - ends, axis=1)


CASES = [
    ("planar", PLANAR, PLANAR_ANCHORS, PLANAR_CORNERS, _planar_pose),
    ("gantry", GANTRY, GANTRY_ANCHORS, GANTRY_CORNERS, _gantry_pose),
    ("turned", TURNED, PLANAR_ANCHORS, PLANAR_CORNERS, _turned_pose),
]


@pytest.mark.parametrize("name, text, anchors, corners, draw", CASES)
def test_cable_lengths_are_the_distances(tmp_path, name, text, anchors, corners, draw):
    a, mod = _compile(tmp_path, name, text)
    assert "carriage" in a.runtime and "legs" not in a.runtime
    robot = mod.Robot()
    kin = robot.kinematics
    assert isinstance(kin.legs, mod.CarriageLegs)
    order = [int(n.split(".")[0][1:]) - 1 for n in robot.actuators]  # C2.length -> cable 2
    anchors, corners = np.asarray(anchors)[order], np.asarray(corners)[order]
    rng = np.random.default_rng(3)
    for _ in range(40):
        T = draw(rng)
        expected = _lengths(T, anchors, corners)
        q = robot.inverse(T)
        np.testing.assert_allclose([q[n] for n in robot.actuators], expected, atol=1e-9)
        x = kin.solve_actuators(robot.joint_values, T)
        np.testing.assert_allclose(x[kin.actuated], expected, atol=1e-9)
        # Every variable, the cables' angles and the carriage's joints included.
        x = kin.legs.solve(T, robot.joint_values)
        assert kin.closure_error(x) < 1e-9
        assert np.max(np.abs(kin.pose(x) - T)) < 1e-9
        robot.actuate(q)  # (from here: forward starts from the current pose)
        assert np.max(np.abs(robot.forward(dict(zip(robot.actuators, expected))) - T)) < 1e-9
    values, reached = robot.inverse_many([draw(rng) for _ in range(10)])
    assert reached.all() and np.isfinite(values).all()


def test_the_carriage_refuses_what_it_cannot_take(tmp_path):
    """Beyond a slide's limit, or turned out of the table's plane: Unreachable (the lengths
    alone would exist for both)."""
    a, mod = _compile(tmp_path, "planar", PLANAR)
    robot = mod.Robot()
    kin = robot.kinematics
    beyond = np.eye(4)
    beyond[:3, 3] = (0.95, 0.0, 0.0)  # the table's x slide ends at 0.9
    tilted = np.eye(4)
    tilted[1:3, 1:3] = [[np.cos(0.2), -np.sin(0.2)], [np.sin(0.2), np.cos(0.2)]]
    for T in (beyond, tilted):
        assert kin.legs.solve(T, robot.joint_values) is None
        assert kin.solve_actuators(robot.joint_values, T) is None
    values, reached = robot.inverse_many([beyond, tilted, np.eye(4)])
    assert reached.tolist() == [False, False, True]
    with pytest.raises(mod.Unreachable):
        robot.inverse(beyond)


def test_forward_fits_the_lengths_by_least_squares(tmp_path):
    """Four lengths, three joints: lengths that no pose has (one cable 5 cm too long) do not
    assemble, and the closest fit is not reported as reached."""
    a, mod = _compile(tmp_path, "planar", PLANAR)
    robot = mod.Robot()
    legs = robot.kinematics.legs
    T = _planar_pose(np.random.default_rng(1))
    x = legs.solve(T, robot.joint_values)
    lengths = x[legs.actuators]
    fit = legs.forward(np.eye(4), lengths, 1e-10)
    assert fit.ok and np.max(np.abs(fit.T - T)) < 1e-9
    wrong = lengths + np.array([0.05, 0.0, 0.0, 0.0])
    assert not legs.forward(np.eye(4), wrong, 1e-10).ok


def test_other_cable_robots_keep_their_legs():
    """A cable robot whose platform hangs only from its cables is distance legs, as before."""
    a = pipeline.analyse(load(str(ROOT / "examples" / "cable_robot.mperl")), {})
    assert "legs" in a.runtime and "carriage" not in a.runtime


def test_the_controller_is_clean_and_stands_alone(tmp_path):
    """The planar cable robot's controller (with ``legs/carriage.py`` inlined) is formatted,
    lint-clean, and solves in a process of its own without ``mperl_compiler``."""
    a, mod = _compile(tmp_path, "planar", PLANAR)
    path = Path(mod.__file__)
    assert "# from mperl_compiler/runtime/legs/carriage.py" in path.read_text()
    ruff = shutil.which("ruff") or str(Path(sys.executable).parent / "ruff")
    for args in (["format", "--check"], ["check", "--select", "E,F,W", "--no-cache"]):
        done = subprocess.run(
            [ruff, *args, "--line-length", "100", str(path)], capture_output=True, text=True
        )
        assert done.returncode == 0, done.stdout + done.stderr
    script = (
        "import importlib.util, sys\n"
        f"spec = importlib.util.spec_from_file_location('planar', {str(path)!r})\n"
        "m = sys.modules['planar'] = importlib.util.module_from_spec(spec)\n"
        "spec.loader.exec_module(m)\n"
        "r = m.Robot(); T = r.pose.copy(); T[0, 3] += 0.1\n"
        "q = r.inverse(T); assert abs(r.forward(q) - T).max() < 1e-9\n"
        "assert 'mperl_compiler' not in sys.modules\n"
        "print('ok')\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True
    )
    assert done.stdout.strip() == "ok", done.stderr


@pytest.mark.parametrize("joints", [1, 2, 3, 4])
def test_the_gauss_newton_step_is_least_squares(joints):
    """``forward``'s step in plain floats (Cramer's rule for three joints, elimination
    otherwise) against numpy's least squares; None where the legs cannot fix a joint."""
    from mperl_compiler.runtime.legs.carriage import _gauss_newton_step

    rng = np.random.default_rng(joints)
    for _ in range(50):
        J, r = rng.normal(size=(joints + 2, joints)), rng.normal(size=joints + 2)
        expected = np.linalg.lstsq(J, r, rcond=None)[0]
        np.testing.assert_allclose(_gauss_newton_step(J.tolist(), r.tolist()), expected, atol=1e-9)
    J[:, -1] = J[:, 0]  # two joints moving every length alike
    assert _gauss_newton_step(J.tolist(), r.tolist()) is None or joints == 1
