"""The controller's straight-line frame code (``model/straight.py``, no sympy) against the
general product of motions (``runtime/frames.py``) and finite differences, on every example
and every robot of ``tests/other_robots`` and ``benchmarks/robots``; and the generated
functions as ``ruff`` formats and checks them."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mperl_compiler import pipeline
from mperl_compiler.backends.controller import _split_long_tuples
from mperl_compiler.frontend import load
from mperl_compiler.model.straight import frame_function, frame_functions
from mperl_compiler.runtime import se3
from mperl_compiler.runtime.frames import KinematicFrame

ROOT = Path(__file__).resolve().parent.parent
SOURCES = sorted(
    [
        *(ROOT / "examples").glob("*.mperl"),
        *(ROOT / "tests/other_robots").glob("*.mperl"),
        *(ROOT / "benchmarks/robots").glob("*.mperl"),
    ]
)
RNG = np.random.default_rng(16)


def _pose_and_jacobian(function, q: list[float], n: int) -> tuple[np.ndarray, np.ndarray]:
    p, R, columns = function(q)
    T = np.eye(4)
    T[:3, :3] = np.reshape(R, (3, 3))
    T[:3, 3] = p
    J = np.zeros((6, n))
    for var, *column in columns:
        J[:, var] = column
    return T, J


@pytest.mark.parametrize("source", SOURCES, ids=lambda p: p.stem)
def test_frame_code_equals_the_product_of_motions(source):
    runtime = pipeline.analyse(load(str(source))).runtime
    n = len(runtime["variables"])
    code, names = frame_functions(runtime)
    scope: dict = {"math": math}
    exec(code, scope)
    for name, data in zip(names, runtime["frames"]):
        general = KinematicFrame(data, n)
        for q in RNG.uniform(-3.0, 3.0, (4, n)):
            T, J = _pose_and_jacobian(scope[name], q.tolist(), n)
            T2, J2 = general.evaluate(np.array([q, q]))  # a batch of two: the general path
            assert np.allclose(T, T2[0], atol=1e-12), (source.stem, name)
            assert np.allclose(J, J2[0], atol=1e-12), (source.stem, name)


def test_the_jacobian_is_the_derivative_of_the_position():
    """Finite differences of the generated position, independent of both evaluators."""
    runtime = pipeline.analyse(load(str(ROOT / "examples" / "arm6.mperl"))).runtime
    n = len(runtime["variables"])
    scope: dict = {"math": math}
    exec(frame_functions(runtime)[0], scope)
    q = RNG.uniform(-2, 2, n)
    T, J = _pose_and_jacobian(scope["_frame_0"], q.tolist(), n)
    h = 1e-6
    for k in range(n):
        dq = np.zeros(n)
        dq[k] = h
        up, _ = _pose_and_jacobian(scope["_frame_0"], (q + dq).tolist(), n)
        down, _ = _pose_and_jacobian(scope["_frame_0"], (q - dq).tolist(), n)
        assert np.allclose((up[:3, 3] - down[:3, 3]) / (2 * h), J[:3, k], atol=1e-7)


def test_a_helical_joint_and_a_negative_coefficient():
    """A screw (two motions on one variable) and a turn of ``-q + 0.3``: ``cos`` is shared
    with ``cos(q - 0.3)``, the sign goes to ``sin``."""
    data = {
        "name": "screw",
        "consts": [
            se3.pose_matrix((0.1, 0, 0.2), (0.3, 0, 0)).tolist(),
            np.eye(4).tolist(),
            se3.pose_matrix((0, 0.05, 0)).tolist(),
            se3.pose_matrix((0.2, 0, 0), (0, 0.4, 0)).tolist(),
        ],
        "ops": [
            [se3.ROT, 2, 0, 1.0, 0.0],
            [se3.TRANS, 2, 0, 0.01 / (2 * math.pi), 0.0],
            [se3.ROT, 0, 1, -1.0, 0.3],
        ],
    }
    source = frame_function(data, 2, "_frame")
    assert "math.cos(q_1 - 0.3)" in source and "-q_1" not in source
    scope: dict = {"math": math}
    exec(source, scope)
    general = KinematicFrame(data, 2)
    for q in RNG.uniform(-7, 7, (5, 2)):
        T, J = _pose_and_jacobian(scope["_frame"], q.tolist(), 2)
        T2, J2 = general.evaluate(np.array([q, q]))
        assert np.allclose(T, T2[0], atol=1e-12) and np.allclose(J, J2[0], atol=1e-12)


@pytest.mark.skipif(
    shutil.which("ruff") is None and not (Path(sys.executable).parent / "ruff").exists(),
    reason="ruff",
)
def test_the_generated_code_is_formatted_and_clean(tmp_path):
    ruff = shutil.which("ruff") or str(Path(sys.executable).parent / "ruff")
    for source in (
        ROOT / "examples/cable_robot.mperl",
        ROOT / "tests/other_robots/hexapod_6rus.mperl",
    ):
        code, _ = frame_functions(pipeline.analyse(load(str(source))).runtime)
        code = _split_long_tuples(code)  # as the controller backend lays the columns out
        path = tmp_path / f"{source.stem}.py"
        path.write_text("import math\n\n\n" + code, encoding="utf-8")
        for args in (
            ["format", "--check", "--line-length", "100"],
            ["check", "--select", "E,F,W", "--line-length", "100"],
        ):
            done = subprocess.run([ruff, *args, str(path)], capture_output=True, text=True)
            assert done.returncode == 0, done.stdout + done.stderr
