"""The generated controller as code: self-contained, formatted, and its straight-line frame
functions equal to the general product-of-motions evaluation."""

from __future__ import annotations

import ast
import re
import shutil
import subprocess
import sys
import traceback
from pathlib import Path

import numpy as np
import pytest

from mperl_compiler.runtime.kinematics import Kinematics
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


def _ruff() -> str:
    """The ruff of this environment (the test extra installs it beside the interpreter):
    the format test must not skip."""
    found = shutil.which("ruff") or str(Path(sys.executable).parent / "ruff")
    assert Path(found).exists(), "ruff is in the test extra: pip install -e '.[test]'"
    return found


@pytest.mark.parametrize("stem", STEMS)
def test_generated_code_is_formatted_and_clean(stem):
    path = controller_module(stem).__file__
    ruff = _ruff()
    fmt = subprocess.run(
        [ruff, "format", "--check", "--line-length", "100", path], capture_output=True, text=True
    )
    assert fmt.returncode == 0, fmt.stdout + fmt.stderr
    lint = subprocess.run(
        [ruff, "check", "--select", "E,F,W", "--line-length", "100", "--no-cache", path],
        capture_output=True,
        text=True,
    )
    assert lint.returncode == 0, lint.stdout


@pytest.mark.parametrize(
    ("stem", "present", "absent"),
    [
        ("dual_scara", {"crank.py"}, {"analytic6r.py", "serial.py", "distance.py", "point.py"}),
        ("arm6", {"analytic6r.py"}, {"legs/common.py", "crank.py", "distance.py"}),
        ("gough_stewart", {"distance.py"}, {"analytic6r.py", "serial.py", "crank.py"}),
        ("single_scara", set(), {"legs/common.py", "analytic6r.py", "crank.py"}),
    ],
)
def test_only_the_runtime_a_robot_uses_is_inlined(stem, present, absent):
    text = Path(controller_module(stem).__file__).read_text()
    sections = set(re.findall(r"^# from mperl_compiler/runtime/(\S+)$", text, flags=re.M))
    names = sections | {s.rsplit("/", 1)[-1] for s in sections}
    assert present <= names and not (absent & names), sorted(sections)
    assert "kinematics.py" in names and "robot.py" in names


def test_frame_inputs_are_named_after_their_joints():
    text = Path(controller_module("dual_scara").__file__).read_text()
    assert re.search(r"^    q_0 = q\[0\]  # R0\.yaw$", text, flags=re.M)
    assert re.search(r"^    q_3 = q\[3\]  # Arm2\.R0\.yaw$", text, flags=re.M)


def test_a_traceback_names_the_runtime_function_and_module():
    """An error raised inside the inlined runtime: the traceback's frames carry the runtime
    function names, and each line lies under the ``# from`` marker of its module."""
    mod = controller_module("dual_scara")
    lines = Path(mod.__file__).read_text().splitlines()
    kin = mod.Robot().kinematics
    with pytest.raises(IndexError) as caught:
        kin.evaluate(np.zeros((2, 1)))  # too few variables: fails inside the frame product
    frames = [f for f in traceback.extract_tb(caught.tb) if f.filename == mod.__file__]
    assert [f.name for f in frames][:2] == ["evaluate", "evaluate"]

    def section(lineno: int) -> str:
        for line in reversed(lines[:lineno]):
            if line.startswith("# from mperl_compiler/runtime/"):
                return line.rsplit("/", 1)[-1]
        return ""

    assert [section(f.lineno) for f in frames][:2] == ["kinematics.py", "frames.py"]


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


DEAD_CODE_INPUT = '''"""A module."""

import math
from abc import ABC, abstractmethod


# ----------------------------------------------------------------------
# from mperl_compiler/runtime/se3.py
# ----------------------------------------------------------------------


def used(x):
    return math.cos(x)


def unused(x):
    return helper_of_unused(x)


def helper_of_unused(x):
    return x


class Base(ABC):
    @abstractmethod
    def run(self): ...


class Solver:
    def __init__(self):
        self.k = 1

    def run(self):
        return used(self.k)

    # only another robot's solver calls this
    def spare(self):
        return self.k

    def named(self):
        return 2


@register
class Registered:
    def quiet(self):
        return 3


# ----------------------------------------------------------------------
# from mperl_compiler/runtime/robot.py
# ----------------------------------------------------------------------


def public_api():
    return Solver().run() + getattr(Solver(), "named")()


def _private_unused():
    return 0
'''


def test_dead_code_goes_and_the_api_stays():
    """``without_dead_code`` on a small module: what nothing live names goes (also what only
    dead code used, and its import), an API section's public names, decorated definitions,
    ``__dunder__`` methods and names used as strings stay; the result is valid Python."""
    from mperl_compiler.backends.controller import without_dead_code

    out = without_dead_code(DEAD_CODE_INPUT)
    tree = ast.parse(out)
    top = {n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    assert top == {"used", "Solver", "Registered", "public_api"}
    methods = {m.name for n in tree.body if isinstance(n, ast.ClassDef) for m in n.body}
    assert methods == {"__init__", "run", "named", "quiet"}
    assert "from abc" not in out and "import math" in out  # Base's import went with it
    assert "only another robot" not in out  # the comment above a dropped method
    assert "\n\n\n\n" not in out and "    def run(self):\n" in out
    namespace = {"register": lambda cls: cls}
    exec(compile(out, "pruned", "exec"), namespace)  # it runs as the original did
    assert namespace["public_api"]() == pytest.approx(np.cos(1) + 2)
