"""Fixtures of the runtime's tests."""

from __future__ import annotations

import subprocess

import pytest

from .bus_hub import FIRMWARE


@pytest.fixture(scope="module")
def built() -> None:
    """The firmware's host build (``node_host``), made once per module."""
    result = subprocess.run(
        ["make", "-C", str(FIRMWARE), "host"], check=False, capture_output=True, text=True
    )
    assert result.returncode == 0, result.stdout + result.stderr
