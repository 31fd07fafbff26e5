"""Arguments of the wrong kind given to the generated controller raise ``ArgumentError`` (an
``MperlError``, and a ``TypeError`` and ``ValueError`` as Python's own would be) saying what
was expected -- never numpy's or Python's internals."""

from __future__ import annotations

import pytest

from tests.robots import controller_module


@pytest.fixture(scope="module")
def mod():
    return controller_module("dual_scara")


CASES = {
    "a short point": (lambda m, r: r.inverse([1, 2]), "point (x, y, z) or a 4x4 pose"),
    "text for numbers": (lambda m, r: r.inverse(("1", "0", "0")), "not ('1', '0', '0')"),
    "a ragged batch": (lambda m, r: r.inverse_many([(0, 0, 0), (1, 2)]), "all alike"),
    "a list of values": (lambda m, r: r.forward([0.1, 0.2]), "mapping of actuator names"),
    "a value as text": (lambda m, r: r.actuate({"R0.yaw": "0.3"}), "is a number"),
    "no target": (lambda m, r: r.inverse(None), "not None"),
    "a bus of nothing": (lambda m, r: m.Robot(bus=123), "has no ping"),
    "fractional steps": (
        lambda m, r: r.trajectory([(1.0, 1.2, 0.0), (0.8, 1.3, 0.0)], steps=2.5),
        "whole number",
    ),
    "an unknown solver": (lambda m, r: m.Robot(solver="bogus"), "'lm' or 'ccd'"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_wrong_arguments_say_what_was_expected(mod, case):
    call, words = CASES[case]
    robot = mod.Robot()
    before = robot.state
    with pytest.raises(mod.ArgumentError, match=words.replace("(", r"\(").replace(")", r"\)")) as e:
        call(mod, robot)
    assert isinstance(e.value, mod.MperlError)
    assert isinstance(e.value, TypeError) and isinstance(e.value, ValueError)
    assert robot.state == before


def test_numbers_of_any_real_type_are_numbers(mod):
    """What was accepted before ``ArgumentError`` still is: numpy scalars and 0-d arrays,
    fractions and decimals, integer types for ``steps``."""
    from decimal import Decimal
    from fractions import Fraction

    import numpy as np

    robot = mod.Robot()
    q = robot.inverse((1.0, 1.2, 0.0))
    same = robot.forward(q)
    for convert in (np.array, np.float32, Fraction, Decimal):
        values = {
            n: convert(float(v)) if convert is not Fraction else Fraction(v) for n, v in q.items()
        }
        np.testing.assert_allclose(robot.forward(values), same, atol=1e-6)
    target = [Fraction(1), Fraction(6, 5), Fraction(0)]
    np.testing.assert_allclose(
        robot.forward(robot.inverse(target))[:3, 3], (1.0, 1.2, 0.0), atol=1e-9
    )
    here = robot.pose[:3, 3]
    path = robot.trajectory([here, here + (0.01, 0.0, 0.0)], steps=np.int64(5))
    assert len(path) == 5


def test_lengths_that_assemble_nowhere_are_said_to(tmp_path):
    """A 3-RPR with every slide at 0.3 m cannot be assembled at all: not "the motors cannot
    take it there" (that is for lengths that assemble, but not on the way from here)."""
    mod = controller_module("planar_3rpr")
    robot = mod.Robot()
    with pytest.raises(mod.AssemblyError, match="cannot be assembled with these actuator values"):
        robot.forward({n: 0.3 for n in robot.actuators})
