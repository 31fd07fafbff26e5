"""The package's import graph: no cycle, and no module outside ``runtime/`` importing another
module's private (``_x``) name.

Every import counts, also one inside a function (a lazy import is how a cycle hides: the
pipeline and the synthesis imported each other that way).  The graph is built from the
source with ``ast`` (nothing is imported), its cycles found with networkx.
"""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx
import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "mperl_compiler"

# Known cycles, to be removed, never added to (the runtime split removed the last one,
# ``core`` <-> ``legs``).
KNOWN_CYCLES: set[frozenset[str]] = (
    set()
)  # none: the runtime split removed the last (core <-> legs)


def module_name(root: Path, path: Path) -> str:
    parts = [root.name, *path.relative_to(root).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules(root: Path) -> dict[str, Path]:
    return {module_name(root, p): p for p in sorted(root.rglob("*.py"))}


def _resolve(name: str, path: Path, node: ast.ImportFrom) -> str:
    """The absolute module of a ``from ... import`` in module ``name`` (file ``path``)."""
    if not node.level:
        return node.module or ""
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    base = package[: len(package) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports(root: Path):
    """``(importer, imported module, names)`` for every import of the package's modules,
    anywhere in their source."""
    known = modules(root)
    for name, path in known.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name in known:
                        yield name, alias.name, ()
            elif isinstance(node, ast.ImportFrom):
                target = _resolve(name, path, node)
                names = tuple(a.name for a in node.names)
                # ``from . import workspace`` imports the submodule (its package is imported
                # first in any case, as for every submodule: that is no edge of its own)
                subs = {n for n in names if f"{target}.{n}" in known}
                for n in sorted(subs):
                    yield name, f"{target}.{n}", ()
                if target in known and len(subs) < len(names):
                    yield name, target, tuple(n for n in names if n not in subs)


def import_graph(root: Path) -> nx.DiGraph:
    g = nx.DiGraph()
    g.add_nodes_from(modules(root))
    g.add_edges_from((a, b) for a, b, _ in imports(root) if a != b)
    return g


def cycles(root: Path) -> list[list[str]]:
    return [sorted(c) for c in nx.strongly_connected_components(import_graph(root)) if len(c) > 1]


def private_imports(root: Path) -> list[str]:
    """``importer: from module import _name`` outside ``<root>/runtime``."""
    runtime = f"{root.name}.runtime"
    return [
        f"{a}: from {b} import {n}"
        for a, b, names in imports(root)
        if not (a == runtime or a.startswith(runtime + "."))
        for n in names
        if n.startswith("_") and not n.startswith("__")
    ]


def test_the_import_graph_has_no_cycle():
    found = [c for c in cycles(PACKAGE) if frozenset(c) not in KNOWN_CYCLES]
    assert not found, f"import cycles: {found}"


def test_no_module_outside_the_runtime_imports_a_private_name():
    assert not private_imports(PACKAGE)


def _package(tmp_path: Path, files: dict[str, str]) -> Path:
    root = tmp_path / "pkg"
    for rel, text in files.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    return root


@pytest.mark.parametrize(
    "files",
    [
        # a lazy import back (how the pipeline and the synthesis met)
        {
            "__init__.py": "",
            "a.py": "from .b import f\n",
            "b.py": "def f():\n    from .a import g\n",
        },
        # ``from . import x`` of a submodule, through a subpackage
        {
            "__init__.py": "",
            "x.py": "from .sub import y\n",
            "sub/__init__.py": "",
            "sub/y.py": "from .. import x\n",
        },
    ],
)
def test_a_cycle_is_found(tmp_path, files):
    assert cycles(_package(tmp_path, files))


def test_a_private_import_is_found_outside_the_runtime_only(tmp_path):
    root = _package(
        tmp_path,
        {
            "__init__.py": "",
            "a.py": "from .runtime.core import _hidden\n",
            "runtime/__init__.py": "",
            "runtime/core.py": "def _hidden(): ...\n",
            "runtime/legs.py": "from .core import _hidden\n",
        },
    )
    assert private_imports(root) == ["pkg.a: from pkg.runtime.core import _hidden"]
