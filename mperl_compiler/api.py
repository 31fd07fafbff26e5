"""The Python API of the two commands: :func:`check` and :func:`compile` (CONTRACT §5).

For CI scripts and notebooks: the same stages as ``mperlc check FILE`` and
``mperlc FILE -o DIR``, with the outcome as a value instead of printed text and an exit code.
A source error raises :class:`CompileFailed`, whose text is exactly what ``mperlc`` prints
(``file:line:col: error: message``, the line and a caret).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from .diagnostics import CompileError, SourceError, SourceErrors, render

__all__ = ["BuildResult", "CheckResult", "CompileFailed", "check", "compile"]

#: The name messages give to a source passed as text.
TEXT_NAME = "robot.mperl"


class CompileFailed(Exception):
    """The source has errors (or the output folder cannot be written).

    ``diagnostics`` holds one rendered message per error, as ``mperlc`` prints them.
    """

    def __init__(self, diagnostics: list[str]):
        super().__init__("\n".join(diagnostics))
        self.diagnostics = tuple(diagnostics)


@dataclass(frozen=True)
class CheckResult:
    """What ``mperlc check`` prints: the summary, the warnings and the actions' results."""

    summary: str
    warnings: tuple[str, ...]
    actions: tuple[str, ...]


@dataclass(frozen=True)
class BuildResult:
    """A finished build: the folder, the controller's module name, and what was reported."""

    out_dir: Path
    module: str
    messages: tuple[str, ...]
    warnings: tuple[str, ...]


@dataclass(frozen=True)
class _Source:
    filename: str  # as messages name it
    text: str
    path: Path | None  # the file, when the source came from one


def _source(path_or_text: str | os.PathLike, name: str | None) -> _Source:
    from .frontend import read_source

    if isinstance(path_or_text, os.PathLike) or (
        isinstance(path_or_text, str) and "\n" not in path_or_text and Path(path_or_text).is_file()
    ):
        path = Path(path_or_text)
        try:
            return _Source(name or str(path), read_source(path), path)
        except SourceError as error:
            text = path.read_bytes().decode("utf-8", "replace")
            raise CompileFailed([render(error, text, name or str(path))]) from None
        except OSError as error:
            raise CompileFailed([f"cannot read '{path}': {error.strerror}"]) from None
    if not isinstance(path_or_text, str):
        raise TypeError(f"expected a path or the source text, not {type(path_or_text).__name__}")
    return _Source(name or TEXT_NAME, path_or_text, None)


def _failed(error: CompileError, source: _Source) -> CompileFailed:
    errors = error.errors if isinstance(error, SourceErrors) else [error]
    return CompileFailed(
        [
            render(e, source.text, source.filename) if isinstance(e, SourceError) else str(e)
            for e in errors
        ]
    )


def build_options(
    program, source: Path, scale: float | None, allow_underactuated: bool
) -> dict[str, object]:
    """The pipeline's options: the source's ``Settings``, where it lives, and the overrides
    of the command line (which win over ``Settings``)."""
    options: dict[str, object] = dict(program.options)
    options["source"] = str(source)
    options["source_dir"] = str(Path(os.path.abspath(source)).parent)
    if scale is not None:
        options["scale"] = scale
    if allow_underactuated:
        options["allow_underactuated"] = True
    return options


def _options(source: _Source, program, scale: float | None, allow_underactuated: bool) -> dict:
    where = source.path if source.path is not None else Path(source.filename)
    return build_options(program, where, scale, allow_underactuated)


def check(
    path_or_text: str | os.PathLike,
    *,
    name: str | None = None,
    scale: float | None = None,
    allow_underactuated: bool = False,
) -> CheckResult:
    """Parse and analyse a robot, as ``mperlc check`` does; nothing is written.

    ``path_or_text`` is a path (a :class:`~pathlib.Path`, or a string naming an existing file)
    or the source text itself; ``name`` is the file name messages use for text (default
    ``robot.mperl``).  Raises :class:`CompileFailed` for an error in the source.
    """
    from . import pipeline
    from .frontend import load

    source = _source(path_or_text, name)
    try:
        program = load(source.filename, source.text)
        analysis = pipeline.analyse(program, _options(source, program, scale, allow_underactuated))
        actions = pipeline.run_actions(analysis)
    except CompileError as error:
        raise _failed(error, source) from None
    warnings = tuple(render(w, source.text, source.filename) for w in analysis.warnings)
    return CheckResult(pipeline.summary_text(analysis), warnings, tuple(actions))


def compile(  # noqa: A001 - the contract's name for the command
    path_or_text: str | os.PathLike,
    out_dir: str | os.PathLike,
    *,
    name: str | None = None,
    scale: float | None = None,
    allow_underactuated: bool = False,
) -> BuildResult:
    """Compile a robot into ``out_dir`` as ``mperlc FILE -o DIR`` does (atomically replaced).

    Arguments as for :func:`check`.  Raises :class:`CompileFailed` for an error in the source
    or an output folder that cannot be written; a previous build in ``out_dir`` is then left
    as it was.
    """
    from . import pipeline
    from .frontend import load, module_name
    from .output import OutputError, UsageError, check_output, write_atomically

    source = _source(path_or_text, name)
    out = Path(out_dir)
    try:
        check_output(out, source.path if source.path is not None else Path(source.filename))
        program = load(source.filename, source.text)
        options = _options(source, program, scale, allow_underactuated)
        messages = write_atomically(out, lambda folder: pipeline.build(program, options, folder))
    except CompileError as error:
        raise _failed(error, source) from None
    except (OutputError, UsageError) as error:
        raise CompileFailed([str(error)]) from None
    shown = [
        render(m, source.text, source.filename) if isinstance(m, SourceError) else str(m)
        for m in messages or ()
    ]
    warnings = tuple(s for s, m in zip(shown, messages or ()) if isinstance(m, SourceError))
    plain = tuple(s for s, m in zip(shown, messages or ()) if not isinstance(m, SourceError))
    return BuildResult(out, module_name(source.filename), plain, warnings)
