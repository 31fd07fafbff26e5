"""``Home(X, (x, y, z))`` without an orientation, on a platform whose orientation its legs
fix: the platform starts level (the world's axes) where it can, not at whatever orientation
a search lands on (a 6-6 platform started 110° tilted)."""

from __future__ import annotations

import numpy as np

from mperl_compiler import pipeline
from mperl_compiler.frontend import load
from tests.test_ball_charts import _stewart


def test_a_platform_homed_by_its_position_alone_starts_level():
    text = _stewart(False).replace(
        "Home(Top, (0.05, -0.03, 0.9), rpy=(0.05, -0.04, 0.2))", "Home(Top, (0.05, -0.03, 0.9))"
    )
    a = pipeline.analyse(load("level.mperl", text), {})
    kin = pipeline.Kinematics(a.runtime)
    T = kin.pose(a.home)
    np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-9)
    np.testing.assert_allclose(T[:3, 3], (0.05, -0.03, 0.9), atol=1e-9)
