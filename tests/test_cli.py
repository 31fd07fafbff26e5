"""``mperlc``: arguments, exit codes, the atomic output folder, and that no traceback escapes.

Most tests replace the pipeline (``analyse``, ``summary_text``, ``build``) by a small fake, so
they test the command line and the front end alone; two run the real compiler end to end.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from mperl_compiler import cli
from mperl_compiler.diagnostics import SourceError, Span

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.mperl"))

ROBOT = """\
R0 = Revolute(yaw in (-pi/2, pi/2), actuated)
Arm = R0 -> Beam(length=1) -> Revolute(actuated)
Anchor(R0, (0, 0, 0))
EndEffector(Arm.tail)
"""


class FakePipeline:
    """Records what the CLI hands to the pipeline; ``fail`` makes ``build`` fail midway."""

    def __init__(self):
        self.calls: list[tuple[str, dict]] = []
        self.fail: BaseException | None = None

    def analyse(self, program, options):
        self.calls.append(("analyse", dict(options)))
        return SimpleNamespace(program=program, warnings=[])

    def preflight(self, analysis, options):
        self.calls.append(("preflight", dict(options)))

    def summary_text(self, analysis):
        return f"robot {analysis.program.module}: {len(analysis.program.components)} components"

    def run_actions(self, analysis):
        return []

    def build(self, program, options, out_dir: Path):
        self.calls.append(("build", dict(options)))
        (out_dir / f"{program.module}.py").write_text("# controller\n")
        (out_dir / "meshes").mkdir()
        (out_dir / "meshes" / "R0.stl").write_text("solid R0\n")
        if self.fail is not None:
            raise self.fail
        return ["B0.length = 0.765"]


@pytest.fixture
def fake(monkeypatch):
    pipeline = FakePipeline()
    monkeypatch.setattr(cli, "_pipeline", lambda: pipeline)
    return pipeline


@pytest.fixture
def robot(tmp_path) -> Path:
    path = tmp_path / "two-link.mperl"
    path.write_text(ROBOT, encoding="utf-8")
    return path


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if ".new-" in p.name or ".old-" in p.name)


# ---------------------------------------------------------------- check
def test_check_prints_the_summary(fake, robot, capsys):
    code, out, err = run(capsys, "check", str(robot))
    assert (code, err) == (0, "")
    assert out == "robot two_link: 3 components\n"


def test_options_reach_the_pipeline(fake, robot, capsys):
    robot.write_text(ROBOT + "Settings(scale=0.5)\n")
    assert run(capsys, "check", str(robot))[0] == 0
    assert fake.calls[-1][1]["scale"] == 0.5
    assert run(capsys, "check", str(robot), "--scale", "0.1", "--allow-underactuated")[0] == 0
    options = fake.calls[-1][1]
    assert options["scale"] == 0.1 and options["allow_underactuated"] is True
    assert options["source"] == str(robot)


def test_source_errors_exit_1_with_position(fake, tmp_path, capsys):
    bad = tmp_path / "bad.mperl"
    bad.write_text("R0 = Revolute(actuatd)\nX = Q\n")
    code, out, err = run(capsys, "check", str(bad))
    assert code == 1 and out == ""
    assert err.splitlines()[0] == (
        f"{bad}:1:15: error: Revolute takes no flag 'actuatd' (flags: actuated, sensed);"
        " did you mean 'actuated'?"
    )
    assert f"{bad}:2:5: error: 'Q' is not defined" in err
    assert "Traceback" not in err and fake.calls == []


def test_errors_of_the_analysis_are_rendered_too(fake, robot, capsys, monkeypatch):
    def analyse(program, options):
        raise SourceError("the mechanism cannot move", Span(4, 1, 4, 12))

    monkeypatch.setattr(fake, "analyse", analyse)
    code, _, err = run(capsys, "check", str(robot))
    assert code == 1
    assert err == (
        f"{robot}:4:1: error: the mechanism cannot move\n"
        "    EndEffector(Arm.tail)\n    ^~~~~~~~~~~\n"
    )


def test_an_internal_error_is_one_line_and_exit_3(fake, robot, capsys, monkeypatch):
    def analyse(program, options):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(fake, "analyse", analyse)
    monkeypatch.delenv("MPERLC_TRACEBACK", raising=False)
    code, out, err = run(capsys, "check", str(robot))
    assert code == 3 and out == ""
    assert err.startswith("mperlc: internal error: ZeroDivisionError: float division by zero")
    assert "please report" in err and len(err.splitlines()) == 1


# ---------------------------------------------------------------- usage
@pytest.mark.parametrize(
    "argv, message",
    [
        ([], "give a file"),
        (["check"], "give the file to check"),
        (["robot.mperl"], "say where to put the outputs"),
        (["a.mperl", "b.mperl", "-o", "x"], "expected one file, got 2"),
        (["check", "x.mperl", "-o", "out"], "'check' writes nothing"),
        (["check", "nope.mperl"], "cannot read 'nope.mperl': no such file"),
        (
            ["check", "x.mperl", "--scale", "-1"],
            "the scale (the printed size of one metre) must be from",
        ),
        (["check", "x.mperl", "--frobnicate"], "unrecognized arguments: --frobnicate"),
    ],
)
def test_usage_errors_exit_2(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, *argv)
    assert code == 2, err
    assert message in err and "Traceback" not in err


def test_a_folder_as_input_is_a_usage_error(capsys, tmp_path):
    code, _, err = run(capsys, "check", str(tmp_path))
    assert code == 2 and "it is a folder" in err


def test_help_and_version(capsys):
    code, out, _ = run(capsys, "--help")
    assert code == 0 and "mperlc check FILE" in out and "--allow-underactuated" in out
    code, out, _ = run(capsys, "--version")
    assert code == 0 and out.startswith("mperlc ")


# ---------------------------------------------------------------- the output folder
def test_compile_writes_the_folder(fake, robot, tmp_path, capsys):
    out = tmp_path / "build"
    code, stdout, err = run(capsys, str(robot), "-o", str(out))
    assert code == 0, err
    assert stdout == "B0.length = 0.765\n"
    assert sorted(p.name for p in out.iterdir()) == [".mperlc-build", "meshes", "two_link.py"]
    assert oct(out.stat().st_mode & 0o777) != oct(0o700)  # not left private like a temp dir
    assert leftovers(tmp_path) == []


def test_a_second_build_replaces_the_first(fake, robot, tmp_path, capsys):
    out = tmp_path / "build"
    assert run(capsys, str(robot), "-o", str(out))[0] == 0
    (out / "stale.txt").write_text("from an older build")
    assert run(capsys, str(robot), "-o", str(out))[0] == 0
    assert not (out / "stale.txt").exists() and (out / "two_link.py").exists()
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize(
    "failure, code",
    [(SourceError("cannot reach (9, 9, 9)", Span(3, 1)), 1), (RuntimeError("boom"), 3)],
)
def test_a_failed_build_leaves_the_previous_one(fake, robot, tmp_path, capsys, failure, code):
    out = tmp_path / "build"
    assert run(capsys, str(robot), "-o", str(out))[0] == 0
    (out / "two_link.py").write_text("# the good build\n")
    fake.fail = failure
    assert run(capsys, str(robot), "-o", str(out))[0] == code
    assert (out / "two_link.py").read_text() == "# the good build\n"
    assert leftovers(tmp_path) == []


def test_a_failed_first_build_leaves_nothing(fake, robot, tmp_path, capsys):
    fake.fail = SourceError("cannot reach (9, 9, 9)", Span(3, 1))
    assert run(capsys, str(robot), "-o", str(tmp_path / "build"))[0] == 1
    assert not (tmp_path / "build").exists() and leftovers(tmp_path) == []


def test_output_that_is_a_file(fake, robot, tmp_path, capsys):
    target = tmp_path / "build"
    target.write_text("not a folder")
    code, _, err = run(capsys, str(robot), "-o", str(target))
    assert code == 1  # an output-folder error, as for a folder under a file (no usage line)
    assert err == f"mperlc: error: the output '{target}' exists and is not a folder\n"
    assert target.read_text() == "not a folder" and fake.calls == []


def test_output_under_a_file_cannot_be_written(fake, robot, tmp_path, capsys):
    (tmp_path / "file").write_text("")
    code, _, err = run(capsys, str(robot), "-o", str(tmp_path / "file" / "build"))
    assert code == 1
    assert err == (
        f"mperlc: error: cannot write to '{tmp_path / 'file' / 'build'}':"
        f" '{tmp_path / 'file'}' is a file, not a folder\n"
    )
    code, _, err = run(capsys, str(robot), "-o", str(tmp_path / "file" / "deeper" / "build"))
    assert code == 1 and "is a file, not a folder" in err


def test_refuses_to_replace_a_folder_it_did_not_make(fake, robot, tmp_path, capsys, monkeypatch):
    mine = tmp_path / "documents"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious")
    code, _, err = run(capsys, str(robot), "-o", str(mine))
    assert code == 2 and "not empty and was not made by mperlc" in err
    assert (mine / "thesis.tex").read_text() == "precious"
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, str(robot), "-o", ".")
    assert code == 2 and "contains the current folder" in err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert run(capsys, str(robot), "-o", str(empty))[0] == 0


def test_non_utf8_source(fake, tmp_path, capsys):
    bad = tmp_path / "latin1.mperl"
    bad.write_bytes("R0 = Revolute()\n# caf\xe9\n".encode("latin-1"))
    code, _, err = run(capsys, "check", str(bad))
    assert code == 1
    assert err.splitlines()[:3] == [
        f"{bad}:2:6: error: this file is not valid UTF-8 (byte 0xe9); save it as UTF-8",
        "    # caf\ufffd",
        "         ^",
    ]


def test_a_byte_order_mark_is_accepted(fake, tmp_path, capsys):
    path = tmp_path / "bom.mperl"
    path.write_bytes(b"\xef\xbb\xbf" + ROBOT.encode())
    assert run(capsys, "check", str(path))[0] == 0


# ---------------------------------------------------------------- the real thing
def test_every_example_checks_without_internal_error(capsys):
    for example in EXAMPLES:
        code, _, err = run(capsys, "check", str(example))
        assert code in (0, 1), f"{example.name}: {err}"
        assert "internal error" not in err and "Traceback" not in err


def test_as_a_subprocess_end_to_end(tmp_path):
    pytest.importorskip("numpy")
    example = ROOT / "examples" / "dual_scara.mperl"
    start = time.perf_counter()
    result = subprocess.run(
        [sys.executable, "-m", "mperl_compiler.cli", "check", str(example)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    assert "R0.yaw" in result.stdout
    assert time.perf_counter() - start < 30  # generous: CI machines are slow; see benchmarks
    out = tmp_path / "build"
    result = subprocess.run(
        [sys.executable, "-m", "mperl_compiler.cli", str(example), "-o", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    assert (out / "dual_scara.py").exists()


def test_installed_console_script(tmp_path):
    mperlc = shutil.which("mperlc")
    if mperlc is None:
        pytest.skip("mperlc is not installed (pip install -e .)")
    bad = tmp_path / "bad.mperl"
    bad.write_text("X = (1, 2\n")
    result = subprocess.run(
        [mperlc, "check", str(bad)],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        timeout=60,
        check=False,
    )
    assert result.returncode == 1
    assert result.stderr == (
        f"{bad}:1:5: error: this '(' is never closed; expected ')'\n    X = (1, 2\n        ^\n"
    )
