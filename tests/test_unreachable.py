"""``Unreachable`` says how far off the target stays: the distance from the nearest point
the arm can reach, worked out here for a two-joint planar arm whose elbow cannot fold
completely (its reach is an annulus)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.frontend import load
from tests.robots import import_controller

ARM = """R0 = Revolute(yaw in (-2, 2), actuated)
R1 = Revolute(yaw in (-2.5, 2.5), actuated)
Arm = R0 -> Beam(length=0.7) -> R1 -> Beam(length=0.4)
Anchor(R0, (0.1, -0.2, 0.3))
EndEffector(Arm.tail)
"""
BASE = np.array([0.1, -0.2, 0.3])
INNER = math.sqrt(0.7**2 + 0.4**2 + 2 * 0.7 * 0.4 * math.cos(2.5))  # the elbow at its limit
OUTER = 1.1


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    a = pipeline.analyse(load("planar2.mperl", ARM), {})
    return import_controller(a, str(tmp_path_factory.mktemp("unreach")), "unreach")


@pytest.mark.parametrize(
    "target",
    [(0.1, -0.2, 0.3), (0.1, -0.2, 0.4), (0.15, -0.2, 0.3), (3.0, 0.0, 0.3), (0.1, 0.1, 0.5)],
)
def test_the_closest_miss_is_the_distance_from_the_reach(arm, target):
    t = np.array(target)
    radial = float(np.linalg.norm((t - BASE)[:2]))
    height = float(t[2] - BASE[2])
    if INNER <= radial <= OUTER:
        pytest.skip("in the annulus' shadow: reachable from above")
    edge = INNER if radial < INNER else OUTER
    expected = math.hypot(radial - edge, height)
    with pytest.raises(arm.Unreachable) as caught:
        arm.Robot().inverse(target)
    assert caught.value.residual == pytest.approx(expected, abs=1e-6)
    assert f"closest miss {expected:.3g} m" in str(caught.value)
