"""Controller backend: the model in, ``<module>.py`` out.

The solvers are the ordinary, tested modules in ``mperl_compiler/runtime``; their source is
inlined into the generated file so it stays one self-contained module (stdlib + numpy).
"""

from __future__ import annotations

import ast
import math
from pathlib import Path

from ..frontend.escape import py_string_body
from ..model.describe import describe_closure, describe_frame
from ..model.symbolic import frame_functions
from ..templating import render
from .pyliteral import literal

RUNTIME = Path(__file__).resolve().parent.parent / "runtime"
RUNTIME_MODULES = (
    "core.py",
    "legs.py",
    "analytic6r.py",
    "serial.py",
    "statics.py",
    "hardware.py",
    "bus.py",
    "robot.py",
)


def inline_source(path: Path) -> tuple[list[str], str]:
    """A runtime module's standard-library/numpy imports, and its body without its
    docstring, imports and ``inline:`` blocks."""
    text = path.read_text(encoding="utf-8")
    tree = ast.parse(text)
    lines = text.splitlines()
    drop: set[int] = set()
    imports: list[str] = []
    for node in tree.body:
        is_doc = isinstance(node, ast.Expr) and isinstance(
            getattr(node, "value", None), ast.Constant
        )
        if isinstance(node, (ast.Import, ast.ImportFrom)) or (is_doc and node is tree.body[0]):
            drop.update(range(node.lineno - 1, node.end_lineno))
            relative = isinstance(node, ast.ImportFrom) and (
                node.level or node.module == "__future__"
            )
            if isinstance(node, (ast.Import, ast.ImportFrom)) and not relative:
                imports.append(ast.unparse(node))
    out, skipping = [], False
    for i, line in enumerate(lines):
        if line.strip() == "# inline: strip-begin":
            skipping = True
        elif line.strip() == "# inline: strip-end":
            skipping = False
        elif not skipping and i not in drop:
            out.append(line)
    body = "\n".join(out).strip("\n")
    rule = "# " + "-" * 70
    return imports, f"{rule}\n# from mperl_compiler/runtime/{path.name}\n{rule}\n\n\n{body}\n"


def _sorted_imports(imports: list[str]) -> str:
    """The standard-library imports, ``import x`` lines before ``from x import ...``
    (numpy is imported by the template, after limiting BLAS to one thread)."""
    std = {i for i in imports if "numpy" not in i} | {"import os"}
    return "\n".join(sorted(std, key=lambda s: (s.startswith("from"), s)))


def emit(analysis, version: str) -> dict[str, str]:
    model = analysis.model
    frame_code, frame_names = frame_functions(analysis.runtime)
    parts = [inline_source(RUNTIME / name) for name in RUNTIME_MODULES]
    runtime = "\n\n".join(body for _, body in parts)
    imports = _sorted_imports([i for imp, _ in parts for i in imp])
    statics = analysis.statics
    # Escaped for the docstring first (names are the user's), then wrapped.
    equations = [_wrap(py_string_body(describe_frame(f, statics))) for f in model.frames]
    closures = [_wrap(py_string_body(describe_closure(c, model.frames))) for c in model.closures]
    kin = analysis.kinematics()
    home_pose = kin.pose(analysis.home)
    target = ", ".join(f"{v:.3g}" for v in home_pose[:3, 3])
    actuators = model.actuators
    values = "{" + ", ".join(f"'{n}': {analysis.home[kin.index[n]]:.3g}" for n in actuators[:2])
    values += ", ...}" if len(actuators) > 2 else "}"
    data = literal(_rounded(analysis.runtime), 0, len("MODEL: dict = "))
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
    return {f"{analysis.program.module}.py": text}


def _rounded(value):
    """Floats as short as they can be without changing them (repr round-trips exactly)."""
    if isinstance(value, float):
        return 0.0 if value == 0 else (value if math.isfinite(value) else value)
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_rounded(v) for v in value]
    return value


def _wrap(line: str, width: int = 92) -> str:
    """An equation broken after its ``·`` so that the docstring stays within 100 columns."""
    import textwrap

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
