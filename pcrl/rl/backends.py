"""Where PPO runs execute (``ppo.backend``): worker processes on this machine, or Ray tasks.

Both take :class:`pcrl.rl.ppo.RunSpec` and give back :class:`pcrl.rl.ppo.RunResult` (curves,
diagnostics and the policies as bytes), in the order the runs finish; what the stage writes does
not depend on where a run went.

- ``local``: ``workers`` processes (spawned, one torch thread each; in this process when 1). A
  worker gets SIGKILL when the stage dies, instead of running on.
- ``ray``: one task per run, reserving ``ray_cpus`` CPUs, on the cluster ``RAY_ADDRESS`` names
  (``host:port``, ``ray://host:port`` or ``auto``), or on a Ray the stage starts on this machine
  with ``workers × ray_cpus`` CPUs when it is unset. A task gets the run's input files as bytes
  (the CPC checkpoint, the walker) and, on a cluster, this package's code (Ray's ``py_modules``),
  so a node needs the dependencies, not the checkout. Ray runs a task again when its worker dies; a run is
  deterministic, so the retry gives the same bytes.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import socket
import tempfile
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, wait
from pathlib import Path
from typing import Any

from pcrl import kernels
from pcrl.errors import ConfigError, PipelineError, TrainingError, first_line
from pcrl.rl.ppo import RunResult, RunSpec, train_run
from pcrl.workers import worker_pool

RAY_ADDRESS = "RAY_ADDRESS"
"""The environment variable naming the Ray cluster (Ray's own convention)."""
CONNECT_TIMEOUT = 5.0
"""Seconds to wait for the cluster's address to answer before giving up."""


def run_all(specs: Sequence[RunSpec], backend: str, workers: int, ray_cpus: int = 1) -> Iterator[RunResult]:
    """Runs every spec on ``backend``; yields each result as its run finishes."""
    if backend == "ray":
        return ray_runs(specs, workers, ray_cpus)
    return local_runs(specs, workers)


# local ------------------------------------------------------------------------------------------
def local_runs(specs: Sequence[RunSpec], workers: int) -> Iterator[RunResult]:
    if workers <= 1 or len(specs) <= 1:
        for spec in specs:
            yield train_run(spec)
        return
    with worker_pool(min(workers, len(specs))) as pool:
        pending = {pool.submit(train_run, spec) for spec in specs}
        while pending:  # an error leaves the block early: the other runs' results are not wanted
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                yield future.result()


# ray --------------------------------------------------------------------------------------------
def ray_runs(specs: Sequence[RunSpec], workers: int, ray_cpus: int) -> Iterator[RunResult]:
    ray = _import_ray()
    address = os.environ.get(RAY_ADDRESS) or None
    connect(ray, address, num_cpus=workers * ray_cpus)
    try:
        files = ray.put(input_files(specs))
        task = ray.remote(num_cpus=ray_cpus)(_remote_run)
        pending = {task.remote(dataclasses.replace(s, progress=False), files): s for s in specs}
        while pending:
            (done,), _ = ray.wait(list(pending), num_returns=1)
            spec = pending.pop(done)
            yield _result(ray, done, spec)
    finally:
        ray.shutdown()


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise ConfigError("ppo.backend: ray needs Ray installed (pip install '.[ray]')") from None
    return ray


def connect(ray: Any, address: str | None, num_cpus: int) -> None:
    """Joins the cluster at ``address``, or starts a Ray with ``num_cpus`` CPUs here when None; an
    address that does not answer is a one-line ConfigError naming it."""
    if address is not None and address != "auto":
        reachable(address)
    options: dict[str, Any] = {"include_dashboard": False, "logging_level": logging.WARNING, "log_to_driver": False}
    pinned = {"env_vars": kernels.pinned_environment()}  # the workers take the stage's kernels on any node
    try:
        if address is None:  # on this machine the workers import the stage's own files
            ray.init(num_cpus=num_cpus, runtime_env=pinned, **options)
        else:  # a cluster's nodes get this package's code from the stage
            package = str(Path(__file__).resolve().parents[1])
            ray.init(address=address, runtime_env={"py_modules": [package], **pinned}, **options)
    except (ConnectionError, TimeoutError, RuntimeError) as err:
        raise ConfigError(f"{RAY_ADDRESS}={address}: cannot join a Ray cluster there ({first_line(err)})") from None


def reachable(address: str) -> None:
    """Raises a ConfigError naming ``RAY_ADDRESS`` unless its host:port accepts a TCP connection."""
    host, _, port = address.removeprefix("ray://").rpartition(":")
    try:
        socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT).close()
    except (OSError, ValueError) as err:
        reason = "not host:port" if isinstance(err, ValueError) else first_line(err)
        raise ConfigError(f"{RAY_ADDRESS}={address}: no Ray cluster answers there ({reason})") from None


INPUTS = ("cpc", "walker", "walks")
"""The :class:`RunSpec` fields that name input files: a Ray task ships each to its node."""


def input_files(specs: Sequence[RunSpec]) -> dict[str, dict[str, bytes]]:
    """The files the runs read, by their path here: a file as ``{"": bytes}``, a folder as
    ``{relative path: bytes}``."""
    files: dict[str, dict[str, bytes]] = {}
    for spec in specs:
        for path in (getattr(spec, name) for name in INPUTS):
            if path is not None and str(path) not in files:
                path = Path(path)
                if path.is_dir():
                    inside = (f for f in path.rglob("*") if f.is_file())
                    files[str(path)] = {str(f.relative_to(path)): f.read_bytes() for f in inside}
                else:
                    files[str(path)] = {"": path.read_bytes()}
    return files


def _remote_run(spec: RunSpec, files: dict[str, dict[str, bytes]]) -> RunResult:
    """A Ray task: the run, its input files written into a temporary folder on the node."""
    with tempfile.TemporaryDirectory(prefix="pcrl-run-") as tmp:
        local: dict[str, Path] = {}
        for i, (name, content) in enumerate(files.items()):
            root = Path(tmp) / f"{i}-{Path(name).name}"
            for rel, data in content.items():
                target = root / rel if rel else root
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_bytes(data)
            local[name] = root
        moved = {f: local[str(getattr(spec, f))] for f in INPUTS if getattr(spec, f) is not None}
        return train_run(dataclasses.replace(spec, **moved))


def _result(ray: Any, ref: Any, spec: RunSpec) -> RunResult:
    """The task's result; its failure as one line naming the run (the run's own error if it raised one)."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as err:
        cause = err.cause if isinstance(err.cause, BaseException) else err
        if isinstance(cause, PipelineError):
            raise cause from None
        raise TrainingError(f"{spec.scheme} seed {spec.seed}: the Ray task failed ({first_line(cause)})") from None
    except ray.exceptions.RayError as err:
        raise TrainingError(f"{spec.scheme} seed {spec.seed}: the Ray task was lost ({first_line(err)})") from None
