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
from ..model.straight import frame_functions  # (model/symbolic.py: the sympy version)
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
    ("legs/carriage.py", _uses("carriage")),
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
# The sections of the contract's API (the errors, the bus, the devices, trajectories and the
# ``Robot``, and the ``Kinematics`` that ``robot.kinematics`` hands a user): their public
# names stay whether or not the module uses them.
API_SECTIONS = frozenset(
    {
        "errors.py",
        "kinematics.py",
        "hardware.py",
        "bus/protocol.py",
        "bus/emulator.py",
        "bus/transports.py",
        "bus/buses.py",
        "devices.py",
        "trajectory.py",
        "robot.py",
    }
)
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
    """The controller module of ``analysis``: ``{"<module>.py": its text}``."""
    model = analysis.model
    kin = analysis.kinematics()
    frame_code, frame_names = frame_functions(analysis.runtime)
    frame_code = _split_long_tuples(name_frame_inputs(frame_code, kin.names))
    imports, runtime = _runtime_code(kin)
    statics = analysis.statics
    # Escaped for the docstring first (names are the user's), then wrapped.
    equations = [_wrap(py_string_body(describe_frame(f, statics))) for f in model.frames]
    closures = [_wrap(py_string_body(describe_closure(c, model.frames))) for c in model.closures]
    data = data_literal(_rounded(analysis.runtime), 0, len("MODEL: dict = "))
    text = render(
        "controller.py.j2",
        module=analysis.program.module,
        source=Path(analysis.program.path).name,
        version=version,
        **_usage(analysis, kin),
        actuators=model.actuators,
        passive=[p.name for p in model.variables if p.role in ("passive", "sensed")],
        equations=equations,
        closures=closures,
        runtime=runtime,
        imports=imports,
        frame_code=frame_code,
        frame_tuple=_name_tuple(frame_names, indent=4, used=len("    FRAME_FUNCTIONS = ")),
        model=data,
    )
    return {f"{analysis.program.module}.py": without_dead_code(text)}


def _runtime_code(kin: Kinematics) -> tuple[str, str]:
    """The imports and the inlined sections of the runtime a robot uses."""
    parts = [
        inline_source(RUNTIME / name, SECTION_NAMES.get(name)) for name in runtime_sections(kin)
    ]
    imports = _sorted_imports([i for imp, _ in parts for i in imp])
    return imports, "\n\n".join(body for _, body in parts)


def _usage(analysis, kin: Kinematics) -> dict[str, str]:
    """The module docstring's example: a target (home), actuator values, the task."""
    target = ", ".join(f"{v:.3g}" for v in kin.pose(analysis.home)[:3, 3])
    actuators = analysis.model.actuators
    values = "{" + ", ".join(f"'{n}': {analysis.home[kin.index[n]]:.3g}" for n in actuators[:2])
    values += ", ...}" if len(actuators) > 2 else "}"
    task = analysis.mobility.task
    task = f"{task} (x, y, z)" if task == "position" else "pose (4x4) or position (x, y, z)"
    return {"example_target": target, "example_values": values, "task": task}


def without_dead_code(text: str) -> str:
    """``text`` without the code nothing in it uses: the private top-level functions, and in
    the solver sections (not ``API_SECTIONS``) the undecorated functions, classes and
    methods, whose names no live code uses (as a name, an attribute or a string), directly
    or through other dead code -- a helper of a solver that is not inlined here, a method
    only another robot's solver calls; each with its decorators and the comments above it.
    A name counts as used wherever it appears, whatever the object: conservative."""
    tree = ast.parse(text)
    lines = text.splitlines()
    candidates = _candidates(tree, _api_lines(lines))
    drop: set[int] = set()
    for node in _dead(tree, candidates):
        span = _statement_lines(node, lines)
        drop.update(span)
        if node.col_offset:  # a method: with the blank line that parts it from the next
            blank = span.start - 1 if not lines[span.start - 1].strip() else span.stop
            drop.add(blank if blank < len(lines) and not lines[blank].strip() else span.start)
    if not drop:
        return text
    kept = "\n".join(line for i, line in enumerate(lines) if i not in drop)
    return _without_unused_imports(re.sub(r"\n{4,}", "\n\n\n", kept) + "\n")


def _without_unused_imports(text: str) -> str:
    """``text`` without the names its one-line top-level imports bind that nothing uses any
    more (what only dead code used), and without the imports left empty."""
    tree = ast.parse(text)
    used = _words(tree)
    lines = text.splitlines(keepends=True)
    for node in tree.body:
        line = _import_kept(node, used)
        if line is not None:
            lines[node.lineno - 1] = line
    return "".join(lines)


def _words(tree: ast.Module) -> set[str]:
    """The names ``tree`` uses, and every word of its strings (an annotation written as one)."""
    used = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            used.add(node.id)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            used.update(re.findall(r"[A-Za-z_]\w*", node.value))
    return used


def _import_kept(node: ast.stmt, used: set[str]) -> str | None:
    """A one-line import without the names not in ``used`` ("" where none is left); None
    where it stays as it is."""
    if not isinstance(node, (ast.Import, ast.ImportFrom)) or node.lineno != node.end_lineno:
        return None
    names = [a for a in node.names if (a.asname or a.name).split(".")[0] in used]
    if len(names) == len(node.names) or getattr(node, "module", None) == "__future__":
        return None
    node.names = names
    return ast.unparse(node) + "\n" if names else ""


def _dead(tree: ast.Module, candidates: list[ast.stmt]) -> list[ast.stmt]:
    """The ``candidates`` that no live code uses, but never every statement of a class that
    stays (it would have no body): those are kept, and what they use with them."""
    while True:
        dead = _unused(tree, candidates)
        kept = _whole_bodies(tree, {id(n) for n in dead})
        if not kept:
            return dead
        candidates = [n for n in candidates if id(n) not in kept]


def _unused(tree: ast.Module, candidates: list[ast.stmt]) -> list[ast.stmt]:
    """The ``candidates`` that no live code uses: found a round at a time, since code only
    dead code used is dead in the next round.  The module is walked once (the names each
    candidate's own code uses, and the candidate it sits in); the rounds then only read
    those sets."""
    names, outer = _uses_by_owner(tree, {id(n) for n in candidates})
    dead: set[int] = set()  # ids of the candidate nodes found dead
    while True:
        used = _users(names, outer, dead)
        new = {id(n) for n in candidates if not used.get(n.name, set()) - {id(n)}} - dead
        if not new:
            return [n for n in candidates if id(n) in dead]
        dead |= new


def _users(names: dict[int, set[str]], outer: dict[int, int], dead: set[int]):
    """For every name the live code uses: the owners that use it."""
    used: dict[str, set[int]] = {}
    for owner, words in names.items():
        if _live(owner, outer, dead):
            for word in words:
                used.setdefault(word, set()).add(owner)
    return used


def _live(owner: int, outer: dict[int, int], dead: set[int]) -> bool:
    """Whether ``owner`` (0: code that is no candidate) and every candidate around it live."""
    while owner:
        if owner in dead:
            return False
        owner = outer[owner]
    return True


def _whole_bodies(tree: ast.Module, dead: set[int]) -> set[int]:
    """The ids of the statements of the classes that stay whose every statement (but a
    docstring) is in ``dead``."""
    out: set[int] = set()
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and id(node) not in dead:
            body = [s for s in node.body if not _is_docstring(s)]
            if all(id(s) in dead for s in body):
                out |= {id(s) for s in body}
    return out


def _is_docstring(node: ast.stmt) -> bool:
    return isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)


def _api_lines(lines: list[str]) -> set[int]:
    """The (1-based) lines of the contract's API: the template's own code and the sections
    of ``API_SECTIONS``, whose public names a user's script may call."""
    out, api = set(), True  # the template's head is the module's own
    for k, line in enumerate(lines, 1):
        match = re.match(r"# from mperl_compiler/runtime/(\S+)$", line)
        if match:
            api = match[1] in API_SECTIONS
        elif line.startswith("# fmt: off"):  # the template's model, frames and ``Robot``
            api = True
        if api:
            out.add(k)
    return out


def _candidates(tree: ast.Module, api: set[int]) -> list[ast.FunctionDef | ast.ClassDef]:
    """The definitions that go where nothing uses them: private top-level functions
    anywhere; outside the API, undecorated top-level functions and classes (a decorated one
    may register itself) and the methods of top-level classes (not ``__dunder__``)."""
    out: list = []
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and node.name.startswith("_"):
            out.append(node)
        elif isinstance(node, (ast.FunctionDef, ast.ClassDef)) and node.lineno not in api:
            out += _solver_candidates(node)
    return out


def _solver_candidates(node: ast.FunctionDef | ast.ClassDef) -> list[ast.stmt]:
    """A solver section's definition, unless decorated (it may register itself), and the
    methods of a class (not ``__dunder__``)."""
    out: list[ast.stmt] = [] if node.decorator_list else [node]
    if isinstance(node, ast.ClassDef):
        out += [m for m in node.body if isinstance(m, ast.FunctionDef) and m.name[:2] != "__"]
    return out


def _uses_by_owner(
    tree: ast.Module, candidates: set[int]
) -> tuple[dict[int, set[str]], dict[int, int]]:
    """The names each owner's own code uses (an owner: a candidate's id, 0 for code that is
    no candidate; a candidate's code excludes the candidates nested in it), and for every
    candidate the owner it sits in."""
    names: dict[int, set[str]] = {0: set()}
    outer: dict[int, int] = {}

    def visit(node: ast.AST, owner: int) -> None:
        for child in ast.iter_child_nodes(node):
            inner = owner
            if id(child) in candidates:
                inner = id(child)
                outer[inner] = owner
                names.setdefault(inner, set())
            name = _used_name(child)
            if name is not None:
                names[inner].add(name)
            visit(child, inner)

    visit(tree, 0)
    return names, outer


def _used_name(node: ast.AST) -> str | None:
    """The name ``node`` uses: a name, an attribute, or a string that could be one."""
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return node.attr
    if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value.isidentifier():
        return node.value
    return None


def _statement_lines(node: ast.stmt, lines: list[str]) -> range:
    """The lines (0-based) of a statement with its decorators and the comment lines just
    above it."""
    decorators = getattr(node, "decorator_list", ())
    start = min([node.lineno] + [d.lineno for d in decorators]) - 1
    while start > 0 and lines[start - 1].lstrip().startswith("#"):
        start -= 1
    return range(start, node.end_lineno)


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
