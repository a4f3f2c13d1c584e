"""SIGKILL a stage mid-run: nothing half-written is left under an output's name, and a rerun completes."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

from conftest import ROOT
from test_stages import PARAMS, collect_args, params_with

from pcrl.maze import Maze


def start(args: list[str]) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", *args], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )


def kill_when(proc: subprocess.Popen, ready, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while not ready():
        assert proc.poll() is None, f"stage ended before it could be killed: {proc.stderr.read()}"
        assert time.monotonic() < deadline, "stage never reached the point to kill it at"
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()


def temporaries(folder: Path) -> list[Path]:
    return list(folder.rglob(".tmp-*")) if folder.exists() else []


def run_to_end(args: list[str]) -> None:
    result = subprocess.run(
        [sys.executable, "-m", *args], cwd=ROOT, capture_output=True, text=True, timeout=600
    )
    assert result.returncode == 0, result.stderr


def test_killed_collect_leaves_no_trajectory_files(tmp_path):
    params = params_with(tmp_path, envs__umaze__collect__trajectories=400)
    out = tmp_path / "data"
    args = [*collect_args(params, out), "--no-progress"]
    kill_when(start(args), lambda: len(temporaries(out)) >= 2)  # both files are being written
    assert not (out / "trajectories.parquet").exists() and not (out / "trajectories.mcap").exists()
    run_to_end(args)
    assert (out / "trajectories.parquet").exists() and (out / "trajectories.mcap").exists()
    assert temporaries(out) == []  # the rerun swept the leftovers


def test_killed_train_cpc_leaves_no_model(tmp_path):
    params = params_with(tmp_path, envs__umaze__collect__trajectories=30, envs__umaze__cpc__epochs=50)
    data = tmp_path / "data"
    run_to_end([*collect_args(params, data), "--no-progress"])
    out = tmp_path / "models"
    args = [
        "stages.train_cpc",
        "--params",
        str(params),
        "--data",
        str(data / "trajectories.parquet"),
        "--model",
        str(out / "cpc.pt"),
        "--metrics",
        str(out / "cpc.json"),
        "--curve",
        str(out / "c.tsv"),
    ]
    proc = start(args)
    time.sleep(4)  # inside training: 50 epochs take far longer
    kill_when(proc, lambda: True)
    assert not any(out.glob("*")) if out.exists() else True
    fast = params_with(tmp_path, envs__umaze__collect__trajectories=30, envs__umaze__cpc__epochs=1)
    run_to_end([args[0], "--params", str(fast), *args[3:]])
    assert (out / "cpc.pt").exists() and (out / "cpc.json").exists()


def test_killed_train_ppo_leaves_no_run_folders_and_no_workers(tmp_path):
    maze = Maze.parse(PARAMS["envs"]["umaze"]["task"]["maze"])
    quadrants = [[int(r), int(c), int(r > 8) * 2 + int(c > 8)] for r, c in maze.free_cells]
    goal_cluster = next(k for r, c, k in quadrants if (r, c) == maze.goal)
    clusters = tmp_path / "clusters.json"
    clusters.write_text(json.dumps({"goal_cluster": goal_cluster, "cells": quadrants}))
    base = {
        "envs__umaze__ppo__workers": 2,
        "envs__umaze__ppo__eval_episodes": 5,
        "envs__umaze__ppo__n_envs": 2,
        "envs__umaze__ppo__n_steps": 64,
    }
    params = params_with(
        tmp_path, **base, envs__umaze__ppo__timesteps=400_000, envs__umaze__ppo__eval_every=200_000
    )
    models, metrics = tmp_path / "models" / "seed0", tmp_path / "metrics" / "seed0"
    args = [
        "stages.train_ppo",
        "--params",
        str(params),
        "--seed",
        "0",
        "--clusters",
        str(clusters),
        "--cpc",
        str(tmp_path / "unused_cpc.pt"),
        "--models",
        str(models),
        "--metrics",
        str(metrics),
        "--no-progress",
    ]
    proc = start(args)
    workers: list[int] = []

    def training() -> bool:  # both worker processes are up (they start after the staging folders)
        workers[:] = [p for p in children(proc.pid) if "multiprocessing.spawn" in cmdline(p)]
        return len(workers) == 2

    kill_when(proc, training)
    assert temporaries(tmp_path / "metrics") and not models.exists() and not metrics.exists()
    deadline = time.monotonic() + 10
    while any(alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(alive(p) for p in workers), "workers outlived the killed stage"
    small = params_with(tmp_path, **base, envs__umaze__ppo__timesteps=256, envs__umaze__ppo__eval_every=128)
    run_to_end([args[0], "--params", str(small), *args[3:]])
    names = {p.name for p in metrics.iterdir()}
    assert names == {"sparse.json", "sparse_curve.tsv", "sparse_diagnostics.tsv", "cluster.json", "cluster_curve.tsv",
                     "cluster_diagnostics.tsv"}  # fmt: skip
    assert temporaries(tmp_path / "metrics") == [] and temporaries(tmp_path / "models") == []


def children(pid: int) -> list[int]:
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            if int(stat.read_text().rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(stat.parent.name))
        except (OSError, ValueError, IndexError):
            continue
    return found


def alive(pid: int) -> bool:
    """Running or sleeping; a zombie (dead, not yet reaped by its new parent) does not count."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except OSError:
        return False


def cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""
