"""``inverse`` of a serial arm gives the solution nearest the current state: on a two-joint
planar arm both elbow solutions are worked out here, and from random starts the answer is
the nearer of those inside the limits (Newton from the start alone can take the farther)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.frontend import load
from tests.robots import import_controller
from tests.test_unreachable import ARM, BASE


def _elbows(p: np.ndarray) -> list[np.ndarray]:
    """Both (shoulder, elbow) angles that put the tip at ``p`` and fit the limits."""
    d = p[:2] - BASE[:2]
    c = (d @ d - 0.7**2 - 0.4**2) / (2 * 0.7 * 0.4)
    out = []
    for sign in (1, -1):
        elbow = sign * math.acos(max(-1.0, min(1.0, c)))
        shoulder = math.atan2(d[1], d[0]) - math.atan2(
            0.4 * math.sin(elbow), 0.7 + 0.4 * math.cos(elbow)
        )
        shoulder = math.remainder(shoulder, 2 * math.pi)
        if abs(shoulder) <= 2 and abs(elbow) <= 2.5:
            out.append(np.array([shoulder, elbow]))
    return out


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    a = pipeline.analyse(load("planar2.mperl", ARM), {})
    return import_controller(a, str(tmp_path_factory.mktemp("nearest")), "nearest")


def test_inverse_takes_the_nearer_elbow(arm):
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(250):
        robot = arm.Robot()
        start = np.array([rng.uniform(-1.9, 1.9), rng.uniform(-2.4, 2.4)])
        robot.actuate({"R0.yaw": start[0], "R1.yaw": start[1]})
        p = BASE + np.r_[rng.uniform(-1, 1, 2), 0.0]
        radial = float(np.linalg.norm(p[:2] - BASE[:2]))
        solutions = _elbows(p)
        if not solutions or not 0.46 < radial < 1.09:
            continue  # out of reach, or too near its edge for two distinct elbows
        q = robot.inverse(tuple(p))
        got = np.array([q["R0.yaw"], q["R1.yaw"]])
        nearest = min(float(np.linalg.norm(s - start)) for s in solutions)
        assert float(np.linalg.norm(got - start)) <= nearest + 1e-6
        checked += 1
    assert checked > 100
