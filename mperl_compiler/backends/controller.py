"""Controller backend: the model in, ``<module>.py`` out.

The solvers are the ordinary, tested modules in ``mperl_compiler/runtime``; their source is
inlined into the generated file so it stays one self-contained module (stdlib + numpy).
Only the sections a robot uses are inlined (as Lark's standalone parser generator does):
``RUNTIME_SECTIONS`` pairs each runtime module with the test that opts it in, asked of the
compiler's own ``Kinematics`` of the robot (the one the generated code will build from the
same ``MODEL``), so a five-bar gets the crank legs and no URArm, a serial arm no legs.
Each section keeps its module's docstring as a comment under a ``# from
mperl_compiler/runtime/<path>`` marker, and its functions keep their names, so a traceback
from a generated controller names the runtime function and module it came from.
"""

from __future__ import annotations

import ast
import math
import re
import textwrap
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..frontend.escape import py_string_body
from ..model.describe import describe_closure, describe_frame
from ..model.symbolic import frame_functions
from ..runtime.closed_form import SOLVERS
from ..runtime.kinematics import Kinematics
from ..templating import render
from .pyliteral import data_literal

RUNTIME = Path(__file__).resolve().parent.parent / "runtime"


def _uses(key: str) -> Callable[[Kinematics], bool]:
    """The test of a solver section: the robot's kinematics holds the solver ``key`` names."""

    def test(kin: Kinematics) -> bool:
        cls = SOLVERS[key]
        return any(isinstance(s, cls) for s in (kin.legs, kin.ur_arm, kin.serial))

    test.__name__ = f"uses_{key}"
    return test


def _has_legs(kin: Kinematics) -> bool:
    return kin.legs is not None


def _has_loads(kin: Kinematics) -> bool:
    return "loads" in kin.model


# The runtime's modules in the order a generated controller defines them (each after what
# it needs when the module is executed: base classes, decorators), and the test that opts
# each in (None: every controller has it).
RUNTIME_SECTIONS: tuple[tuple[str, Callable[[Kinematics], bool] | None], ...] = (
    ("errors.py", None),
    ("se3.py", None),
    ("frames.py", None),
    ("lm.py", None),
    ("closed_form.py", None),
    ("singularity.py", None),
    ("assembly.py", None),
    ("inverse.py", None),
    ("legs/common.py", _has_legs),
    ("legs/distance.py", _uses("legs")),
    ("legs/crank.py", _uses("cranks")),
    ("legs/point.py", _uses("points")),
    ("legs/rod.py", _uses("rods")),
    ("analytic6r.py", _uses("ur_arm")),
    ("serial.py", _uses("serial")),
    ("task_targets.py", None),  # points in a z, roll, pitch task; a point and a tool axis
    ("kinematics.py", None),
    ("statics.py", _has_loads),
    ("collision.py", None),
    ("hardware.py", None),  # its bus constants only (``SECTION_NAMES``)
    ("bus/protocol.py", None),
    ("bus/emulator.py", None),
    ("bus/transports.py", None),
    ("bus/buses.py", None),
    ("devices.py", None),
    ("trajectory.py", None),
    ("robot.py", None),
)
# Of these modules, only the top-level names listed (and what they need): the hardware
# table's drive trains and masses are the compiler's; the bus needs its constants.
SECTION_NAMES = {
    "hardware.py": {
        "MICRO",
        "BROADCAST",
        "HOST",
        "FIRST_NODE",
        "MAX_NODE",
        "KIND_CODES",
        "KIND_UNITS",
        "STEPPER_KINDS",
        "UNIT_CODES",
    },
}
# Every module of the runtime is a section or a namespace that is never inlined.
NOT_INLINED = ("__init__.py", "legs/__init__.py", "bus/__init__.py")


def runtime_sections(kin: Kinematics) -> list[str]:
    """The runtime modules (paths under ``runtime/``) a robot with kinematics ``kin`` uses."""
    return [path for path, test in RUNTIME_SECTIONS if test is None or test(kin)]


def inline_source(path: Path, keep: set[str] | None = None) -> tuple[list[str], str]:
    """A runtime module's standard-library/numpy imports, and its body without its
    imports and ``inline:`` blocks (and, given ``keep``, without the top-level statements
    that define other names, with the comments just above them), headed by its marker and
    its docstring as a comment."""
    text = path.read_text(encoding="utf-8")
    tree = ast.parse(text)
    lines = text.splitlines()
    imports, drop = _imports(tree)
    if keep is not None:
        drop |= _unkept(tree, lines, keep)
    body = re.sub(r"\n{4,}", "\n\n\n", "\n".join(_unstripped(lines, drop))).strip("\n")
    if keep is not None:  # the imports the kept statements use
        imports = [i for i in imports if any(re.search(rf"\b{n}\b", body) for n in _bound(i))]
    header = _marker(path.relative_to(RUNTIME).as_posix(), ast.get_docstring(tree) or "")
    return imports, f"{header}\n\n\n{body}\n"


def _imports(tree: ast.Module) -> tuple[list[str], set[int]]:
    """The module's absolute imports (as text), and the lines of every import and of the
    docstring (0-based), which the inlined body leaves out."""
    drop: set[int] = set()
    imports: list[str] = []
    for k, node in enumerate(tree.body):
        is_import = isinstance(node, (ast.Import, ast.ImportFrom))
        is_doc = k == 0 and isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)
        if is_import or is_doc:
            drop.update(range(node.lineno - 1, node.end_lineno))
        if is_import and not _relative(node):
            imports.append(ast.unparse(node))
    return imports, drop


def _relative(node: ast.Import | ast.ImportFrom) -> bool:
    """A package-relative import, or ``from __future__``: neither is inlined."""
    return isinstance(node, ast.ImportFrom) and bool(node.level or node.module == "__future__")


def _unkept(tree: ast.Module, lines: list[str], keep: set[str]) -> set[int]:
    """The lines of the top-level statements defining none of ``keep``, with their
    decorators and the comment lines just above them."""
    drop: set[int] = set()
    for node in tree.body:
        defined = _defined_names(node)
        if defined and not defined & keep:
            drop.update(_statement_lines(node, lines))
    return drop


def _unstripped(lines: list[str], drop: set[int]) -> list[str]:
    """``lines`` without those in ``drop`` and the ``# inline: strip-begin`` … ``-end``
    blocks."""
    out, skipping = [], False
    for i, line in enumerate(lines):
        if line.strip().startswith("# inline: strip-begin"):
            skipping = True
        elif line.strip() == "# inline: strip-end":
            skipping = False
        elif not skipping and i not in drop:
            out.append(line)
    return out


def _marker(name: str, doc: str) -> str:
    """A section's head: the module it comes from and its docstring, as comments."""
    rule = "# " + "-" * 70
    comment = "".join(f"# {line}".rstrip() + "\n" for line in doc.splitlines())
    comment = "#\n" + comment if comment else ""
    return f"{rule}\n# from mperl_compiler/runtime/{name}\n{comment}{rule}"


def _defined_names(node: ast.stmt) -> set[str]:
    """The names a top-level statement defines (a function, a class, assigned names)."""
    if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
        return {node.name}
    targets = node.targets if isinstance(node, ast.Assign) else []
    if isinstance(node, ast.AnnAssign):
        targets = [node.target]
    return {n.id for t in targets for n in ast.walk(t) if isinstance(n, ast.Name)}


def _bound(statement: str) -> list[str]:
    """The names an import statement binds."""
    node = ast.parse(statement).body[0]
    return [(a.asname or a.name).split(".")[0] for a in node.names]


def _sorted_imports(imports: list[str]) -> str:
    """The standard-library imports, ``import x`` lines before ``from x import ...``
    (numpy is imported by the template, after limiting BLAS to one thread); the names of
    one module's ``from`` imports merged."""
    plain = {i for i in imports if "numpy" not in i and i.startswith("import ")} | {"import os"}
    froms: dict[str, set[str]] = {}
    for i in imports:
        match = re.match(r"from (\S+) import (.+)$", i)
        if match and "numpy" not in i:
            froms.setdefault(match[1], set()).update(n.strip() for n in match[2].split(","))
    lines = sorted(plain)
    lines += [f"from {m} import {', '.join(sorted(names))}" for m, names in sorted(froms.items())]
    return "\n".join(lines)


def emit(analysis, version: str) -> dict[str, str]:
    model = analysis.model
    kin = analysis.kinematics()
    frame_code, frame_names = frame_functions(analysis.runtime)
    frame_code = _split_long_tuples(name_frame_inputs(frame_code, kin.names))
    parts = [
        inline_source(RUNTIME / name, SECTION_NAMES.get(name)) for name in runtime_sections(kin)
    ]
    runtime = "\n\n".join(body for _, body in parts)
    imports = _sorted_imports([i for imp, _ in parts for i in imp])
    statics = analysis.statics
    # Escaped for the docstring first (names are the user's), then wrapped.
    equations = [_wrap(py_string_body(describe_frame(f, statics))) for f in model.frames]
    closures = [_wrap(py_string_body(describe_closure(c, model.frames))) for c in model.closures]
    home_pose = kin.pose(analysis.home)
    target = ", ".join(f"{v:.3g}" for v in home_pose[:3, 3])
    actuators = model.actuators
    values = "{" + ", ".join(f"'{n}': {analysis.home[kin.index[n]]:.3g}" for n in actuators[:2])
    values += ", ...}" if len(actuators) > 2 else "}"
    data = data_literal(_rounded(analysis.runtime), 0, len("MODEL: dict = "))
    text = render(
        "controller.py.j2",
        module=analysis.program.module,
        source=Path(analysis.program.path).name,
        version=version,
        example_target=target,
        example_values=values,
        actuators=actuators,
        passive=[p.name for p in model.variables if p.role in ("passive", "sensed")],
        task=f"{analysis.mobility.task} (x, y, z)"
        if analysis.mobility.task == "position"
        else "pose (4x4) or position (x, y, z)",
        equations=equations,
        closures=closures,
        runtime=runtime,
        imports=imports,
        frame_code=frame_code,
        frame_tuple=_name_tuple(frame_names, indent=4, used=len("    FRAME_FUNCTIONS = ")),
        model=data,
    )
    return {f"{analysis.program.module}.py": without_unused_helpers(text)}


def without_unused_helpers(text: str) -> str:
    """``text`` without the private top-level functions that nothing else uses, directly or
    through other helpers (a helper of a solver section that another section, not inlined
    here, calls); each with its decorators and the comment lines just above it."""
    tree = ast.parse(text)
    private = {
        node.name: node
        for node in tree.body
        if isinstance(node, ast.FunctionDef) and node.name.startswith("_")
    }
    live = _live_helpers(tree, private)
    lines = text.splitlines()
    drop: set[int] = set()
    for name in private.keys() - live:
        drop.update(_statement_lines(private[name], lines))
    if not drop:
        return text
    kept = "\n".join(line for i, line in enumerate(lines) if i not in drop)
    return re.sub(r"\n{4,}", "\n\n\n", kept) + "\n"


def _live_helpers(tree: ast.Module, private: dict[str, ast.FunctionDef]) -> set[str]:
    """The helpers of ``private`` that the rest of the module uses, directly or through
    other helpers."""
    calls: dict[str, set[str]] = {}  # the names each helper uses
    roots: set[str] = set()  # the names the rest of the module uses
    for node in tree.body:
        if private.get(getattr(node, "name", None)) is node:
            calls[node.name] = _names(node) - {node.name}
        else:
            roots |= _names(node)
    live, todo = set(), [n for n in private if n in roots]
    while todo:
        name = todo.pop()
        if name not in live:
            live.add(name)
            todo += [n for n in calls[name] if n in private]
    return live


def _statement_lines(node: ast.stmt, lines: list[str]) -> range:
    """The lines (0-based) of a top-level statement with its decorators and the comment
    lines just above it."""
    decorators = getattr(node, "decorator_list", ())
    start = min([node.lineno] + [d.lineno for d in decorators]) - 1
    while start > 0 and lines[start - 1].startswith("#"):
        start -= 1
    return range(start, node.end_lineno)


def _names(node: ast.AST) -> set[str]:
    """The names ``node`` uses, as names or as attributes."""
    out: set[str] = set()
    for sub in ast.walk(node):
        if isinstance(sub, ast.Name):
            out.add(sub.id)
        elif isinstance(sub, ast.Attribute):
            out.add(sub.attr)
    return out


def name_frame_inputs(code: str, names: list[str]) -> str:
    """The frame functions with each input ``q_k = q[k]`` commented with its joint variable's
    name (``q_0 = q[0]  # R0.yaw``), so the straight-line code maps back to the source."""

    def named(match: re.Match) -> str:
        k = int(match[2])
        label = names[k].replace("\n", " ") if k < len(names) else ""
        return f"{match[1]}q_{k} = q[{k}]  # {label}" if label else match[0]

    return re.sub(r"^( +)q_(\d+) = q\[\2\]$", named, code, flags=re.M)


def _split_long_tuples(code: str, width: int = 100) -> str:
    """Tuple lines of the frame code longer than ``width`` (``(4, a, b, ...),``: a Jacobian
    column) laid out as ``ruff format`` does: one element a line, with a trailing comma."""
    out = []
    for line in code.splitlines():
        match = re.match(r"^( *)\((.*)\)(,?)$", line)
        if len(line) <= width or not match:
            out.append(line)
            continue
        indent, inner, comma = match.groups()
        items, depth, start = [], 0, 0
        for i, ch in enumerate(inner):
            depth += ch in "(["
            depth -= ch in ")]"
            if ch == "," and depth == 0:
                items.append(inner[start:i].strip())
                start = i + 1
        items.append(inner[start:].strip())
        out.append(f"{indent}(")
        out += [f"{indent}    {item}," for item in items if item]
        out.append(f"{indent}){comma}")
    return "\n".join(out) + ("\n" if code.endswith("\n") else "")


def _rounded(value):
    """Floats as short as they can be without changing them (repr round-trips exactly);
    numpy's scalars as Python's (``np.float64(0.5)`` is written ``0.5``: the same value)."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        return 0.0 if value == 0 else (value if math.isfinite(value) else value)
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_rounded(v) for v in value]
    return value


def _wrap(line: str, width: int = 92) -> str:
    """An equation broken after its ``·`` so that the docstring stays within 100 columns."""
    return "\n        ".join(
        textwrap.wrap(line, width, break_on_hyphens=False, break_long_words=False)
    )


def _name_tuple(names: list[str], indent: int, used: int) -> str:
    """A tuple of names laid out as ``ruff format`` would."""
    flat = "(" + ", ".join(names) + ("," if len(names) == 1 else "") + ")"
    if used + len(flat) <= 100:
        return flat
    pad = " " * (indent + 4)
    return "(\n" + "".join(f"{pad}{n},\n" for n in names) + " " * indent + ")"
