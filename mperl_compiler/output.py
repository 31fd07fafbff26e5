"""The output folder of a build: checked before any work, written atomically (a fresh folder
swapped into place), stale folders of killed builds swept away.  Used by ``mperlc`` and the
Python API alike."""

from __future__ import annotations

import glob
import os
import shutil
import signal
import tempfile
import threading
import time
from pathlib import Path

from .resources import VERSION

PROG = "mperlc"
# Written into every build folder, so a later build knows it may replace the folder.
MARKER = ".mperlc-build"


class UsageError(Exception):
    """A wrong command line: exit status 2."""


class OutputError(Exception):
    """The output folder cannot be written: exit status 1."""


def check_output(out: Path, source: Path) -> None:
    """Refuse an output folder that cannot or must not be replaced, before any work."""
    if out.exists() and not out.is_dir():
        raise OutputError(f"the output '{out}' exists and is not a folder")
    target = Path(os.path.abspath(out))
    cwd = Path(os.path.abspath(os.getcwd()))
    if target == cwd or target in cwd.parents:
        raise UsageError(
            f"refusing to replace '{out}': it contains the current folder;"
            " choose a folder of its own, such as build/"
        )
    if target in Path(os.path.abspath(source)).parents:
        raise UsageError(f"refusing to replace '{out}': it contains the source file")
    if out.is_dir() and not (out / MARKER).exists():
        try:
            empty = not any(out.iterdir())
        except OSError as error:
            raise OutputError(f"cannot read the output folder '{out}': {error.strerror}") from None
        if not empty:
            raise UsageError(
                f"refusing to replace '{out}': it is not empty and was not made by"
                " mperlc; remove it or choose another folder"
            )


def umask() -> int:
    """The process's file-creation mask (read without changing it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


class Terminated(BaseException):
    """SIGTERM arrived during a build: unwound like Ctrl-C, so the temporary folder goes."""


def _on_sigterm(signum, frame) -> None:
    raise Terminated


def _sweep_stale(parent: Path, name: str) -> None:
    """Remove ``.<name>.new-<pid>-*`` folders of builds whose process is gone (killed hard,
    or a crash); one without a pid (older mperlc) once it is an hour old."""
    for path in parent.glob(f".{glob.escape(name)}.new-*"):
        pid = path.name[len(name) + 6 :].split("-")[0]
        try:
            if pid.isdigit():
                try:
                    os.kill(int(pid), 0)
                    continue  # still running: another build's folder
                except ProcessLookupError:
                    pass
                except PermissionError:
                    continue
            elif time.time() - path.lstat().st_mtime < 3600:
                continue
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path, ignore_errors=True)
        except OSError:
            pass


def _fresh_folder(out: Path, target: Path) -> Path:
    """A new empty folder next to ``target`` (the absolute ``out``), its parents made, stale
    folders of killed builds swept; ``OutputError`` where it cannot be made."""
    parent = target.parent
    existing = next(p for p in parent.parents if p.exists()) if not parent.exists() else parent
    if not existing.is_dir():
        raise OutputError(f"cannot write to '{out}': '{existing}' is a file, not a folder")
    try:
        parent.mkdir(parents=True, exist_ok=True)
        _sweep_stale(parent, target.name)
        fresh = Path(tempfile.mkdtemp(prefix=f".{target.name}.new-{os.getpid()}-", dir=parent))
        fresh.chmod(0o777 & ~umask())  # mkdtemp makes it private; a build folder is not
    except OSError as error:
        raise OutputError(f"cannot write to '{out}': {error.strerror or error}") from None
    return fresh


def _swap_in(fresh: Path, target: Path) -> None:
    """Rename the complete folder ``fresh`` to ``target``: the old one renamed away first
    (and back where the swap fails), deleted last."""
    if not (target.is_symlink() or target.exists()):
        os.replace(fresh, target)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
    os.replace(target, old)  # onto the empty placeholder folder
    try:
        os.replace(fresh, target)
    except OSError:
        os.replace(old, target)
        raise
    if old.is_symlink():
        old.unlink()
    else:
        shutil.rmtree(old, ignore_errors=True)


def write_atomically(out: Path, write) -> object:
    """Build into a fresh folder next to ``out``, then swap it into place.

    A failed build leaves the previous ``out`` untouched and no half-written folder: the new
    folder is made on the same filesystem, renamed in only when complete, and the old one is
    renamed away first and deleted last.
    """
    target = Path(os.path.abspath(out))
    fresh = _fresh_folder(out, target)
    # SIGTERM (a killed job, a closed terminal's kill) unwinds like Ctrl-C: the folder goes.
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if main_thread else None
    try:
        result = write(fresh)
        (fresh / MARKER).write_text(f"built by {PROG} {VERSION}\n", encoding="utf-8")
        _swap_in(fresh, target)
    except OSError as error:
        shutil.rmtree(fresh, ignore_errors=True)
        name = error.filename or out
        raise OutputError(f"cannot write to '{name}': {error.strerror or error}") from None
    except BaseException:
        shutil.rmtree(fresh, ignore_errors=True)
        raise
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)
    return result
