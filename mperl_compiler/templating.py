"""The jinja2 environment over ``templates/`` (see :mod:`.resources` for where it is)."""

from __future__ import annotations

from functools import cache

from .resources import data_folder


@cache
def environment():
    import jinja2

    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(data_folder("templates"))),
        keep_trailing_newline=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=False,
        lstrip_blocks=False,
    )


def render(name: str, **context) -> str:
    return environment().get_template(name).render(**context)
