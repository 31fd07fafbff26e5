"""A ball joint's three angles are a chart with a fold (at pitch ±π/2 the first and last turn
share an axis); the distance to a singularity and the Jacobian must be the mechanism's, not
the chart's.  Checked on robots that are not examples: the same Stewart platform described
with its ball joints turned two ways, and a point hung from four cables, one of which hangs
straight up (its ball joints folded), against the cable directions computed here."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.frontend import load
from tests.robots import ROOT, import_controller

# A 6-6 Stewart platform, its platform points given (a) in the platform's frame and (b) in a
# frame pitched by π/2 at each ball joint: the same mechanism.
_PLATFORM = [
    (-0.125, -0.216506),
    (-0.191511, -0.160697),
    (0.25, 0.0),
    (0.234923, -0.085505),
    (-0.125, 0.216506),
    (-0.043412, 0.246202),
]
_BASE = [
    (0.590885, 0.104189),
    (0.385673, 0.459627),
    (-0.385673, 0.459627),
    (-0.590885, 0.104189),
    (-0.205212, -0.563816),
    (0.205212, -0.563816),
]


def _stewart(pitched: bool) -> str:
    lines = ["Top = Link()"]
    for i, (x, y) in enumerate(_PLATFORM, 1):
        # Top = ball · Trans(x, y, z) · Ry(pitch): the ball's centre, in Top's frame, is
        # -Ry(pitch)ᵀ·(x, y, z) -- with pitch π/2 and (0, y, -x) that is -(x, y, 0) again.
        link = f"Link(x=0, y={y}, z={-x}, pitch=pi/2)" if pitched else f"Link(x={x}, y={y}, z=0)"
        lines.append(
            f"Leg{i} = Universal() -> Prismatic(x in (0.5, 1.4), actuated) -> Spherical() -> "
            f"{link} -> Top"
        )
    for i, (x, y) in enumerate(_BASE, 1):
        lines.append(f"Anchor(Leg{i}.head, ({x}, {y}, 0), rpy=(0, -pi/2, 0))")
    lines += ["EndEffector(Top)", "Home(Top, (0.05, -0.03, 0.9), rpy=(0.05, -0.04, 0.2))"]
    return "\n".join(lines) + "\n"


def _controller(name: str, text: str, tmp_path):
    a = pipeline.analyse(load(f"{name}.mperl", text), {})
    return import_controller(a, str(tmp_path), f"charts_{name}")


def test_a_stewart_platforms_distance_to_a_singularity_does_not_depend_on_its_ball_frames(
    tmp_path,
):
    flat = _controller("flat", _stewart(False), tmp_path).Robot()
    turned = _controller("turned", _stewart(True), tmp_path).Robot()
    rng = np.random.default_rng(2)
    for _ in range(6):
        q = {n: float(v) for n, v in zip(flat.actuators, rng.uniform(0.8, 1.1, 6))}
        np.testing.assert_allclose(flat.forward(q), turned.forward(q), atol=1e-9)
        np.testing.assert_allclose(flat.jacobian(q), turned.jacobian(q), atol=1e-8)
        assert flat.min_singular_value(q) == pytest.approx(turned.min_singular_value(q), rel=1e-6)


WINCHES = np.array([(0, 0, 2), (2, 0, 2), (1, 1.7, 2), (1, 0.6, 0)], dtype=float)


def _cable_point() -> str:
    lines = ["P = Link()"]
    lines += [f"C{i} = Cable(length in (0.1, 3), actuated)" for i in range(1, 5)]
    lines += [f"L{i} = C{i} -> P" for i in range(1, 5)]
    lines += [f"Anchor(C{i}, {tuple(float(c) for c in w)})" for i, w in enumerate(WINCHES, 1)]
    lines += ["EndEffector(P)", "Home(P, (0.9, 0.5, 1.1))"]
    return "\n".join(lines) + "\n"


def test_a_cable_hanging_straight_up_is_no_singularity(tmp_path):
    """Above its winch, cable C4 points straight up: its ball angles fold, the mechanism
    does not.  The velocity map is the cable directions' pseudo-inverse, inverse kinematics
    0.1 mm away and a line across that point work."""
    mod = _controller("cam4", _cable_point(), tmp_path)
    robot = mod.Robot()
    above = np.array([1.0, 0.6, 1.0])
    robot.move(above)
    pitches = [v for n, v in robot.state.items() if n.startswith("C4.pitch")]
    assert any(abs(abs(p) - math.pi / 2) < 1e-9 for p in pitches)  # the fold, indeed
    u = above - WINCHES
    u /= np.linalg.norm(u, axis=1)[:, None]
    np.testing.assert_allclose(robot.jacobian()[:3], np.linalg.pinv(u), atol=1e-9)
    assert robot.min_singular_value() > 0.1
    near = above + (0.0, 1e-4, 0.0)
    q = robot.inverse(near)
    lengths = [q[f"C{i}.length"] for i in range(1, 5)]
    np.testing.assert_allclose(lengths, np.linalg.norm(near - WINCHES, axis=1), atol=1e-9)
    path = robot.trajectory([(0.9, 0.61, 1.0), (1.1, 0.61, 1.0)], steps=21)
    np.testing.assert_allclose(robot.forward(path[-1])[:3, 3], (1.1, 0.61, 1.0), atol=1e-7)


def test_three_turns_in_a_row_that_are_no_ball_joint_are_not_taken_for_one(tmp_path):
    """A delta whose first parallelogram is followed by a passive roll hinge: the
    parallelogram's last two turns and the hinge are three turns in a row about different
    axes, but no ball joint (the compiler used to take them for one and fail on a singular
    fit).  Its Jacobian is forward's, by central differences."""
    text = (ROOT / "examples" / "delta.mperl").read_text()
    text = text.replace(
        "Parallelogram(length=0.6) -> Link(x=-0.05) -> Top",
        "Parallelogram(length=0.6) -> Revolute(roll) -> Link(x=-0.05) -> Top",
        1,
    )
    a = pipeline.analyse(load("deltaroll.mperl", text), {"allow_underactuated": True})
    robot = import_controller(a, str(tmp_path), "charts_roll").Robot()
    q = robot.configuration
    J, h = robot.jacobian(q), 1e-5
    for k, name in enumerate(robot.actuators):
        plus = robot.forward({**q, name: q[name] + h})[:3, 3]
        minus = robot.forward({**q, name: q[name] - h})[:3, 3]
        np.testing.assert_allclose(J[:3, k], (plus - minus) / (2 * h), atol=1e-4)
