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
