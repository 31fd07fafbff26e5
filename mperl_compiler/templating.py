"""The jinja2 environment over ``templates/`` (package data, or the checkout's folder)."""

from __future__ import annotations

from functools import cache
from importlib import resources
from pathlib import Path

from .escape import py_string_body


def template_dir() -> Path:
    try:
        path = Path(str(resources.files("mperl_compiler.templates")))
        if (path / "controller.py.j2").exists():
            return path
    except (ModuleNotFoundError, TypeError):
        pass
    return Path(__file__).resolve().parent.parent / "templates"


@cache
def environment():
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(template_dir())),
        keep_trailing_newline=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=False,
        lstrip_blocks=False,
    )
    # `{{ text|pydoc }}`: the user's text inside a docstring, which it can neither end nor
    # break with an escape (see ``escape``).
    env.filters["pydoc"] = py_string_body
    return env


def render(name: str, **context) -> str:
    return environment().get_template(name).render(**context)
