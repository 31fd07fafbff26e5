"""The generated controller as code: self-contained, formatted, and its straight-line frame
functions equal to the general product-of-motions evaluation."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys

import numpy as np
import pytest

from mperl_compiler.runtime.core import Kinematics
from tests.robots import EXAMPLES, analysis, controller_module

STEMS = [p.stem for p in EXAMPLES]
ALLOWED = set(sys.stdlib_module_names) | {"numpy"}


@pytest.mark.parametrize("stem", STEMS)
def test_imports_only_stdlib_and_numpy(stem):
    mod = controller_module(stem)
    tree = ast.parse(open(mod.__file__).read())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, "relative import in a generated controller"
            names = [node.module]
        else:
            continue
        for name in names:
            root = name.split(".")[0]
            # pyserial is imported only inside SerialBus.__init__, for real hardware
            assert root in ALLOWED or root == "serial", name


@pytest.mark.skipif(shutil.which("ruff") is None, reason="needs ruff")
@pytest.mark.parametrize("stem", ["dual_scara", "gough_stewart", "arm6"])
def test_generated_code_is_formatted_and_clean(stem):
    path = controller_module(stem).__file__
    fmt = subprocess.run(
        ["ruff", "format", "--check", "--line-length", "100", path], capture_output=True, text=True
    )
    assert fmt.returncode == 0, fmt.stdout + fmt.stderr
    lint = subprocess.run(
        ["ruff", "check", "--select", "E,F,W", "--line-length", "100", "--no-cache", path],
        capture_output=True,
        text=True,
    )
    assert lint.returncode == 0, lint.stdout


@pytest.mark.parametrize("stem", STEMS)
def test_straight_line_frames_match_the_product_of_motions(stem):
    mod = controller_module(stem)
    fast = Kinematics(mod.MODEL, mod.Robot.FRAME_FUNCTIONS)
    slow = Kinematics(analysis(stem).runtime)
    rng = np.random.default_rng(2)
    for _ in range(20):
        x = rng.uniform(np.maximum(slow.lo, -4), np.minimum(slow.hi, 4))
        for f_fast, f_slow in zip(fast.frames, slow.frames):
            T1, J1 = f_fast.evaluate(x[None])
            T2, J2 = f_slow.evaluate(np.stack([x, x]))  # batch of two: the general path
            np.testing.assert_allclose(T1[0], T2[0], atol=1e-12)
            np.testing.assert_allclose(J1[0], J2[0], atol=1e-12)
