"""The checker: names, chains, Clone/Merge/Decompose, user components, statements, errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from mperl_compiler.diagnostics import SourceError, SourceErrors
from mperl_compiler.frontend import load
from mperl_compiler.frontend.check import module_name, serial_chains

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = sorted((ROOT / "examples").glob("*.mperl"))

DUAL_SCARA = """\
# dual SCARA (five-bar)
B0 = Beam(length=1)
B1 = Beam(length=1)
R0 = Revolute(yaw in (-pi/2, pi/2), actuated)
R1 = Revolute()
R2 = Revolute()
Arm1 = R0 -> B0 -> R1 -> B1 -> R2
Arm2 = Clone(Arm1, preserve=R2)
DualScara = Merge(Arm1, Arm2)
Anchor(R0, (0, 0, 0))
Anchor(Arm2.head, (2, 0, 0))
EndEffector(R2)
"""


def program(text: str):
    return load("test.mperl", text)


def failures(text: str) -> list[SourceError]:
    with pytest.raises(SourceErrors) as info:
        program(text)
    return info.value.errors


def test_dual_scara():
    p = program(DUAL_SCARA)
    assert set(p.components) == {
        "R0",
        "B0",
        "R1",
        "B1",
        "R2",
        "Arm2.R0",
        "Arm2.B0",
        "Arm2.R1",
        "Arm2.B1",
    }
    assert p.edges == [
        ("R0", "B0"),
        ("B0", "R1"),
        ("R1", "B1"),
        ("B1", "R2"),
        ("Arm2.R0", "Arm2.B0"),
        ("Arm2.B0", "Arm2.R1"),
        ("Arm2.R1", "Arm2.B1"),
        ("Arm2.B1", "R2"),
    ]
    roles = {q.name: q.role for q in p.params()}
    assert roles["R0.yaw"] == roles["Arm2.R0.yaw"] == "actuated"
    assert roles["R1.yaw"] == roles["R2.yaw"] == roles["Arm2.R1.yaw"] == "passive"
    assert roles["B0.length"] == roles["Arm2.B0.length"] == "static"
    assert "Arm2.R2.yaw" not in roles  # R2 is preserved, so shared
    assert p.param("Arm2.R0.yaw").hi == pytest.approx(1.5707963)
    assert [c.name for c in p.chains] == ["Arm1", "Arm2"]
    assert p.chains[1].components == ["Arm2.R0", "Arm2.B0", "Arm2.R1", "Arm2.B1", "R2"]
    assert p.systems["DualScara"] == [
        "R0",
        "B0",
        "R1",
        "B1",
        "R2",
        "Arm2.R0",
        "Arm2.B0",
        "Arm2.R1",
        "Arm2.B1",
    ]
    assert [a.component for a in p.anchors] == ["R0", "Arm2.R0"]
    assert p.anchors[1].position == (2.0, 0.0, 0.0) and p.anchors[1].rpy == (0.0, 0.0, 0.0)
    assert p.end_effector == "R2" and p.end_effector_span.line == 12
    assert p.module == "test"


def test_inline_components_are_named_after_their_chain():
    p = program(
        "U1 = Universal()\n"
        "Leg1 = U1 -> Prismatic(x in (0.5, 1), actuated) -> Link(z=1) -> Prismatic() -> Link()\n"
    )
    assert list(p.components) == [
        "U1",
        "Leg1.Prismatic1",
        "Leg1.Link1",
        "Leg1.Prismatic2",
        "Leg1.Link2",
    ]
    assert p.param("Leg1.Prismatic1.x").role == "actuated"
    assert p.param("Leg1.Prismatic1.x").lo == 0.5
    assert p.param("Leg1.Link1.z").value == 1.0


def test_a_bare_axis_chooses_it_with_default_bounds():
    p = program("R = Revolute(pitch)\nP = Prismatic(z, sensed)\n")
    assert [q.name for q in p.components["R"].params] == ["R.pitch"]
    assert p.param("P.z").role == "sensed"


def test_a_name_in_two_chains_is_the_same_vertex():
    p = program("A = Revolute()\nB = Beam()\nC = Link()\nX = A -> B\nY = C -> B\n")
    assert p.edges == [("A", "B"), ("C", "B")]
    assert len(p.components) == 3


def test_chains_splice_into_chains():
    p = program("A = Revolute()\nB = Beam()\nLeg = A -> B\nArm = Link() -> Leg -> Revolute()\n")
    assert p.edges == [("A", "B"), ("Arm.Link1", "A"), ("B", "Arm.Revolute1")]
    assert p.systems["Arm"] == ["Arm.Link1", "A", "B", "Arm.Revolute1"]


def test_head_tail_and_dotted_names():
    p = program(
        DUAL_SCARA
        + "Home(R2, (1, 1.2, 0))\n"
        + "X = Arm1.tail\nY = Arm2.R1\nZ = Arm1.B1\nActuate(Arm2, {Arm2.head.yaw: 0.1})\n"
    )
    assert p.systems.get("X") is None  # an alias of a component, not a system
    assert p.actions[0].values == {"Arm2.R0.yaw": 0.1}
    assert p.home.component == "R2" and p.home.rpy is None


def test_clone_not_bound_directly_gets_a_prefix():
    p = program(
        "R0 = Revolute(actuated)\nR2 = Revolute()\nArm1 = R0 -> Beam() -> R2\n"
        "S = Merge(Arm1, Clone(Arm1, preserve=(R2,)))\n"
    )
    assert [c for c in p.components if c.startswith("S.")] == ["S.Clone1.R0", "S.Clone1.Arm1.Beam1"]
    assert ("S.Clone1.Arm1.Beam1", "R2") in p.edges
    assert [c.name for c in p.chains] == ["Arm1", "S.Clone1"]
    assert p.param("S.Clone1.R0.yaw").role == "actuated"


def test_clone_of_a_system_and_preserve_tuple():
    p = program(
        "A = Revolute()\nB = Revolute()\nT = Link()\nL1 = A -> Beam() -> T\nL2 = B -> Beam() -> T\n"
        "S = Merge(L1, L2)\nS2 = Clone(S, preserve=(A, B))\n"
    )
    assert [c.name for c in p.chains] == ["L1", "L2", "S2.L1", "S2.L2"]
    assert p.chains[2].components == ["A", "S2.L1.Beam1", "S2.T"]
    assert "S2.A" not in p.components


def test_decompose_and_index():
    p = program(
        DUAL_SCARA + "D = Decompose(DualScara)\nFirst = D[0]\nSecond = Decompose(DualScara)[1]\n"
        "Jacobian(Decompose(DualScara)[1])\n"
    )
    assert p.systems["First"] == ["R0", "B0", "R1", "B1", "R2"]
    assert p.systems["Second"] == ["Arm2.R0", "Arm2.B0", "Arm2.R1", "Arm2.B1", "R2"]
    assert p.actions[0].system == "Decompose(DualScara)[1]"
    assert p.systems["Decompose(DualScara)[1]"] == p.systems["Second"]
    assert [c.name for c in p.chains] == ["Arm1", "Arm2"]  # derived chains are not new chains


def test_serial_chains_cover_every_edge_base_to_tip():
    delta = [("M1", "A1"), ("A1", "T"), ("M2", "A2"), ("A2", "T"), ("T", "Tool")]
    assert serial_chains(["M1", "A1", "M2", "A2", "T", "Tool"], delta) == [
        ["M1", "A1", "T", "Tool"],
        ["M2", "A2", "T", "Tool"],
    ]
    tree = [("B", "X1"), ("X1", "X2"), ("B", "Y1")]
    assert serial_chains(["B", "X1", "X2", "Y1", "Lone"], tree) == [
        ["B", "X1", "X2"],
        ["B", "Y1"],
        ["Lone"],
    ]


def test_user_components_make_fresh_parts():
    p = program(
        "component Leg(L, lo=0.1) = Revolute(actuated) -> Beam(length in (lo, L))\n"
        "component Joint(limit) = Revolute(yaw in (-limit, limit), actuated)\n"
        "Leg1 = Leg(0.5)\n"
        "J = Joint(1)\n"
        "Arm = J -> Leg(0.3) -> Leg(L=0.4, lo=0.2) -> Joint(2)\n"
    )
    assert list(p.components) == [
        "Leg1.Revolute1",
        "Leg1.Beam1",
        "J",
        "Arm.Leg1.Revolute1",
        "Arm.Leg1.Beam1",
        "Arm.Leg2.Revolute1",
        "Arm.Leg2.Beam1",
        "Arm.Joint1",
    ]
    assert (p.param("Leg1.Beam1.length").lo, p.param("Leg1.Beam1.length").hi) == (0.1, 0.5)
    assert p.param("Arm.Leg2.Beam1.length").lo == 0.2
    assert p.param("J.yaw").hi == 1.0
    assert ("Arm.Leg1.Beam1", "Arm.Leg2.Revolute1") in p.edges
    assert [c.name for c in p.chains] == ["Leg1", "Arm"]


def test_constants_points_settings_and_actions():
    p = program(
        "L = 0.5\nP1 = (1, 2, 0)\nR0 = Revolute(actuated)\nB0 = Beam(length=2*L)\n"
        'Arm = R0 -> B0\nSettings(scale=0.1, units="mm")\n'
        "Move(Arm, P1, (0, L, 0))\nTransformationMatrix(Arm)\nGetParameters(R0)\n"
    )
    assert p.param("B0.length").value == 1.0
    assert p.options == {"scale": 0.1, "units": "mm"}
    move, matrix, params = p.actions
    assert move.kind == "Move" and move.targets == [(1.0, 2.0, 0.0), (0.0, 0.5, 0.0)]
    assert matrix.kind == "TransformationMatrix" and matrix.system == "Arm"
    assert params.system == "R0" and p.systems["R0"] == ["R0"]


def test_unknown_lengths_for_synthesis():
    p = program("B0 = Beam(length in (0.2, 2))\nB1 = Beam(length=?)\n")
    assert p.param("B0.length").value is None and p.param("B0.length").lo == 0.2
    assert p.param("B1.length").value is None


def test_several_errors_are_reported_and_failed_names_stay_quiet():
    found = failures(
        "A = Revolut()\n"  # unknown kind
        "B = A -> Beam()\n"  # uses the failed A: no second error
        "C = Beam(length=0)\n"  # non-positive
        "D = Q\n"  # unknown name
        "C = Link()\n"  # bound twice
    )
    assert [(e.span.line, e.message.split(";")[0]) for e in found] == [
        (1, "unknown component kind 'Revolut'"),
        (3, "Beam.length must be positive (got 0)"),
        (4, "'Q' is not defined"),
        (5, "'C' is already bound at line 3"),
    ]


@pytest.mark.parametrize(
    "text, message",
    [
        ("A = B\nB = Beam()\n", "'B' is used before it is bound (at line 2)"),
        ("Revolute = Beam()\n", "'Revolute' is a built-in name; choose another name"),
        ("A = Revolute\n", "'Revolute' is a component kind; write Revolute(...) to make one"),
        (
            "A = Revolute()\nA2 = A -> A\n",
            "this chain passes through 'A' twice, which makes a cycle",
        ),
        (
            "A = Revolute()\nB = Revolute()\nX = A -> B\nY = B -> A\n",
            "this makes a cycle: A -> B -> A; frames must run one way along the graph",
        ),
        ("Anchr(R0, (0, 0, 0))\n", "unknown statement 'Anchr'; did you mean 'Anchor'?"),
        ("Revolute()\n", "Revolute(...) makes a component or system; bind it to a name"),
        (
            "A = Revolute()\nAnchor(A, (0, 0, 0))\nAnchor(A, (1, 0, 0))\n",
            "'A' is already anchored at line 2",
        ),
        (
            "A = Revolute()\nAnchor(A, (0, 0, 0), rpy=(0, 0))\n",
            "rpy has three (roll, pitch, yaw) angles, not 2",
        ),
        ("A = Revolute()\nAnchor(A)\n", "usage: Anchor(X, (x, y, z))"),
        (
            "A = Revolute()\nAnchor(A, (0,0,0), rp=(0,0,0))\n",
            "Anchor has no option 'rp'; did you mean 'rpy'?",
        ),
        (
            "A = Revolute()\nB = Beam()\nS = Merge(A -> B, B -> Link())\nEndEffector(S)\n",
            "'S' has 2 chains; name one component",
        ),
        ("A = Beam(length=(1, 2))\n", "Beam.length takes one number; bounds are written"),
        ("A = Revolute(yaw in 1)\n", "bounds are two numbers: 'yaw in (lo, hi)'"),
        ("A = Revolute(3)\n", "Revolute takes named arguments"),
        ("X = Clone(Q9)\n", "'Q9' is not defined"),
        ("A = Revolute()\nX = A[0]\n", "only Decompose(...) can be indexed"),
        ("A = Revolute()\nD = Decompose(A)\nX = D[0.5]\n", "an index is a whole number, not 0.5"),
        ("component L(a) = Revolute() -> L(a)\nX = L(1)\n", "'L' is built from itself"),
        ("component L(a) = Beam(length=a)\nX = L()\n", "L needs a value for 'a'"),
        ("component L(a) = Beam(length=a)\nX = L(1, b=2)\n", "L has no parameter 'b'"),
        ("A = Revolute()\nActuate(A, (1, 2))\n", "Actuate takes a table of parameter values"),
        (
            "A = Revolute()\nB = Revolute()\nActuate(A, {B.yaw: 0})\n",
            "'B.yaw' is not a parameter of 'A'",
        ),
        ("A = Revolute()\nActuate(A, {yaw: 0})\n", "a parameter is named COMPONENT.PARAM"),
        ("A = Revolute()\nX = A.yaw\n", "'A.yaw' is a parameter"),
        ("A = Revolute()\nMove(A)\n", "usage: Move(RS, (x, y, z))"),
        ("A = Revolute()\nMove(A, 1)\n", "expected a target (x, y, z), found something else"),
        ('Settings(units="inch")\n', 'units must be one of "m", "cm", "mm"'),
        ("X = ?\n", "'?' stands for an unknown dimension"),
        ("X = {}\n", "a {...} table only gives the values of Actuate"),
        ('X = "name"\n', "a name stands for a component, a chain, a system, a number or a point"),
        ("A = Revolute()\nX = A + 1\n", "'A' is 'A', not a number"),
        (
            "A = Revolute()\nHome(A, (0, 0, 0))\nHome(A, (0, 0, 1))\n",
            "the home pose is already given",
        ),
        ("A = Revolute()\nActuate(A, {A.yaw: 0, A.yaw: 1})\n", "'A.yaw' is given twice"),
    ],
)
def test_semantic_error_messages(text, message):
    (error,) = failures(text)
    assert error.message.startswith(message), error.message


@pytest.mark.parametrize(
    "path, module",
    [
        ("dual-scara.mperl", "dual_scara"),
        ("robots/my arm.v2.mperl", "my_arm_v2"),
        ("3dof.mperl", "_3dof"),
        ("class.mperl", "_class"),
        ("délta.mperl", "d_lta"),
        ("arm.txt", "arm"),
    ],
)
def test_module_name(path, module):
    assert module_name(path) == module


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_examples_resolve(path):
    p = load(str(path))
    assert p.components and p.anchors and p.end_effector in p.components
    for a, b in p.edges:
        assert a in p.components and b in p.components
    assert p.module == path.stem.replace("-", "_")


def test_front_end_imports_nothing_heavy():
    code = (
        "import sys; from mperl_compiler.frontend import load; import mperl_compiler.cli;"
        f" load({str(EXAMPLES[0])!r});"
        # networkx too: the cycle check (graph/cycles.py) imports it only to name a cycle.
        " heavy = {'sympy', 'scipy', 'trimesh', 'matplotlib', 'manifold3d', 'numpy', 'networkx'};"
        " print(sorted(heavy & set(sys.modules)))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True
    )
    assert out.stdout.strip() == "[]"


def test_module_names_never_shadow_what_the_controller_imports():
    from mperl_compiler.frontend.check import module_name

    assert module_name("math.mperl") == "math_robot"
    assert module_name("numpy.mperl") == "numpy_robot"
    assert module_name("serial.mperl") == "serial_robot"
    assert module_name("my-arm.mperl") == "my_arm"


def test_the_cycle_check_finds_a_cycle_exactly_where_networkx_does():
    """``first_cycle`` answers "no cycle" without importing networkx (graphlib's topological sort) and names a cycle
    with it: on random graphs (self-loops and repeated edges included) it finds one exactly
    when networkx's search does, and what it returns is a closed walk along the edges."""
    import random

    import networkx as nx

    from mperl_compiler.graph.cycles import first_cycle

    rng = random.Random(5)
    for _ in range(300):
        n = rng.randint(1, 8)
        vertices = [f"V{i}" for i in range(n)]
        edges = [(rng.choice(vertices), rng.choice(vertices)) for _ in range(rng.randint(0, 12))]
        graph = nx.MultiDiGraph(edges)
        graph.add_nodes_from(vertices)
        loop = first_cycle(vertices, edges)
        assert (loop is None) == nx.is_directed_acyclic_graph(graph)
        if loop is not None:
            assert loop[0] == loop[-1] and all(e in edges for e in zip(loop, loop[1:]))
