"""Hostile strings (file names, ``geometry=`` paths, names) reach generated Python, C and JSON
only escaped for their target (issue 14, item 1).

The escapes are held to what the targets' own readers make of them: Python's parser gives
back the string, gcc compiles the C literal and the program prints back its bytes; then whole
compiles of sources with hostile names are imported, compiled with gcc and loaded as JSON.
"""

from __future__ import annotations

import ast
import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mperl_compiler import cli
from mperl_compiler.diagnostics import SourceError, Span, render
from mperl_compiler.frontend.escape import (
    c_comment,
    c_string_body,
    py_string,
    py_string_body,
    terminal,
)

ROOT = Path(__file__).resolve().parents[2]
needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")

# Text from the whole Unicode range, lone surrogates (undecodable file names) included.
ANY_TEXT = st.text(st.characters(min_codepoint=0, max_codepoint=0x10FFFF), max_size=40)
NASTY = [
    '"""',
    "'''",
    "\\",
    "\\N{BULLET}",
    "\\x4",
    "\\u12",
    "\\U0001",
    "*/",
    "/*",
    "??/",
    "\n",
    "\r",
    "\x00",
    "\x1b[31m",
    "é",
    "\u2028",
    "\ud800",
    '";__import__("os").system("true");"',
]
HOSTILE_TEXT = st.one_of(
    ANY_TEXT, st.lists(st.sampled_from(NASTY + ["a", " ", "1"]), max_size=12).map("".join)
)


@settings(max_examples=400, deadline=None, database=None)
@given(HOSTILE_TEXT)
def test_python_literals_and_docstrings_give_back_the_text(text):
    assert ast.literal_eval(py_string(text)) == text
    module = ast.parse(f'"""{py_string_body(text)}"""\nx = 1\n')
    assert ast.get_docstring(module, clean=False) == text
    assert len(module.body) == 2  # nothing of the text became code
    py_string(text).encode("utf-8")  # writable as UTF-8, surrogates included


@settings(max_examples=400, deadline=None, database=None)
@given(HOSTILE_TEXT)
def test_comment_and_terminal_text_cannot_act(text):
    comment = c_comment(text)
    assert "*/" not in comment and "/*" not in comment and comment.isascii()
    assert comment.isprintable()
    shown = terminal(text)
    assert all(c.isprintable() or c == " " for c in shown)
    shown.encode("utf-8")
    error = SourceError(f"geometry file '{text}' not found", Span(9, 1))  # past the end
    rendered = render(error, "x = 1\n", f"{text}.mperl")
    assert "\x1b" not in rendered and "\r" not in rendered
    assert len(rendered.split("\n")) == 1  # no line of the message's own


@needs_gcc
@settings(
    max_examples=4, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow]
)
@given(st.lists(HOSTILE_TEXT, min_size=30, max_size=30))
def test_c_strings_and_comments_compile_and_hold_the_bytes(tmp_path_factory, texts):
    folder = tmp_path_factory.mktemp("c")
    lines = ["#include <stdio.h>", "static const char *const TEXTS[] = {"]
    for text in texts:
        lines.append(f'    /* {c_comment(text)} */ "{c_string_body(text)}",')
    lines += [
        "};",
        "int main(void) {",
        "    for (unsigned i = 0; i < sizeof TEXTS / sizeof *TEXTS; i++) {",
        "        for (const unsigned char *c = (const unsigned char *)TEXTS[i]; *c; c++)",
        '            printf("%02x", *c);',
        '        printf("\\n");',
        "    }",
        "    return 0;",
        "}",
    ]
    source = folder / "t.c"
    source.write_text("\n".join(lines) + "\n", encoding="ascii")
    binary = folder / "t"
    built = subprocess.run(
        ["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-trigraphs",
         str(source), "-o", str(binary)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert built.returncode == 0, built.stderr
    out = subprocess.run([str(binary)], capture_output=True, text=True, check=True).stdout
    for text, line in zip(texts, out.split("\n")):
        # C strings end at the first NUL byte: compare up to it.
        expected = b"".join(
            bytes([ord(c) - 0xDC00])  # an undecodable byte of a file name, as os.fsdecode
            if "\udc80" <= c <= "\udcff"
            else c.encode("utf-8", "surrogatepass")
            for c in text
        )
        assert line == expected.split(b"\0")[0].hex()


ROBOT = """\
B0 = Beam(length=0.5{geometry})
R0 = Revolute(yaw in (-pi/2, pi/2), actuated)
Arm = R0 -> B0
Anchor(R0, (0, 0, 0))
EndEffector(B0)
"""
# File names Linux allows (no '/', no NUL), each aimed at one target.
HOSTILE_FILES = [
    'x""";__import__("os").system("echo INJECTED");"""',
    "\\N{x}\\x\\u\\U'",
    "a\nb\r\tc\x1b[31m",
    "é ü ∑ 😀 *\\",
]


@needs_gcc
@pytest.mark.parametrize("stem", HOSTILE_FILES)
def test_a_hostile_file_name_compiles_to_outputs_that_load(tmp_path, stem, capsys):
    folder = tmp_path / "src"
    (folder / "d*").mkdir(parents=True)
    # A geometry= path with a comment's end, backslashes, a control character and non-ASCII.
    geometry = "d*/p\\rt \x01é\\N'.stl"
    import trimesh

    trimesh.creation.box((20.0, 10.0, 10.0)).export(str(folder / geometry))
    source = folder / f"{stem}.mperl"
    source.write_text(ROBOT.format(geometry=f', geometry="{geometry}"'), encoding="utf-8")
    out = tmp_path / "out"
    assert cli.main([str(source), "-o", str(out)]) == 0, capsys.readouterr().err
    (controller,) = out.glob("*.py")
    spec = importlib.util.spec_from_file_location(f"hostile_{abs(hash(stem))}", controller)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    try:
        spec.loader.exec_module(module)
    finally:
        del sys.modules[spec.name]
    assert stem in module.__doc__  # the name, as it is, in the docstring
    assert "INJECTED" not in capsys.readouterr().out
    assert module.Robot().actuators == ("R0.yaw",)
    (header,) = (out / "firmware").glob("*.h")
    text = header.read_text("ascii")
    assert str(folder) not in text and str(tmp_path) not in text  # no folder of the machine
    use = tmp_path / "use.c"
    use.write_text(
        f'#include "{header.name}"\nstatic const char *const names[] = MPERL_NODE_NAMES;\n'
        "int main(void) { return names[0][0] == 'R' ? 0 : 1; }\n"
    )
    built = subprocess.run(
        ["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-fsyntax-only",
         "-I", str(ROOT / "firmware" / "src"), "-I", str(header.parent), str(use)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert built.returncode == 0, built.stderr
    (report,) = out.glob("*.json")
    data = json.loads(report.read_text("utf-8"))
    assert data["source"] == source.name
