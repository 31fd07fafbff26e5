"""The README's controller session runs as written, on the example it shows (the dual SCARA
of examples/dual_scara.mperl), and its sample error is what ``mperlc check`` prints."""

from __future__ import annotations

import subprocess
import sys

from tests.robots import ROOT, controller_module

CLI = "import sys; from mperl_compiler.cli import main; sys.exit(main())"  # as ``mperlc``


def _blocks(kind: str) -> list[str]:
    """The README's fenced blocks of language ``kind`` ("" for plain ones)."""
    blocks, lang, body = [], None, []
    for line in (ROOT / "README.md").read_text().splitlines():
        if line.startswith("```"):
            if lang is None:
                lang, body = line[3:].strip(), []
            else:
                if lang == kind:
                    blocks.append("\n".join(body) + "\n")
                lang = None
        elif lang is not None:
            body.append(line)
    return blocks


def test_the_controller_session_runs():
    (session,) = [b for b in _blocks("python") if "from dual_scara import" in b]
    mod = controller_module("dual_scara")
    sys.modules["dual_scara"] = mod
    try:
        exec(compile(session, "README.md", "exec"), {})
    finally:
        del sys.modules["dual_scara"]


def test_the_sample_error_is_what_check_prints(tmp_path):
    (sample,) = [b for b in _blocks("") if b.startswith("$ mperlc check bad.mperl")]
    printed = sample.splitlines()[1:]
    line = int(printed[0].split(":")[1])
    source = [f"B{i} = Beam(length=1)" for i in range(line - 1)] + [printed[1].strip()]
    (tmp_path / "bad.mperl").write_text("\n".join(source) + "\n")
    run = subprocess.run(
        [sys.executable, "-c", CLI, "check", "bad.mperl"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert run.returncode == 1
    assert run.stderr.splitlines()[0] == printed[0]
