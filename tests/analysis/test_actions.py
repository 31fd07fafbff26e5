"""Compile-time properties and actions refer to the system they name."""

from __future__ import annotations

import numpy as np

from mperl_compiler import pipeline
from mperl_compiler.frontend import load

TEXT = """
R0 = Revolute(yaw in (-pi/2, pi/2), actuated)
R1 = Revolute(yaw in (-2, 2), actuated)
B0 = Beam(length=0.5)
Upper = R0 -> B0
Arm = B0 -> R1 -> Beam(length=0.4)
Anchor(R0, (0, 0, 0))
EndEffector(Arm.tail)
All = Merge(Upper, Arm)
Actuate(All, {R0.yaw: 0.3, R1.yaw: 0.4})
TransformationMatrix(Upper)
Jacobian(Upper)
GetConstraints(Arm)
"""


def _numbers(lines):
    return np.array([[float(v) for v in line.strip(" []").split(",")] for line in lines])


def test_properties_of_a_sub_chain():
    out = pipeline.run_actions(pipeline.analyse(load("sub.mperl", TEXT), {}))
    i = next(k for k, line in enumerate(out) if line.startswith("TransformationMatrix(Upper)"))
    T = _numbers(out[i + 1].splitlines())
    np.testing.assert_allclose(T[:3, 3], [0.5 * np.cos(0.3), 0.5 * np.sin(0.3), 0], atol=1e-6)
    j = next(k for k, line in enumerate(out) if line.startswith("Jacobian(Upper)"))
    J = _numbers(out[j + 1].splitlines())
    # B0's tip moves with R0 only: v = z × (tip), w = z.
    np.testing.assert_allclose(
        J[:, 0], [-0.5 * np.sin(0.3), 0.5 * np.cos(0.3), 0, 0, 0, 1], atol=1e-5
    )
    np.testing.assert_allclose(J[:, 1], 0, atol=1e-9)
    k = next(k for k, line in enumerate(out) if line.startswith("GetConstraints(Arm)"))
    assert any("R1.yaw" in line for line in out[k:]) and not any(
        "R0.yaw" in line for line in out[k + 1 :]
    )
