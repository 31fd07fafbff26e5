"""The kinds' registry: found by discovery, each kind's drive train in the hardware table, and
no kind named by string outside its own file."""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
from pathlib import Path

import pytest

from mperl_compiler import kinds
from mperl_compiler.ir import Op
from mperl_compiler.kinds import KINDS, ComponentKind, kind_of
from mperl_compiler.runtime import hardware

PACKAGE = Path(kinds.__file__).parent
# Files that may name a kind: the language's habit hints say "write Revolute(yaw ...)", and the
# URDF importer writes .mperl source.  Everything else asks the kind for a property.
MAY_NAME_KINDS = {"frontend/habits.py", "importers/urdf.py"}


def test_every_kind_class_in_the_package_is_registered_in_order():
    found = {}
    for info in pkgutil.iter_modules([str(PACKAGE)]):
        module = importlib.import_module(f"mperl_compiler.kinds.{info.name}")
        for _, value in inspect.getmembers(module, inspect.isclass):
            if (
                issubclass(value, ComponentKind)
                and value is not ComponentKind
                and value.__module__ == module.__name__
            ):
                found[value.name] = value
    assert set(found) == set(KINDS)
    assert all(type(KINDS[name]) is cls for name, cls in found.items())
    assert list(KINDS)[:10] == [
        "Beam", "Link", "Revolute", "Prismatic", "Spherical", "Universal", "Parallelogram",
        "Cable", "FlexBeam", "Helical",
    ]  # fmt: skip
    assert kind_of("Revolute") is KINDS["Revolute"] and kind_of("Gripper") is None


@pytest.mark.parametrize("name", list(KINDS))
def test_each_drive_train_is_in_the_hardware_table(name):
    kind = KINDS[name]
    variables = {**kind.axis_choice, **kind.dynamics}
    flagged = kind.flag_targets if kind.flag_targets is not None else tuple(variables)
    for decl in (variables[v] for v in flagged):
        if decl.measured:
            assert kind.node_kind("measured", decl.unit) == "load_cell"
            continue
        actuator = kind.node_kind("actuated", decl.unit)
        assert actuator in hardware.STEPPER_KINDS
        assert hardware.KIND_UNITS[actuator] == decl.unit
        sensor = kind.node_kind("sensed", decl.unit)
        assert sensor in hardware.KIND_CODES and sensor not in hardware.STEPPER_KINDS
        assert hardware.KIND_UNITS[sensor] == decl.unit
    assert kind.default_motor in hardware.MOTORS


def test_the_stock_motors_are_unchanged():
    # NEMA 17 on a slide's screw and a cable's spool, a 28BYJ-48 on everything that turns.
    motors = {name: kind.default_motor for name, kind in KINDS.items()}
    assert motors["Prismatic"] == motors["Cable"] == "nema17"
    assert {m for n, m in motors.items() if n not in ("Prismatic", "Cable")} == {"28byj48"}
    assert KINDS["Cable"].node_kind("actuated", "m") == "spool"
    assert KINDS["Prismatic"].node_kind("actuated", "m") == "linear_stepper"


def test_a_static_scale_folds_into_the_coefficient():
    op = Op("trans", 2, "H.yaw", 0.5, 0.1, scale="H.lead")
    assert op.coefficient({"H.lead": 0.2}) == pytest.approx(0.1)
    assert op.value(3.0, {"H.lead": 0.2}) == pytest.approx(0.1 + 0.3)
    with pytest.raises(KeyError):
        op.coefficient({"H.lead": None})
    renamed = op.renamed({"H.yaw": "H.meet2.yaw"})
    assert (renamed.param, renamed.scale) == ("H.meet2.yaw", "H.lead")
    assert Op("rot", 0, "R.yaw", -1.0).coefficient({}) == -1.0


def _kind_strings(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text())
    return [
        (node.lineno, node.value)
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant) and node.value in KINDS
    ]


def test_no_kind_is_named_outside_its_own_file():
    root = PACKAGE.parent
    offenders = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        if rel.startswith("kinds/") or rel in MAY_NAME_KINDS:
            continue
        offenders += [f"{rel}:{line}: {text!r}" for line, text in _kind_strings(path)]
    assert not offenders, "ask the kind for a property instead:\n" + "\n".join(offenders)
