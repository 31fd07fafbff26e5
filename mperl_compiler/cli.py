"""``mperlc``: the command line (CONTRACT §3).

    mperlc FILE -o DIR          compile into DIR (controller, meshes, firmware, report)
    mperlc check FILE           parse and analyse only; print the summary
    mperlc import URDF -o FILE  a URDF's chain as .mperl source (``importers/urdf.py``)

Exit status: 0 success, 1 an error in the source (or the output folder cannot be written),
2 a usage error, 3 an internal error of the compiler (a bug: please report it).  No Python
traceback reaches the user; set ``MPERLC_TRACEBACK=1`` to see one for an internal error.

The heavy stages (``pipeline``: sympy, scipy, meshes) are imported only when needed, so
``mperlc check`` and ``--help`` start fast.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import os
import sys
import tempfile
import traceback
import warnings
from collections.abc import Sequence
from pathlib import Path

from .diagnostics import CompileError, SourceError, SourceErrors, render
from .frontend.escape import terminal
from .output import (  # MARKER, write_atomically: the CLI's, as tests and scripts call them
    MARKER,
    PROG,
    OutputError,
    Terminated,
    UsageError,
    check_output,
    umask,
    write_atomically,
)
from .resources import VERSION

__all__ = ["MARKER", "main", "run", "write_atomically"]
MAX_ERRORS = 30  # beyond this many errors in one run, only their count is printed

USAGE = """\
mperlc FILE -o DIR [--scale S] [--allow-underactuated]
       mperlc check FILE [--scale S] [--allow-underactuated]
       mperlc import robot.urdf -o robot.mperl [--tip LINK]"""

DESCRIPTION = """\
Compile a kinematic description of a robot arm (a .mperl file) into a Python controller,
printable STL parts, firmware headers and an analysis report.

  mperlc robot.mperl -o build/   compile into build/ (replaced as a whole, atomically)
  mperlc check robot.mperl       parse and analyse only; print the summary
  mperlc import robot.urdf -o robot.mperl [--tip LINK]
                                 a URDF's chain from its root link to LINK as a .mperl source

exit status: 0 ok, 1 error in the source or output folder, 2 usage error, 3 internal error"""


def version() -> str:
    """The compiler's version."""
    return VERSION


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse would print and exit; we decide the exit
        raise UsageError(message)


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    from .frontend.limits import scale_problem  # the range Settings(scale=...) has too

    problem = scale_problem(value)
    if problem is not None:
        raise argparse.ArgumentTypeError(problem)
    return value


def make_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog=PROG,
        usage=USAGE,
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "args", nargs="*", metavar="FILE", help="the .mperl file (after 'check' to only check it)"
    )
    parser.add_argument(
        "-o",
        "--output",
        metavar="DIR",
        help="the folder to compile into (created, or replaced as a whole)",
    )
    parser.add_argument(
        "--scale",
        type=_positive,
        metavar="S",
        help="scale factor of the printed parts (overrides Settings(scale=...))",
    )
    parser.add_argument(
        "--allow-underactuated",
        action="store_true",
        help="compile a mechanism with fewer actuators than freedoms",
    )
    parser.add_argument(
        "--tip",
        metavar="LINK",
        help="import: the URDF link that is the end effector (default: the only leaf)",
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {version()}")
    return parser


def _pipeline():
    """The analysis and backends: imported late, they pull in numpy, sympy and more."""
    from . import pipeline

    return pipeline


# ---------------------------------------------------------------- reporting
def report(error: CompileError, source: str, filename: str) -> None:
    """Print compiler errors as ``file:line:col: error: message`` with the line and a caret."""
    errors = error.errors if isinstance(error, SourceErrors) else [error]
    shown = 0
    for item in errors:
        if not isinstance(item, SourceError):
            print(f"{PROG}: error: {terminal(str(item))}", file=sys.stderr)
            continue
        if shown == MAX_ERRORS:
            print(f"{PROG}: ... and {len(errors) - shown} more errors", file=sys.stderr)
            break
        print(render(item, source, filename), file=sys.stderr)
        shown += 1


def _warnings(analysis, source: str, filename: str) -> None:
    warnings = list(analysis.warnings)
    for warning in warnings[:MAX_ERRORS]:
        print(render(warning, source, filename), file=sys.stderr)
    if len(warnings) > MAX_ERRORS:
        print(f"{PROG}: ... and {len(warnings) - MAX_ERRORS} more warnings", file=sys.stderr)


# ---------------------------------------------------------------- main
def run(argv: list[str]) -> int:
    """The command itself; errors propagate as exceptions for :func:`main` to print."""
    parser = make_parser()
    if not argv:
        parser.print_usage(sys.stderr)
        print(
            f"{PROG}: error: give a file: {PROG} FILE -o DIR, or {PROG} check FILE", file=sys.stderr
        )
        return 2
    args = parser.parse_args(argv)
    if args.args and args.args[0] == "import":
        return import_command(args)
    checking, filename = _command(args)
    path = Path(filename)
    if not path.is_file():
        raise UsageError(
            f"cannot read '{filename}': " + ("it is a folder" if path.is_dir() else "no such file")
        )
    if not checking:
        check_output(Path(args.output), path)
    text = _read(path, filename)
    if text is None:
        return 1
    try:
        with _collector_paused(checking):
            messages = _compile(args, path, filename, text, checking)
    except CompileError as error:
        report(error, text, filename)
        return 1
    if checking:
        return 0
    _print_messages(messages, text, filename)
    print(f"{PROG}: wrote {terminal(args.output)}", file=sys.stderr)
    return 0


@contextlib.contextmanager
def _collector_paused(pause: bool):
    """No cyclic garbage collection while ``check`` runs (``pause``): its heap only grows
    (the AST, the graph, the model live to the end) and holds few cycles, so each
    collection rescanned live objects for nothing: 16 passes, 0.09 s of a 1,000-joint
    chain's 2 s, for 3 MB less.  The build (meshes, sympy) keeps the collector."""
    enabled = gc.isenabled()
    if pause:
        gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _command(args: argparse.Namespace) -> tuple[bool, str]:
    """``(checking, the source's file name)``; UsageError for a wrong command line."""
    if args.tip is not None:
        raise UsageError(
            "--tip is for 'import': mperlc import robot.urdf -o robot.mperl --tip LINK"
        )
    if bool(args.args) and args.args[0] == "check" and len(args.args) == 2:
        if args.output is not None:
            raise UsageError("'check' writes nothing; drop -o or leave out 'check'")
        return True, args.args[1]
    if len(args.args) == 1 and args.args[0] != "check":
        if args.output is None:
            raise UsageError(f"say where to put the outputs: {PROG} {args.args[0]} -o DIR")
        return False, args.args[0]
    if args.args == ["check"]:
        raise UsageError(f"give the file to check: {PROG} check FILE")
    files = args.args[1:] if args.args[0] == "check" else args.args
    raise UsageError(f"expected one file, got {len(files)}: {' '.join(files)}")


def _read(path: Path, filename: str) -> str | None:
    """The source's text; None (the error printed) where it cannot be read."""
    from .frontend import read_source
    from .frontend.limits import MAX_SOURCE_BYTES

    try:
        return read_source(path)
    except SourceError as error:  # not UTF-8, or too long: show the line as best we can
        with open(path, "rb") as file:  # no more of it than the limit
            head = file.read(MAX_SOURCE_BYTES)
        report(error, head.decode("utf-8", "replace"), filename)
    except OSError as error:
        print(
            f"{PROG}: error: cannot read '{terminal(filename)}': {error.strerror}", file=sys.stderr
        )
    return None


def _compile(args, path: Path, filename: str, text: str, checking: bool):
    """``check`` (printing the summary and the actions) or the build (its messages)."""
    from .api import build_options
    from .frontend import load

    program = load(filename, text)
    options = build_options(program, path, args.scale, args.allow_underactuated)
    pipeline = _pipeline()
    if checking:
        analysis = pipeline.analyse(program, options)
        pipeline.preflight(analysis, options)  # what the backends would refuse
        actions = pipeline.run_actions(analysis)  # Move/Actuate/...: errors count here too
        _warnings(analysis, text, filename)
        print(pipeline.summary_text(analysis))
        for line in actions:
            print(line)
        return ()
    return write_atomically(
        Path(args.output), lambda folder: pipeline.build(program, options, folder)
    )


def _print_messages(messages, text: str, filename: str) -> None:
    """The build's warnings (at most ``MAX_ERRORS``) and its actions' output."""
    shown = 0
    for message in messages or ():
        if isinstance(message, SourceError):  # a warning, with its place in the source
            shown += 1
            if shown <= MAX_ERRORS:
                print(render(message, text, filename), file=sys.stderr)
        else:
            print(message)
    if shown > MAX_ERRORS:
        print(f"{PROG}: ... and {shown - MAX_ERRORS} more warnings", file=sys.stderr)


def import_command(args: argparse.Namespace) -> int:
    """``mperlc import robot.urdf -o robot.mperl [--tip LINK]``: the source written
    atomically (a temporary file renamed into place), nothing written on an error."""
    if len(args.args) != 2:
        raise UsageError(f"give one URDF file: {PROG} import robot.urdf -o robot.mperl")
    if args.output is None:
        raise UsageError(f"say where to write the source: {PROG} import {args.args[1]} -o FILE")
    if args.scale is not None or args.allow_underactuated:
        raise UsageError("'import' takes only -o and --tip")
    from .importers.urdf import import_urdf

    filename, out = args.args[1], Path(args.output)
    path = Path(filename)
    if not path.is_file():
        raise UsageError(
            f"cannot read '{filename}': " + ("it is a folder" if path.is_dir() else "no such file")
        )
    if out.is_dir():
        raise UsageError(f"'{args.output}' is a folder: give the .mperl file to write")
    try:
        text = path.read_bytes().decode("utf-8", "replace")
    except OSError as error:
        print(f"{PROG}: error: cannot read '{filename}': {error.strerror}", file=sys.stderr)
        return 1
    try:
        imported = import_urdf(text, filename, args.tip)
    except CompileError as error:
        report(error, text, filename)
        return 1
    temp = None
    try:
        fd, temp = tempfile.mkstemp(prefix=f".{out.name}.", dir=out.parent)
        with os.fdopen(fd, "w", encoding="utf-8") as stream:
            stream.write(imported.source)
        os.chmod(temp, 0o666 & ~umask())
        os.replace(temp, out)
    except OSError as error:
        if temp is not None and os.path.exists(temp):
            os.unlink(temp)
        print(f"{PROG}: error: cannot write '{out}': {error.strerror or error}", file=sys.stderr)
        return 1
    joints = len(imported.parameters)
    plural = "" if joints == 1 else "s"
    print(
        f"{PROG}: wrote {out} ({joints} joint{plural}, '{imported.root}' to '{imported.tip}')",
        file=sys.stderr,
    )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``mperlc``; returns the exit status."""
    # The analysis works on many small matrices: one BLAS thread is fastest (set before
    # numpy is first imported, lazily, by the pipeline).
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    argv = list(sys.argv[1:] if argv is None else argv)
    # The front end and the analysis make many small objects and few cycles: at the default
    # thresholds the collector ran full passes over the whole heap (the AST, the graph, the
    # model) and took a tenth of a 1,000-joint chain's check.  Fewer collections while we
    # run; restored after, for a caller that runs ``main`` in its own process (the tests).
    thresholds = gc.get_threshold()
    gc.set_threshold(100_000, 50, 50)
    try:
        with warnings.catch_warnings():
            # The last line of defence: the front end keeps every number in its range so that
            # numpy has nothing to warn of (tests/test_limits.py runs the analysis with its
            # warnings as errors); should one still arise, it is no message for a user.
            warnings.simplefilter("ignore", RuntimeWarning)
            return run(argv)
    except UsageError as error:
        print(f"usage: {USAGE}", file=sys.stderr)
        print(f"{PROG}: error: {terminal(str(error))}", file=sys.stderr)
        return 2
    except OutputError as error:
        print(f"{PROG}: error: {terminal(str(error))}", file=sys.stderr)
        return 1
    except SystemExit as exit_:  # --help and --version
        return exit_.code if isinstance(exit_.code, int) else 0
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except Terminated:
        print(f"{PROG}: terminated", file=sys.stderr)
        return 143
    except BrokenPipeError:  # `mperlc check x | head`: the reader left; not our error
        sys.stderr.close()
        return 0
    except Exception as error:  # noqa: BLE001 - the last line of defence: never a traceback
        if os.environ.get("MPERLC_TRACEBACK"):
            traceback.print_exc()
        detail = " ".join(f"{type(error).__name__}: {error}".split())
        print(
            f"{PROG}: internal error: {detail} (this is a bug in mperlc; please report it"
            " with the input file)",
            file=sys.stderr,
        )
        return 3
    finally:
        gc.set_threshold(*thresholds)


if __name__ == "__main__":
    sys.exit(main())
