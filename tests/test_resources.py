"""The grammar, templates and version come from the same tree as the running code."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mperl_compiler
from mperl_compiler.resources import VERSION, data_folder

ROOT = Path(__file__).resolve().parents[1]


def _folders_seen_from(path_entry: Path, cwd: Path) -> list[str]:
    code = (
        "import mperl_compiler.resources as r;"
        "print(r.data_folder('grammar')); print(r.data_folder('templates'))"
    )
    result = subprocess.run(
        [sys.executable, "-c", code],
        cwd=cwd,
        env={"PYTHONPATH": str(path_entry)},
        capture_output=True,
        text=True,
        check=True,
    )
    return result.stdout.split()


def test_a_checkout_uses_its_own_grammar_and_templates(tmp_path):
    # An edit to grammar/ or templates/ in a checkout must be what the checkout runs.
    assert _folders_seen_from(ROOT, tmp_path) == [str(ROOT / "grammar"), str(ROOT / "templates")]


def test_an_install_uses_its_package_data(tmp_path):
    # A copy of the package without the checkout around it (as pip installs it).
    target = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "-q",
            "--no-deps",
            "--target",
            str(target),
            str(ROOT),
        ],
        check=True,
        capture_output=True,
    )
    grammar, templates = _folders_seen_from(target, tmp_path)
    assert Path(grammar) == target / "mperl_compiler" / "grammar"
    assert (Path(grammar) / "mperl.lark").read_text() == (
        ROOT / "grammar" / "mperl.lark"
    ).read_text()
    assert sorted(p.name for p in Path(templates).glob("*.j2")) == sorted(
        p.name for p in (ROOT / "templates").glob("*.j2")
    )


def test_one_version_everywhere():
    assert mperl_compiler.__version__ == VERSION
    assert (data_folder("grammar") / "mperl.lark").is_file()


def test_every_package_folder_ships():
    """pyproject.toml lists the packages by hand: a new folder missing from the list would be
    left out of the wheel (and work only in a checkout)."""
    import tomllib

    listed = set(
        tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    )
    folders = {
        ".".join(init.parent.relative_to(ROOT).parts)
        for init in (ROOT / "mperl_compiler").rglob("__init__.py")
    }
    assert folders, "no package found"
    assert folders - listed == set()
