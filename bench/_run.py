"""Helpers for benchmarks: run a command as a child and read its wall time, CPU time and peak RSS."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Usage:
    wall: float
    cpu: float
    """User + system seconds of the child and everything it waited for."""
    peak_rss_mb: float


def measure(args: list[str]) -> Usage:
    """Runs ``python -m args...`` from the repo root; fails loudly if it fails."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", *args], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, rusage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    if status != 0:
        raise SystemExit(f"{' '.join(args)} failed: {proc.stderr.read().decode()[-2000:]}")
    # ru_maxrss is the largest single process among the waited-for children, in KiB on Linux
    return Usage(wall, rusage.ru_utime + rusage.ru_stime, rusage.ru_maxrss / 1024)


def child_result(module: str, what: str, out: Path, *args: str) -> dict:
    """Runs a benchmark's child, ``python -m module args...``, which writes its result as JSON to
    ``out``; returns it, or exits naming ``what`` with the child's last error output."""
    done = subprocess.run([sys.executable, "-m", module, *args], cwd=ROOT, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{what} failed: {done.stderr.strip()[-2000:]}")
    return json.loads(out.read_text())


def params_file(env: str, **blocks: dict) -> Path:
    """A copy of params.yaml with ``env`` active and some blocks of it updated."""
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    params["env"] = env
    for block, values in blocks.items():
        params["envs"][env][block].update(values)
    path = Path(tempfile.mkdtemp(prefix="pcrl-bench-")) / "params.yaml"
    path.write_text(yaml.safe_dump(params, sort_keys=False))
    return path
