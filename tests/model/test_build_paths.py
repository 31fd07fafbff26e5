"""``model/build.py``: each component's path and ops from its anchor share their
predecessor's prefix (``Shared``) instead of copying it, so a long chain's model is linear in
its length; they read as the lists they stand for."""

from __future__ import annotations

import tracemalloc

import pytest

from mperl_compiler.frontend.check import resolve
from mperl_compiler.frontend.parse import parse
from mperl_compiler.graph.ir import build_graph
from mperl_compiler.graph.passes.split_anchors import split_anchors
from mperl_compiler.model.build import Shared, build_model


def test_shared_reads_as_the_list_it_stands_for():
    a = Shared(None, ["x", "y"])
    b = Shared(a, ["z"])
    c = Shared(Shared(b, []), ["w", "v"])
    expected = ["x", "y", "z", "w", "v"]
    assert list(c) == expected and len(c) == 5 and c == expected and bool(Shared(None, [])) is False
    for i in range(-5, 5):
        assert c[i] == expected[i]
    assert c[1:4] == expected[1:4] and c[-2:] == expected[-2:]
    assert c + ["u"] == expected + ["u"]
    with pytest.raises(IndexError):
        c[5]
    with pytest.raises(IndexError):
        c[-6]


def chain(joints: int) -> str:
    lines = []
    for i in range(joints):
        lines += [f"R{i} = Revolute(yaw in (-1, 1))", f"B{i} = Beam(length=0.01)"]
    lines.append("Arm = " + " -> ".join(f"R{i} -> B{i}" for i in range(joints)))
    lines += ["Anchor(R0, (0, 0, 0))", f"EndEffector(B{joints - 1})"]
    return "\n".join(lines) + "\n"


def model_of(text: str):
    program = resolve(parse(text), "robot.mperl", text)
    return build_model(program, split_anchors(build_graph(program), program.anchors))


def test_component_paths_are_the_chain_before_them_and_memory_is_linear():
    model = model_of(chain(20))
    names = [f"{k}{i}" for i in range(20) for k in "RB"]
    for n, name in enumerate(names[1:], start=1):
        assert list(model.inputs[name].path) == names[:n]
        assert len(model.inputs[name].ops) == sum(len(model.component_ops[v]) for v in names[:n])

    def peak(joints: int) -> int:
        text = chain(joints)
        program = resolve(parse(text), "robot.mperl", text)
        g = split_anchors(build_graph(program), program.anchors)
        tracemalloc.start()
        build_model(program, g)
        size = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        return size

    small, large = peak(100), peak(400)
    assert large < 6 * small  # 4x the joints: linear, with slack (copies were 16x)
