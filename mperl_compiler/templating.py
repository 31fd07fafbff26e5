"""The jinja2 environment over ``templates/`` (see :mod:`.resources` for where it is)."""

from __future__ import annotations

from functools import cache

from .frontend.escape import py_string_body
from .resources import data_folder


@cache
def environment():
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(data_folder("templates"))),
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
