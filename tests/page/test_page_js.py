"""The page's JavaScript kinematics under node's test runner (``web/test/``): frames against
their products, the Jacobian against finite differences, a five-bar against its closed form.
Skipped where node is not installed (users never need it; the built bundle is committed)."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from tests.builds import ROOT

NODE = shutil.which("node")


@pytest.mark.skipif(NODE is None, reason="node is not installed")
def test_kinematics_js():
    run = subprocess.run(
        [NODE, "--test", "test/"], cwd=ROOT / "web", capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    assert "# fail 0" in run.stdout
