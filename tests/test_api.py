"""The Python API: check() and compile() do what the two commands do."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

import mperl_compiler

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "dual_scara.mperl"

BROKEN = """\
B0 = Beam(length=1)
R0 = Revolute(yaw in (-1, 1), actuated)
Arm = R0 -> B0 -> R9
"""


def test_check_returns_what_the_command_prints():
    result = mperl_compiler.check(EXAMPLE)
    printed = subprocess.run(
        [sys.executable, "-m", "mperl_compiler.cli", "check", str(EXAMPLE)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert printed.returncode == 0
    assert printed.stdout.startswith(result.summary)


def test_check_of_text_and_of_a_path_agree():
    assert mperl_compiler.check(EXAMPLE.read_text(), name=str(EXAMPLE)).summary == (
        mperl_compiler.check(str(EXAMPLE)).summary
    )


def test_a_source_error_is_raised_rendered_with_its_position():
    with pytest.raises(mperl_compiler.CompileFailed) as caught:
        mperl_compiler.check(BROKEN, name="arm.mperl")
    message = str(caught.value)
    assert message.startswith("arm.mperl:3:")
    assert "R9" in message and "^" in message


def test_compile_writes_an_importable_controller(tmp_path):
    result = mperl_compiler.compile(EXAMPLE, tmp_path / "build")
    assert result.module == "dual_scara"
    spec = importlib.util.spec_from_file_location("dual_scara", result.out_dir / "dual_scara.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["dual_scara"] = module  # dataclasses look their module up
    try:
        spec.loader.exec_module(module)
    finally:
        del sys.modules["dual_scara"]
    assert module.Robot().actuators == ("R0.yaw", "Arm2.R0.yaw")


def test_a_failed_compile_leaves_the_previous_build(tmp_path):
    out = tmp_path / "build"
    mperl_compiler.compile(EXAMPLE, out)
    before = sorted(p.name for p in out.iterdir())
    with pytest.raises(mperl_compiler.CompileFailed):
        mperl_compiler.compile(BROKEN, out)
    assert sorted(p.name for p in out.iterdir()) == before
