"""What the front end's tests share: the examples' sources and a capture of the command
line's output."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = {p.name: p.read_text("utf-8") for p in sorted((ROOT / "examples").glob("*.mperl"))}


class captured:  # noqa: N801 - used as a function: `with captured() as output`
    """Capture stdout and stderr together (hypothesis and capsys do not mix)."""

    def __enter__(self) -> io.StringIO:
        self.buffer = io.StringIO()
        self.stack = contextlib.ExitStack()
        self.stack.enter_context(contextlib.redirect_stdout(self.buffer))
        self.stack.enter_context(contextlib.redirect_stderr(self.buffer))
        return self.buffer

    def __exit__(self, *exc) -> bool:
        self.stack.close()
        return False
