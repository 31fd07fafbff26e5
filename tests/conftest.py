"""Shared test configuration: which tests are *long*.

The default run (``bash scripts/test.sh``, what CI runs) leaves out the long tests so the suite
stays within about ten minutes on a 2-core machine; ``bash scripts/test.sh -m long`` runs only
them and ``bash scripts/test.sh -m ""`` runs everything.  A long test is a repetition on a
bigger robot of a check that the default run already makes on a smaller one (the Stewart
platform's and the cable robot's round trips, MuJoCo settling robots outside the examples,
rebuilding their assemblies from the placements), or a minutes-long sweep.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from pathlib import Path

import pytest

# Node ids (or, for parametrised tests, their start up to the parameter) of the long tests.
LONG = (
    "tests/runtime/test_kinematics.py::test_round_trip[gough_stewart]",
    "tests/runtime/test_kinematics.py::test_round_trip[cable_robot]",
    "tests/runtime/test_kinematics.py::test_ccd_solver_round_trip[arm6]",
    "tests/test_parts_placement.py::test_parts_placed_by_frames_rebuild_the_assembly[/",
    "tests/test_parts_placement.py::test_parts_placed_by_frames_rebuild_the_assembly[cable_robot]",
    "tests/test_parts_placement.py::test_parts_placed_by_frames_rebuild_the_assembly[gough_stewart]",
    "tests/test_mjcf.py::test_other_robot_settles_where_forward_says[linear_delta]",
    "tests/test_mjcf.py::test_other_robot_settles_where_forward_says[cable8_wide]",
    "tests/test_mjcf.py::test_example_settles_where_forward_says[cable_robot]",
    "tests/test_mjcf.py::test_example_settles_where_forward_says[gough_stewart]",
    "tests/test_inverse_many.py::test_inverse_many_is_inverse_of_each[gough_stewart]",
    "tests/test_inverse_many.py::test_inverse_of_lengths_alone_is_the_full_solve[gough_stewart]",
    "tests/frontend/test_limits.py::test_check_and_compile_agree",
)


# The robots outside the examples, whose compiles are the slowest (the 6-RUS ~1.5 min): the
# tests of one (parametrised by its stem or path) form an xdist group, which
# ``--dist loadgroup`` (scripts/test.sh) runs on one worker: one compiles, the rest read it.
OTHER_ROBOTS = {p.stem for p in (Path(__file__).parent / "other_robots").glob("*.mperl")}
_SOURCE_PARAMETER = re.compile(r"\[(?:[^\]]*/)?(\w+?)(?:\.mperl)?\]$")


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.nodeid.startswith(LONG):
            item.add_marker(pytest.mark.long)
        source = _SOURCE_PARAMETER.search(item.nodeid)
        if source and source[1] in OTHER_ROBOTS:
            item.add_marker(pytest.mark.xdist_group(source[1]))


def pytest_configure(config):
    """The run's build folder (``tests/builds.py``), shared by xdist's workers: they start
    after this and inherit the environment, so each source is compiled once per run."""
    if not hasattr(config, "workerinput"):
        os.environ["MPERL_TEST_BUILDS"] = tempfile.mkdtemp(prefix="mperl-test-builds-")


def pytest_unconfigure(config):
    if not hasattr(config, "workerinput") and "MPERL_TEST_BUILDS" in os.environ:
        shutil.rmtree(os.environ.pop("MPERL_TEST_BUILDS"), ignore_errors=True)
