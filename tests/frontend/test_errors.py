"""Golden error messages: the whole rendered text (message, source line, caret) for each kind
of mistake a user makes.  When a message is improved on purpose, update it here."""

from __future__ import annotations

import pytest

from mperl_compiler import cli
from mperl_compiler.diagnostics import SourceErrors, render
from mperl_compiler.frontend import load
from mperl_compiler.kinds import KINDS

# (what, source, the rendered errors for a file named robot.mperl)
GOLDEN = [
    (
        "syntax error",
        """\
R0 = Revolute(yaw in (-1, 1) actuated)
""",
        """\
robot.mperl:1:30: error: unexpected name 'actuated'; expected ')' or ','
    R0 = Revolute(yaw in (-1, 1) actuated)
                                 ^~~~~~~~
""",
    ),
    (
        "unclosed bracket",
        """\
R0 = Revolute(yaw in (-1, 1), actuated
R1 = Revolute()
""",
        """\
robot.mperl:1:14: error: this '(' is never closed; expected ')'
    R0 = Revolute(yaw in (-1, 1), actuated
                 ^
""",
    ),
    (
        "unknown name",
        """\
Base = Revolute(actuated)
Arm = Base -> Beam() -> Bse
""",
        """\
robot.mperl:2:25: error: 'Bse' is not defined; did you mean 'Base'?
    Arm = Base -> Beam() -> Bse
                            ^~~
""",
    ),
    (
        "unknown kind",
        """\
R0 = Revolut(actuated)
""",
        """\
robot.mperl:1:6: error: unknown component kind 'Revolut'; did you mean 'Revolute'? (kinds: <kinds>)
    R0 = Revolut(actuated)
         ^~~~~~~
""",
    ),
    (
        "unknown parameter",
        """\
B0 = Beam(lenght=1)
""",
        """\
robot.mperl:1:11: error: Beam has no parameter 'lenght'; did you mean 'length'? (parameters: geometry, length)
    B0 = Beam(lenght=1)
              ^~~~~~~~
""",
    ),
    (
        "reversed bounds",
        """\
R0 = Revolute(yaw in (pi/2, -pi/2))
""",
        """\
robot.mperl:1:15: error: the lower bound of yaw (1.5708) must be below its upper bound (-1.5708)
    R0 = Revolute(yaw in (pi/2, -pi/2))
                  ^~~~~~~~~~~~~~~~~~~~
""",
    ),
    (
        "non positive length",
        """\
B0 = Beam(length=0)
""",
        """\
robot.mperl:1:11: error: Beam.length must be positive (got 0)
    B0 = Beam(length=0)
              ^~~~~~~~
""",
    ),
    (
        "bound twice",
        """\
R0 = Revolute()
B0 = Beam()
R0 = Revolute(actuated)
""",
        """\
robot.mperl:3:1: error: 'R0' is already bound at line 1; a name is bound once
    R0 = Revolute(actuated)
    ^~
""",
    ),
    (
        "unknown flag",
        """\
R0 = Revolute(yaw in (-1, 1), actuatd)
""",
        """\
robot.mperl:1:31: error: Revolute takes no flag 'actuatd' (flags: actuated, sensed); did you mean 'actuated'?
    R0 = Revolute(yaw in (-1, 1), actuatd)
                                  ^~~~~~~
""",
    ),
    (
        "anchor unknown component",
        """\
R0 = Revolute(actuated)
Anchor(R1, (0, 0, 0))
""",
        """\
robot.mperl:2:8: error: 'R1' is not defined; did you mean 'R0'?
    Anchor(R1, (0, 0, 0))
           ^~
""",
    ),
    (
        "actuate unknown parameter",
        """\
R0 = Revolute(actuated)
Arm = R0 -> Beam()
Actuate(Arm, {R0.yw: 0.3})
""",
        """\
robot.mperl:3:15: error: unknown parameter 'R0.yw'; did you mean 'R0.yaw'?
    Actuate(Arm, {R0.yw: 0.3})
                  ^~~~~
""",
    ),
    (
        "wrong tuple size",
        """\
R0 = Revolute(actuated)
Anchor(R0, (0, 0))
""",
        """\
robot.mperl:2:12: error: a position has three coordinates (x, y, z), not 2
    Anchor(R0, (0, 0))
               ^~~~~~
""",
    ),
    (
        "rpy size",
        """\
R0 = Revolute(actuated)
Anchor(R0, (0, 0, 0), rpy=(0, pi))
""",
        """\
robot.mperl:2:27: error: rpy has three (roll, pitch, yaw) angles, not 2
    Anchor(R0, (0, 0, 0), rpy=(0, pi))
                              ^~~~~~~
""",
    ),
    (
        "division by zero",
        """\
L = 0
B0 = Beam(length=1/L)
""",
        """\
robot.mperl:2:20: error: division by zero
    B0 = Beam(length=1/L)
                       ^
""",
    ),
    (
        "math domain",
        """\
B0 = Beam(length=sqrt(1 - 2))
""",
        """\
robot.mperl:1:18: error: sqrt(-1) is undefined
    B0 = Beam(length=sqrt(1 - 2))
                     ^~~~~~~~~~~
""",
    ),
    (
        "cycle",
        """\
A = Revolute()
B = Beam()
Up = A -> B
Down = B -> A
""",
        """\
robot.mperl:4:10: error: this makes a cycle: A -> B -> A; frames must run one way along the graph
    Down = B -> A
             ^~
""",
    ),
    (
        "home not end effector",
        """\
R0 = Revolute(actuated)
Arm = R0 -> Beam() -> Revolute()
EndEffector(Arm.tail)
Home(R0, (1, 0, 0))
""",
        """\
robot.mperl:4:1: error: Home gives the end effector's pose; 'R0' is not the end effector ('Arm.Revolute1' is)
    Home(R0, (1, 0, 0))
    ^~~~~~~~~~~~~~~~~~~
""",
    ),
    (
        "preserve outside",
        """\
R0 = Revolute(actuated)
R9 = Revolute()
Arm1 = R0 -> Beam()
Arm2 = Clone(Arm1, preserve=R9)
""",
        """\
robot.mperl:4:29: error: 'R9' is not part of 'Arm1'
    Arm2 = Clone(Arm1, preserve=R9)
                                ^~
""",
    ),
    (
        "two end effectors",
        """\
R0 = Revolute(actuated)
R1 = Revolute()
EndEffector(R0)
EndEffector(R1)
""",
        """\
robot.mperl:4:1: error: the end effector is already 'R0' (line 3); a robot has one
    EndEffector(R1)
    ^~~~~~~~~~~~~~~
""",
    ),
    (
        "used before bound",
        """\
Arm = R0 -> Beam()
R0 = Revolute()
""",
        """\
robot.mperl:1:7: error: 'R0' is used before it is bound (at line 2)
    Arm = R0 -> Beam()
          ^~
""",
    ),
    (
        "static actuated",
        """\
B0 = Beam()
Actuate(B0, {B0.length: 2})
""",
        """\
robot.mperl:2:14: error: 'B0.length' is a fixed dimension; Actuate sets joint variables
    Actuate(B0, {B0.length: 2})
                 ^~~~~~~~~
""",
    ),
    (
        "index out of range",
        """\
A = Revolute()
Arm = A -> Beam()
Leg = Decompose(Arm)[1]
""",
        """\
robot.mperl:3:22: error: 'Decompose(Arm)' has 1 chain; index 1 is out of range (0 to 0)
    Leg = Decompose(Arm)[1]
                         ^
""",
    ),
    (
        "head of system",
        """\
A = Revolute()
B = Beam()
S = Merge(A -> B, B -> Link())
Anchor(S.head, (0, 0, 0))
""",
        """\
robot.mperl:4:10: error: 'S' has 2 chains, so no single head; use Decompose(S)[i].head
    Anchor(S.head, (0, 0, 0))
             ^~~~
""",
    ),
    (
        "several errors in one run",
        """\
A = Revolut()
B = A -> Beam()  # uses the failed A: no second error
C = Beam(length=-1)
D = Link(x=E)
""",
        """\
robot.mperl:1:5: error: unknown component kind 'Revolut'; did you mean 'Revolute'? (kinds: <kinds>)
    A = Revolut()
        ^~~~~~~
robot.mperl:3:10: error: Beam.length must be positive (got -1)
    C = Beam(length=-1)
             ^~~~~~~~~
robot.mperl:4:12: error: 'E' is not defined
    D = Link(x=E)
               ^
""",
    ),
]


def rendered(source: str) -> str:
    with pytest.raises(SourceErrors) as info:
        load("robot.mperl", source)
    return "".join(render(e, source, "robot.mperl") + "\n" for e in info.value.errors)


@pytest.mark.parametrize("what, source, expected", GOLDEN, ids=[g[0] for g in GOLDEN])
def test_golden_message(what, source, expected):
    # The kinds are listed as registered (kinds/): a new kind is one file, not a golden edit.
    assert rendered(source) == expected.replace("<kinds>", ", ".join(KINDS))


def test_at_least_fifteen_kinds_of_mistake():
    assert len(GOLDEN) >= 15


def test_deep_nesting(capsys):
    source = "A = Revolute()\nS = " + "Merge(" * 3000 + "A" + ")" * 3000 + "\n"
    text = rendered(source)
    head = "robot.mperl:2:1: error: this statement is nested too deeply\n    S = Merge(Merge("
    assert text.startswith(head)
    assert text.splitlines()[2].startswith("    ^~~~")  # the caret line is cut to a window
    assert len(text.splitlines()[1]) < 120


# The errors below come from the command line; its stderr is compared whole.
def run(capsys, *argv) -> tuple[int, str]:
    code = cli.main(list(argv))
    return code, capsys.readouterr().err


def test_non_utf8_bytes(tmp_path, capsys):
    path = tmp_path / "robot.mperl"
    path.write_bytes(b"B0 = Beam(length=1)\nR0 = Revolute(yaw in (-1, 1)) \xff\xfe\n")
    code, err = run(capsys, "check", str(path))
    assert code == 1
    assert err == (
        f"{path}:2:31: error: this file is not valid UTF-8 (byte 0xff); save it as UTF-8\n"
        "    R0 = Revolute(yaw in (-1, 1)) \ufffd\ufffd\n"
        "                                  ^\n"
    )


def test_unwritable_output_folder(tmp_path, capsys):
    path = tmp_path / "robot.mperl"
    path.write_text("R0 = Revolute(actuated)\n")
    (tmp_path / "out").write_text("a file where a folder should be")
    code, err = run(capsys, str(path), "-o", str(tmp_path / "out" / "build"))
    assert code == 1
    assert err == (
        f"mperlc: error: cannot write to '{tmp_path}/out/build': '{tmp_path}/out' is a file,"
        " not a folder\n"
    )


def test_output_folder_is_a_file(tmp_path, capsys):
    path = tmp_path / "robot.mperl"
    path.write_text("R0 = Revolute(actuated)\n")
    (tmp_path / "build").write_text("")
    code, err = run(capsys, str(path), "-o", str(tmp_path / "build"))
    assert code == 1
    assert err.splitlines()[-1] == (
        f"mperlc: error: the output '{tmp_path}/build' exists and is not a folder"
    )
