"""Atomic outputs: write under a temporary name in the target's folder, rename when complete.

A stage killed mid-write leaves at most a ``.tmp-*`` file behind, never a half-written output
under the real name that DVC or the next stage would accept.

Test hook: when the environment variable ``PCRL_TEST_KILL_BEFORE_RENAME`` names an output file,
the process SIGKILLs itself at the most delicate moment of writing that output: its temporary file
is complete but not yet renamed (:func:`die_if_asked`). The fault tests use it to kill a stage at a
moment the writer chooses, not after a guessed sleep. Never set it outside tests.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import Any

from pcrl.errors import DataError, first_line

KILL_BEFORE_RENAME = "PCRL_TEST_KILL_BEFORE_RENAME"
"""Test hook: the environment variable naming the output at whose rename the process kills itself."""


def no_link_on_the_way(target: str | Path) -> None:
    """Raises DataError naming the link when a folder on the way to ``target`` inside the workspace
    (the working directory DVC runs the stage in) is a symbolic link: the output would land
    outside the workspace, where DVC neither sees nor caches it."""
    target = Path(target)
    cwd = Path.cwd()
    inside = target.relative_to(cwd) if target.is_absolute() and target.is_relative_to(cwd) else target
    if inside.is_absolute():
        return  # an output outside the workspace: where it lies is the caller's choice
    here = cwd
    for part in inside.parts[:-1]:
        here = here / part
        if here.is_symlink():
            raise DataError(f"{here.relative_to(cwd)}: a symbolic link; outputs are written inside the workspace")


def die_if_asked(*targets: str | Path) -> None:
    """Test hook: SIGKILLs this process if ``$PCRL_TEST_KILL_BEFORE_RENAME`` names one of ``targets``.

    Writers call it once the temporary files of ``targets`` are complete and before any is renamed:
    a test sets the variable to make the process die exactly there (SIGKILL, so no ``finally``
    cleanup runs, as with the OOM killer or a power cut). Unset, it does nothing.
    """
    aimed = os.environ.get(KILL_BEFORE_RENAME)
    if aimed and any(Path(aimed).resolve() == Path(t).resolve() for t in targets):
        os.kill(os.getpid(), signal.SIGKILL)


@contextmanager
def atomic_path(target: str | Path) -> Iterator[Path]:
    """Yields a temporary path next to ``target``; renames it onto ``target`` on success.

    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "a.txt"
    >>> with atomic_path(out) as tmp:
    ...     _ = tmp.write_text("done")
    >>> out.read_text()
    'done'
    """
    target = Path(target)
    no_link_on_the_way(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    for stale in target.parent.glob(f".tmp-{target.name}.*"):  # left by a killed earlier run
        stale.unlink(missing_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".tmp-{target.name}.", dir=target.parent)
    os.close(fd)
    tmp = Path(name)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; outputs get the usual permissions
    try:
        yield tmp
        die_if_asked(target)
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)


@contextmanager
def atomic_dir(target: str | Path) -> Iterator[Path]:
    """Yields a staging folder next to ``target``; on success it replaces ``target`` whole."""
    target = Path(target)
    no_link_on_the_way(target / "x")  # the folder itself may not be a link either
    target.parent.mkdir(parents=True, exist_ok=True)
    for stale in target.parent.glob(f".tmp-{target.name}.*"):
        shutil.rmtree(stale, ignore_errors=True)
    staging = Path(tempfile.mkdtemp(prefix=f".tmp-{target.name}.", dir=target.parent))
    os.chmod(staging, 0o777 & ~_umask())  # mkdtemp makes 0700
    try:
        yield staging
        die_if_asked(target)
        shutil.rmtree(target, ignore_errors=True)
        staging.rename(target)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask


@contextmanager
def atomic_paths(*targets: str | Path, folders: Sequence[str | Path] = ()) -> Iterator[list[Path]]:
    """Several outputs that appear together: a temporary path for each file of ``targets``, then a
    staging folder for each of ``folders``; all are renamed only once every one is written, and
    none if the writing fails (a full disk, a read-only folder) or the process is killed first."""
    with ExitStack() as stack:
        staged = [stack.enter_context(atomic_path(t)) for t in targets]
        yield staged + [stack.enter_context(atomic_dir(f)) for f in folders]
        die_if_asked(*targets, *folders)  # all written, none renamed yet: the moment a kill must leave no output


def torch_save(obj: Any, path: str | Path) -> None:
    """``torch.save``, with a failed write (a full disk, the file-size limit: torch raises a
    RuntimeError from its C++ stream) raised as the OSError it is, naming ``path``."""
    import torch

    try:
        torch.save(obj, path)
    except RuntimeError as err:
        raise OSError(errno.EIO, f"the write failed ({first_line(err)})", str(path)) from None


def write_json(target: str | Path, data: Any, sort_keys: bool = True) -> None:
    """Writes ``data`` as indented JSON, keys sorted unless ``sort_keys=False`` keeps their order
    (either way, stable bytes for stable inputs)."""
    with atomic_path(target) as tmp:
        tmp.write_text(json.dumps(data, indent=2, sort_keys=sort_keys) + "\n")


def write_text(target: str | Path, text: str) -> None:
    with atomic_path(target) as tmp:
        tmp.write_text(text)


def write_tsv(target: str | Path, rows: list[dict[str, Any]]) -> None:
    """Writes rows (dicts with the same keys) as a tab-separated table with a header."""
    if not rows:
        raise ValueError(f"{target}: no rows to write")
    keys = list(rows[0])
    lines = ["\t".join(keys)] + ["\t".join(_cell(r[k]) for k in keys) for r in rows]
    write_text(target, "\n".join(lines) + "\n")


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)
