"""SIGKILL or Ctrl-C a stage mid-run: nothing half-written is left under an output's name, and a rerun completes."""

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from conftest import ROOT, needs_ray
from test_stages import PARAMS, collect_args, params_with
from warm_stages import run_stage

from pcrl.atomic import KILL_BEFORE_RENAME
from pcrl.envs.maze import Maze
from pcrl.rl.ppo import MARK_RUN

STAGE = {"cwd": ROOT, "capture_output": True, "text": True, "timeout": 240}
"""How these tests run a stage: its output captured, and 240 s at most (each takes well under a
minute): below the test's own timeout, so that a stage that hangs fails with its command and output."""

RAY_FIRST_RUN = re.compile(r"authentication_token_loader\.cc:\d+: Generated new authentication token")
"""Ray's own line on the first Ray started on a machine (it writes ~/.ray/auth_token): not the
stage's output, and seen only when no earlier test started a Ray."""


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
    result = run_stage(args, timeout=STAGE["timeout"])  # not killed: forked from the warm interpreter
    assert result.returncode == 0, result.stderr


def run_killed_before_rename(args: list[str], output: Path) -> None:
    """Runs ``python -m args`` with the atomic writer's test hook aimed at ``output``: the process
    SIGKILLs itself once ``output``'s temporary file is complete, before it is renamed."""
    env = {**os.environ, KILL_BEFORE_RENAME: str(output)}
    result = subprocess.run([sys.executable, "-m", *args], env=env, **STAGE)
    assert result.returncode == -signal.SIGKILL, f"not killed at the hook (rc {result.returncode}): {result.stderr}"


def assert_no_output_left(output: Path) -> None:
    """Nothing exists under ``output``'s name, and whatever its writer left beside it is a hidden
    ``.tmp-`` file that DVC and the next stage ignore (and the next run sweeps)."""
    assert not output.exists(), f"{output.name} exists after the kill"
    if output.parent.exists():
        near = [p.name for p in output.parent.iterdir() if output.name in p.name]
        assert all(name.startswith(f".tmp-{output.name}.") for name in near), near


def cpc_args(params: Path, data: Path, out: Path) -> list[str]:
    """train_cpc's command line, reading ``data`` and writing into ``out``."""
    parquet = str(data / "trajectories.parquet")
    outputs = ["--model", str(out / "cpc.pt"), "--metrics", str(out / "cpc.json"), "--curve", str(out / "c.tsv")]
    return ["stages.train_cpc", "--params", str(params), "--data", parquet, *outputs]


def test_killed_collect_leaves_no_trajectory_files(tmp_path):
    params = params_with(tmp_path, envs__umaze__collect__trajectories=30)
    out = tmp_path / "data"
    args = [*collect_args(params, out), "--no-progress"]
    run_killed_before_rename(args, out / "trajectories.parquet")
    for name in ("trajectories.parquet", "trajectories.mcap"):  # both or neither, even when killed
        assert_no_output_left(out / name)
    assert len(temporaries(out)) == 2  # the kill came after both were written, not before
    run_to_end(args)
    assert (out / "trajectories.parquet").exists() and (out / "trajectories.mcap").exists()
    assert temporaries(out) == []  # the rerun swept the leftovers


@pytest.mark.parametrize("output", ["cpc.pt", "cpc.json"])
def test_killed_train_cpc_leaves_no_half_written_output(tmp_path, output):
    """Killed with the model (``torch.save``) or the metrics JSON complete in its temporary file."""
    params = params_with(  # one epoch on 30 walks, no head: the encoder's quality is not what this is about
        tmp_path,
        envs__umaze__collect__trajectories=30,
        envs__umaze__cpc__epochs=1,
        envs__umaze__cpc__min_accuracy_ratio=1.0,
        envs__umaze__cpc__geodesic=None,
    )
    data, out = tmp_path / "data", tmp_path / "models"
    run_to_end([*collect_args(params, data), "--no-progress"])
    args = [*cpc_args(params, data, out), "--no-progress"]
    run_killed_before_rename(args, out / output)
    assert_no_output_left(out / output)
    assert [p.name for p in out.iterdir() if not p.name.startswith(".tmp-")] == []  # the three appear together
    (leftover,) = [t for t in temporaries(out) if t.name.startswith(".tmp-cpc.pt.")]
    assert "state_dict" in torch.load(leftover, weights_only=True)  # killed after every write was complete
    run_to_end(args)
    assert {p.name for p in out.iterdir()} == {"cpc.pt", "cpc.json", "c.tsv"}  # rerun completes, sweeps


IN_PLACE_WRITERS = {
    "torch": "import torch; torch.save({'state_dict': {}}, target)",
    "json": "import json, pathlib; pathlib.Path(target).write_text(json.dumps({'loss': 1.0}))",
}


@pytest.mark.parametrize("writer", list(IN_PLACE_WRITERS))
def test_the_check_catches_a_writer_that_writes_in_place(tmp_path, writer):
    """The same kill moment and the same check fail a non-atomic writer: the tests above can fail."""
    target = tmp_path / "out" / "cpc.pt"
    target.parent.mkdir()
    script = f"import sys; from pcrl.atomic import die_if_asked; target = sys.argv[1]; {IN_PLACE_WRITERS[writer]}; "
    script += "die_if_asked(target)"
    env = {**os.environ, KILL_BEFORE_RENAME: str(target)}
    result = subprocess.run([sys.executable, "-c", script, str(target)], cwd=ROOT, env=env, capture_output=True)
    assert result.returncode == -signal.SIGKILL, result.stderr
    with pytest.raises(AssertionError, match="exists after the kill"):
        assert_no_output_left(target)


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
        tmp_path, **base, seeds=[0], envs__umaze__ppo__timesteps=409_600, envs__umaze__ppo__eval_every=204_800
    )
    models, metrics = tmp_path / "models", tmp_path / "metrics"
    args = [
        "stages.train_ppo",
        "--params",
        str(params),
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

    def training() -> bool:  # both worker processes are up
        workers[:] = [p for p in children(proc.pid) if "multiprocessing.spawn" in cmdline(p)]
        return len(workers) == 2

    kill_when(proc, training)
    assert not (models / "seed0").exists() and not (metrics / "seed0").exists()  # a seed appears once its runs are done
    deadline = time.monotonic() + 60  # a worker still importing torch on a loaded machine exits when it starts
    while any(alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(alive(p) for p in workers), "workers outlived the killed stage"
    small = params_with(
        tmp_path, **base, seeds=[0], envs__umaze__ppo__timesteps=256, envs__umaze__ppo__eval_every=128
    )
    run_to_end([args[0], "--params", str(small), *args[3:]])
    names = {p.name for p in (metrics / "seed0").iterdir()}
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


def as_from_a_terminal() -> None:
    """In the child before it starts: SIGINT handled by default, as a command typed in a terminal
    gets it (a test runner started in the background has it ignored, and a child inherits that)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.parametrize("backend", ["local", pytest.param("ray", marks=needs_ray)])
def test_ctrl_c_during_train_ppo_is_one_line_exit_130_and_no_workers_left(tmp_path, backend):
    """Once the first run has finished its first evaluation (``pcrl.rl.ppo.MARK_RUN``), SIGINT goes
    to the stage's process group, as Ctrl-C in a terminal sends it: the stage says so on one line,
    exits 130, leaves no seed folder and no worker behind."""
    maze = Maze.parse(PARAMS["envs"]["umaze"]["task"]["maze"])
    quadrants = [[int(r), int(c), int(r > 8) * 2 + int(c > 8)] for r, c in maze.free_cells]
    goal_cluster = next(k for r, c, k in quadrants if (r, c) == maze.goal)
    clusters = tmp_path / "clusters.json"
    clusters.write_text(json.dumps({"goal_cluster": goal_cluster, "cells": quadrants}))
    params = params_with(tmp_path, seeds=[0], envs__umaze__ppo__workers=2, envs__umaze__ppo__eval_episodes=5,
                         envs__umaze__ppo__n_envs=2, envs__umaze__ppo__n_steps=64, envs__umaze__ppo__timesteps=409_600,
                         envs__umaze__ppo__eval_every=204_800, envs__umaze__ppo__backend=backend)  # fmt: skip
    models, metrics, marker = tmp_path / "models", tmp_path / "metrics", tmp_path / "interrupted"
    args = ["stages.train_ppo", "--params", str(params), "--clusters", str(clusters), "--cpc", str(tmp_path / "x.pt"),
            "--models", str(models), "--metrics", str(metrics), "--no-progress"]  # fmt: skip
    proc = subprocess.Popen([sys.executable, "-m", *args], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, start_new_session=True, env={**os.environ, MARK_RUN: str(marker)},
                            preexec_fn=as_from_a_terminal)  # fmt: skip
    workers: list[int] = []
    deadline = time.monotonic() + 300
    while not marker.exists():
        workers = sorted({*workers, *(p for p in children(proc.pid) if "multiprocessing.spawn" in cmdline(p))})
        assert proc.poll() is None and time.monotonic() < deadline, f"no run reached the hook: {proc.stderr.read()}"
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    try:
        proc.wait(timeout=120)
    finally:
        if proc.poll() is None:  # it did not stop: the assertion below says so
            os.killpg(proc.pid, signal.SIGKILL)
    stderr = proc.stderr.read()
    assert proc.returncode == 130, stderr
    lines = [line for line in stderr.strip().splitlines() if not RAY_FIRST_RUN.search(line)]
    assert lines == ["train_ppo: interrupted (outputs are written whole or not at all: run it again to go on)"], stderr
    assert not (models / "seed0").exists() and not (metrics / "seed0").exists()
    assert not any(alive(p) for p in workers), "workers outlived the interrupted stage"
    assert backend == "ray" or workers, "no worker process was seen"


@pytest.mark.parametrize("name", ["SIGINT", "SIGTERM"])
def test_a_signal_while_a_stage_is_still_importing_is_one_line_and_exit_130(tmp_path, name):
    """Ctrl-C or SIGTERM in a stage's first second, while torch and the rest still import: no
    KeyboardInterrupt traceback, no death by the signal; the stage's line, exit 130, no output."""
    from stages import SIGNAL_AT_START

    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "stages.collect", "--out", str(out), "--metrics", str(out / "c.json")],
                          cwd=ROOT, env={**os.environ, SIGNAL_AT_START: name}, capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert done.returncode == 130, done.stderr
    assert lines == ["collect: interrupted while starting (nothing was written: run it again)"]
    assert not out.exists()


def file_size_limit(limit: int):
    """``ulimit -f``: the child's writes past ``limit`` bytes fail (with SIGXFSZ ignored, as a stage does)."""
    import resource

    return lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))


def test_a_failed_write_of_train_cpc_is_one_line_and_keeps_the_old_outputs_together(tmp_path):
    """Past the file-size limit (a full disk alike) the checkpoint's write fails: one line naming the
    path, exit 1, and the previous run's three outputs stay as they were, none replaced."""
    params = params_with(tmp_path, envs__umaze__collect__trajectories=30, envs__umaze__cpc__epochs=1,
                         envs__umaze__cpc__min_accuracy_ratio=1.0, envs__umaze__cpc__geodesic=None)  # fmt: skip
    data, out = tmp_path / "data", tmp_path / "models"
    run_to_end([*collect_args(params, data), "--no-progress"])
    args = [*cpc_args(params, data, out), "--no-progress"]
    run_to_end(args)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    (out / "cpc.json").write_text('{"old": true}')  # so that a replaced one would show
    before["cpc.json"] = (out / "cpc.json").read_bytes()
    limit = len(before["cpc.pt"]) // 2
    done = subprocess.run([sys.executable, "-m", *args], preexec_fn=file_size_limit(limit), **STAGE)
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert done.returncode == 1 and len(lines) == 1, done.stderr
    assert lines[0].startswith(f"train_cpc: error: {out}/") and "the write failed" in lines[0], lines[0]
    assert {p.name: p.read_bytes() for p in out.iterdir() if not p.name.startswith(".tmp-")} == before


def test_a_failed_write_of_aggregate_leaves_no_output(tmp_path):
    """aggregate's five outputs appear together: when its last one cannot be written (its folder's
    parent is a file), the other four are not left behind either; one line naming the path."""
    from test_stages import aggregate_args

    runs = tmp_path / "ppo"
    shutil.copytree(ROOT / "metrics" / "umaze" / "ppo", runs)
    args, outputs = aggregate_args(tmp_path, runs)
    blocker = tmp_path / "out" / "blocker"
    blocker.parent.mkdir()
    blocker.write_text("a file where a folder should be")
    args[args.index("--diagnostics") + 1] = str(blocker / "diagnostics")
    done = subprocess.run([sys.executable, "-m", *args], **STAGE)
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert done.returncode == 1 and len(lines) == 1, done.stderr
    assert lines[0].startswith(f"aggregate: error: {blocker}"), lines[0]
    assert not any(o.exists() for o in outputs[:-1])


@pytest.mark.parametrize("link", ["data", "data/umaze"])
def test_an_output_folder_that_is_a_symbolic_link_is_refused_in_one_line(tmp_path, link):
    """``data/umaze`` (or ``data``) linked to a folder outside the workspace: collect refuses to
    write through it (DVC would neither see nor cache what lands there) and writes nothing."""
    from test_stages import params_with

    workspace, elsewhere = tmp_path / "workspace", tmp_path / "elsewhere"
    (workspace / link).parent.mkdir(parents=True, exist_ok=True)
    elsewhere.mkdir()
    (workspace / link).symlink_to(elsewhere, target_is_directory=True)
    params = params_with(tmp_path, envs__umaze__collect__trajectories=4)
    args = ["stages.collect", "--params", str(params), "--out", "data/umaze", "--metrics", "metrics/umaze/c.json"]
    done = subprocess.run([sys.executable, "-m", *args], cwd=workspace, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})  # fmt: skip
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert done.returncode == 1 and lines == [f"collect: error: {link}: a symbolic link; outputs are written "
                                              "inside the workspace"], done.stderr  # fmt: skip
    assert list(elsewhere.rglob("*")) == []
