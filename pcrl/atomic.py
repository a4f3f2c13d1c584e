"""Atomic outputs: write under a temporary name in the target's folder, rename when complete.

A stage killed mid-write leaves at most a ``.tmp-*`` file behind, never a half-written output
under the real name that DVC or the next stage would accept.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import Any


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
    target.parent.mkdir(parents=True, exist_ok=True)
    for stale in target.parent.glob(f".tmp-{target.name}.*"):  # left by a killed earlier run
        stale.unlink(missing_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".tmp-{target.name}.", dir=target.parent)
    os.close(fd)
    tmp = Path(name)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; outputs get the usual permissions
    try:
        yield tmp
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)


@contextmanager
def atomic_dir(target: str | Path) -> Iterator[Path]:
    """Yields a staging folder next to ``target``; on success it replaces ``target`` whole."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    for stale in target.parent.glob(f".tmp-{target.name}.*"):
        shutil.rmtree(stale, ignore_errors=True)
    staging = Path(tempfile.mkdtemp(prefix=f".tmp-{target.name}.", dir=target.parent))
    try:
        yield staging
        shutil.rmtree(target, ignore_errors=True)
        staging.rename(target)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


@contextmanager
def atomic_paths(*targets: str | Path) -> Iterator[list[Path]]:
    """Several outputs that appear together: all are renamed only once every one is written."""
    with ExitStack() as stack:
        yield [stack.enter_context(atomic_path(t)) for t in targets]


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
