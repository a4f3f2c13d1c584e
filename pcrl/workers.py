"""Worker processes on this machine, for the stages that share work out (collection, PPO runs).

A pool's workers are spawned (a clean interpreter: pcrl pins its kernels before numpy or torch
load), ignore Ctrl-C (the terminal sends it to the stage and its workers alike; the stage stops
them itself), are killed by the OS when the stage dies, and are stopped at once when the stage
leaves early. A worker that dies is an error of the stage (``BrokenProcessPool``), not a hang.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from typing import Any

from tqdm.auto import tqdm

from pcrl.errors import PipelineError


@contextmanager
def worker_pool(
    workers: int, initializer: Callable[..., None] | None = None, initargs: tuple[Any, ...] = ()
) -> Iterator[ProcessPoolExecutor]:
    """A pool of ``workers`` spawned processes, each running ``initializer(*initargs)`` first.

    Leaving the block normally waits for the workers to finish; leaving it on an error (or a
    generator closed early) kills them first: the stage wants none of their remaining results. A
    worker that died (killed, out of memory) is a one-line :class:`PipelineError`.
    """
    pool = ProcessPoolExecutor(
        max_workers=workers,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=_start_worker,
        initargs=(os.getpid(), initializer, initargs),
    )
    finished = False
    try:
        yield pool
        finished = True
    except BrokenProcessPool:
        raise PipelineError("a worker process died (killed, or out of memory?): nothing was written") from None
    finally:
        if not finished:
            for process in list((pool._processes or {}).values()):
                process.kill()
        pool.shutdown(wait=True, cancel_futures=True)


def _start_worker(parent: int, initializer: Callable[..., None] | None, initargs: tuple[Any, ...]) -> None:
    """Linux: the worker gets SIGKILL when the stage process dies (e.g. killed), instead of running
    on. It ignores Ctrl-C, and SIGTERM ends it silently (a stage's own handler would print the
    stage's line). Its progress bars lock with a thread lock: tqdm's default, a process-shared
    semaphore, would outlive a killed worker (and Python warn of it)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    tqdm.set_lock(threading.RLock())
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:  # the stage died while this worker was still starting
        os._exit(1)
    if initializer is not None:
        initializer(*initargs)
