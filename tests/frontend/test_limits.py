"""Extreme numbers and sizes (issue 14, items 2-4): every number has its range, checked at
the number; ``check`` refuses what the compile refuses; inputs past the size limits are
refused at the place they cross them.  (How fast: ``benchmarks/bench_limits.py``.)"""

from __future__ import annotations

import math
import re
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mperl_compiler import cli, pipeline
from mperl_compiler.diagnostics import SourceError, SourceErrors
from mperl_compiler.frontend import limits, load
from mperl_compiler.model.build import component_poses

from .helpers import EXAMPLES, captured

NUMBER = re.compile(r"(?<![\w.])(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
# Doubles across the whole range, and the edges of ours.
DOUBLES = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False),
    st.sampled_from(
        [1e308, 1.7976931348623157e308, 5e-324, 1e-7, 999.999, 1000.0, 1000.001, 2147.48,
         2147.49, 1e6, 1e-300, 0.0, 1e20]
    ),
)  # fmt: skip


def number_text(value: float) -> str:
    text = repr(abs(value))
    return text if value >= 0 else f"(-{text})"


@st.composite
def renumbered(draw, names: tuple[str, ...] = ()) -> str:
    """An example with one to three of its numbers replaced by doubles from anywhere."""
    text = EXAMPLES[draw(st.sampled_from(names or sorted(EXAMPLES)))]
    for _ in range(draw(st.integers(1, 3))):
        spots = [
            m.span()
            for m in NUMBER.finditer(text)
            if "#" not in text[: m.start()].rsplit("\n", 1)[-1]
        ]
        a, b = draw(st.sampled_from(spots))
        text = text[:a] + number_text(draw(DOUBLES)) + text[b:]
    return text


def check_verdict(text: str) -> tuple[str, str]:
    """('ok' | 'error', message): the front end, the analysis and the non-writing checks,
    with numpy's warnings as errors (none may reach a user)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)
            program = load("n.mperl", text)
            analysis = pipeline.analyse(program, {})
            pipeline.preflight(analysis, {})
    except SourceErrors as errors:
        assert all(e.span is not None for e in errors.errors)
        return "error", errors.errors[0].message
    except SourceError as error:
        return "error", error.message
    return "ok", ""


FAST = tuple(n for n in sorted(EXAMPLES) if n not in ("delta.mperl", "cable_robot.mperl"))


@settings(
    max_examples=80, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow]
)
@given(renumbered(FAST))
def test_any_double_anywhere_is_accepted_or_a_source_error(text):
    check_verdict(text)


@pytest.mark.parametrize(
    "line, message",
    [
        (
            "B = Beam(length=1e300)",
            "B.length: 1e+300 m is out of range: lengths lie within ±1000 m",
        ),
        ("B = Beam(length=1e-9)", "B.length: 1e-09 m is too small: lengths are at least 1e-06 m"),
        ("L = Link(z=1e308)", "L.z: 1e+308 m is out of range"),
        ("L = Link(yaw=5000)", "L.yaw: 5000 rad is out of range: angles lie within ±1000 rad"),
        ("R = Revolute(yaw in (-1e308, 1e308))", "the lower bound of R.yaw: -1e+308 rad is out"),
        ("P = Prismatic(x in (0, 3000), actuated)", "the upper bound of P.x: 3000 m is out"),
        ("C = Cable(length in (0.1, 1e9), actuated)", "the upper bound of C.length: 1e+09 m"),
        ("R = Revolute(yaw in (0, 1e-7), actuated)", "less than one micro-unit (1e-6) apart"),
        ("Anchor(B0, (0, 0, 1e6))", "a position: 1e+06 m is out of range"),
        ("Anchor(B0, (0, 0, 0), rpy=(0, 0, 1e4))", "rpy: 10000 rad is out of range"),
        ("Settings(scale=1e300)", "scale must be a number from 0.001 to 100"),
        ("Settings(scale=1e-6)", "scale must be a number from 0.001 to 100"),
    ],
)
def test_each_quantity_has_its_range_at_the_number(line, message):
    text = f"B0 = Beam(length=1)\n{line}\n"
    with pytest.raises(SourceErrors) as info:
        load("r.mperl", text)
    (error,) = [e for e in info.value.errors if e.span.line == 2]
    assert message in error.message
    number = re.search(r"\d[\d.e+-]*", line[error.span.column - 1 :])  # the caret is on it
    assert number is not None and error.span.column > line.find("(")


def test_every_bound_fits_the_nodes_micro_units():
    assert max(limits.LENGTH.largest, limits.ANGLE.largest) * limits.MICRO < 2**31 - 1
    text = "R = Revolute(yaw in (-1000, 1000), actuated)\nB = Beam(length=1000)\nA = R -> B\nAnchor(R, (0, 0, 0))\nEndEffector(B)\nSettings(scale=0.001)\n"
    program = load("edge.mperl", text)
    analysis = pipeline.analyse(program, dict(program.options))  # as mperlc passes them
    from mperl_compiler.backends import firmware_bridge

    (header,) = firmware_bridge.emit(analysis).values()
    assert ".lo = -1000000000," in header and ".hi = 1000000000," in header


# ---------------------------------------------------------------- check and compile agree
SMALL = ("single_scara.mperl", "dual_scara.mperl", "synthesis.mperl")


def _exit(argv) -> tuple[int, str]:
    with captured() as output:
        code = cli.main(argv)
    return code, output.getvalue()


@settings(
    max_examples=10, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow]
)
@given(
    st.one_of(
        renumbered(SMALL),
        st.sampled_from(SMALL).map(lambda n: EXAMPLES[n].replace("length=0.4", "length=30")),
        st.sampled_from(SMALL).map(
            lambda n: EXAMPLES[n] + 'X = Beam(length=1, geometry="none.stl")\nY = X -> Revolute()\n'
        ),
        st.sampled_from(SMALL).map(lambda n: EXAMPLES[n] + 'Settings(units="mm")\n'),
    )
)
def test_check_and_compile_agree(text):
    with tempfile.TemporaryDirectory() as folder:
        source = Path(folder) / "robot.mperl"
        source.write_text(text, encoding="utf-8")
        checked, said = _exit(["check", str(source)])
        compiled, wrote = _exit([str(source), "-o", str(Path(folder) / "out")])
    assert checked in (0, 1) and compiled in (0, 1), said + wrote
    assert checked == compiled, f"check said {checked}:\n{said}\ncompile said {compiled}:\n{wrote}"
    assert "RuntimeWarning" not in said + wrote


# ---------------------------------------------------------------- sizes
def chain(joints: int, actuated: int) -> str:
    lines = [
        f"R{i} = Revolute(yaw in (-1, 1){', actuated' if i < actuated else ''})\nB{i} = Beam(length=0.01)"
        for i in range(joints)
    ]
    names = " -> ".join(f"R{i} -> B{i}" for i in range(joints))
    return (
        "\n".join(lines) + f"\nArm = {names}\nAnchor(R0, (0, 0, 0))\nEndEffector(B{joints - 1})\n"
    )


def first_error(text: str) -> SourceError:
    with pytest.raises((SourceError, SourceErrors)) as info:
        load("big.mperl", text)
    error = info.value
    return error.errors[-1] if isinstance(error, SourceErrors) else error


def test_the_127th_motor_is_refused_at_its_flag():
    error = first_error(chain(130, 130))
    assert "bus addresses only 126 nodes" in error.message
    assert error.span.line == 2 * 126 + 1  # R126, the 127th


def test_past_the_component_joint_and_size_limits(monkeypatch):
    error = first_error(chain(2, 2) + "".join(f"U{i} = Beam(length=0.1)\n" for i in range(3000)))
    assert f"a robot has at most {limits.MAX_COMPONENTS:,}" in error.message
    error = first_error(chain(limits.MAX_JOINT_VARIABLES + 1, 2))
    assert f"the solvers take at most {limits.MAX_JOINT_VARIABLES:,}" in error.message
    error = first_error("B = Beam(length=1)\n" + "\n" * limits.MAX_LINES)
    assert error.span.line == limits.MAX_LINES + 1 and "lines" in error.message
    many = limits.MAX_STATEMENT_TOKENS // 2 + 10
    error = first_error("B = Beam(length=" + "+".join(["1"] * many) + ")\n")
    assert f"more than {limits.MAX_STATEMENT_TOKENS:,} tokens" in error.message
    error = first_error("# " + "x" * limits.MAX_SOURCE_BYTES + "\n")
    assert "longer than 500,000 bytes" in error.message


def test_a_long_chain_checks_and_its_poses_are_the_product_of_its_motions():
    n = 300
    text = chain(n, 3).replace("B0 = Beam(length=0.01)", "B0 = Beam(length=0.02)")
    analysis = pipeline.analyse(load("long.mperl", text), {"allow_underactuated": True})
    rng = np.random.default_rng(0)
    x = analysis.home.copy()
    x[:] = rng.uniform(-1, 1, x.size)
    poses = component_poses(analysis.model, analysis.statics, x)
    # By hand: a yaw turn then a beam along x, joint after joint.
    T = np.eye(4)
    index = {p.name: i for i, p in enumerate(analysis.model.variables)}
    for i in range(n):
        assert np.allclose(poses[f"R{i}"][0], T, atol=1e-9)
        q = x[index[f"R{i}.yaw"]]
        Rz = np.eye(4)
        Rz[:2, :2] = [[math.cos(q), -math.sin(q)], [math.sin(q), math.cos(q)]]
        T = T @ Rz
        assert np.allclose(poses[f"R{i}"][1], T, atol=1e-9)
        beam = np.eye(4)
        beam[0, 3] = 0.02 if i == 0 else 0.01
        T = T @ beam
        assert np.allclose(poses[f"B{i}"][1], T, atol=1e-9)


def test_unused_components_are_one_warning_past_ten(capsys):
    text = EXAMPLES["single_scara.mperl"] + "".join(f"U{i} = Beam(length=0.1)\n" for i in range(50))
    analysis = pipeline.analyse(load("u.mperl", text), {})
    unused = [w for w in analysis.warnings if "not connected" in w.message]
    assert len(unused) == limits.MAX_WARNINGS + 1
    assert unused[-1].message.startswith("and 40 more components from here on ('U10', ...)")
