"""How the reporting commands end: with their ``main``'s exit code, and quietly when the reader of
their output closes the pipe first (``python -m pcrl.reporting.provenance | head``): the rest of
the output is dropped and the exit code is 141 (128 + SIGPIPE, as for any shell tool ``head``
stops), with no traceback."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from typing import NoReturn


def run(main: Callable[[], int | None]) -> NoReturn:
    """Exits with ``main()``'s code (0 for None), or 141 if its output's pipe was closed."""
    try:
        try:
            code = main()
        finally:
            sys.stdout.flush()
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # the interpreter's last flush too
        code = 141
    raise SystemExit(code)
