"""Files the compiler ships beside its code (the grammar, the templates) and its version.

The grammar and templates live in the repository's top-level ``grammar/`` and ``templates/``
folders and are installed as the package data ``mperl_compiler.grammar`` and
``mperl_compiler.templates``.  They are always taken from the same tree as the running code:
from a checkout (where ``pyproject.toml`` sits beside the package) its own folders, so an edit
to a template is what the checkout's tests see; from an install, the installed package data.
"""

from __future__ import annotations

from functools import cache
from importlib import resources
from pathlib import Path

__all__ = ["VERSION", "data_folder", "data_text"]

#: The compiler's version: the one place it is written (``pyproject.toml`` reads it from here).
VERSION = "0.1.0"

_PACKAGE = Path(__file__).resolve().parent


@cache
def data_folder(name: str) -> Path:
    """The folder ``name`` (``"grammar"`` or ``"templates"``) of the running code's tree."""
    checkout = _PACKAGE.parent
    if (checkout / "pyproject.toml").is_file() and (checkout / name).is_dir():
        return checkout / name
    return Path(str(resources.files(f"mperl_compiler.{name}")))


def data_text(folder: str, name: str) -> str:
    """The text of the shipped file ``folder/name``."""
    return (data_folder(folder) / name).read_text("utf-8")
