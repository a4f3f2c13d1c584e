"""train_ppo's one stage for every seed: runs kept by their receipts, and the Ray backend giving the
local backend's bytes (against a local Ray; skipped with the reason when Ray is not installed)."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import ROOT, needs_ray
from test_stages import PARAMS, assert_one_line_error, params_with
from warm_stages import run_stage

from pcrl.atomic import KILL_BEFORE_RENAME
from pcrl.envs.maze import Maze
from pcrl.rl.ppo import KILL_RUN

pytestmark = pytest.mark.xdist_group("backends")  # a module fixture: one worker runs the file

TOY = {  # U-Maze's sparse and cluster schemes at a budget of seconds
    "envs__umaze__ppo__timesteps": 256,
    "envs__umaze__ppo__eval_every": 128,
    "envs__umaze__ppo__eval_episodes": 2,
    "envs__umaze__ppo__n_envs": 2,
    "envs__umaze__ppo__n_steps": 64,
    "envs__umaze__ppo__batch_size": 64,
    "envs__umaze__ppo__n_epochs": 2,
    "envs__umaze__ppo__workers": 1,  # in the stage's process: the reference is quick to make
}


Completed = subprocess.CompletedProcess


def quadrant_clusters(tmp_path: Path) -> Path:
    """A cluster table for U-Maze: its four quadrants."""
    maze = Maze.parse(PARAMS["envs"]["umaze"]["task"]["maze"])
    cells = [[int(r), int(c), int(r > 8) * 2 + int(c > 8)] for r, c in maze.free_cells]
    goal = next(k for r, c, k in cells if (r, c) == maze.goal)
    path = tmp_path / "clusters.json"
    path.write_text(json.dumps({"goal_cluster": goal, "cells": cells}))
    return path


def train_ppo(tmp_path: Path, out: str, seeds: list[int], environ: dict | None = None, **changes) -> Completed:
    """The train_ppo stage on U-Maze into ``tmp_path/out/{models,metrics}``; ``environ``: environment
    variables to set (None: to unset)."""
    (tmp_path / out).mkdir(parents=True, exist_ok=True)
    params = params_with(tmp_path / out, **{**TOY, "seeds": seeds, **changes})
    clusters = tmp_path / "clusters.json"
    if not clusters.exists():
        quadrant_clusters(tmp_path)
    args = ["--params", str(params), "--clusters", str(clusters), "--cpc", str(tmp_path / "unused.pt"), "--models",
            str(tmp_path / out / "models"), "--metrics", str(tmp_path / out / "metrics"), "--no-progress"]  # fmt: skip
    if not environ:  # the worker's own environment: forked from the warm interpreter
        return run_stage(["stages.train_ppo", *args], timeout=600)
    variables = {**os.environ, **{k: v for k, v in environ.items() if v is not None}}
    for name in [k for k, v in environ.items() if v is None]:
        variables.pop(name, None)
    return subprocess.run([sys.executable, "-m", "stages.train_ppo", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=600, env=variables)  # fmt: skip


def ok(result: subprocess.CompletedProcess) -> str:
    assert result.returncode == 0, result.stderr
    return result.stdout


def tree(folder: Path) -> dict[str, str]:
    """Every file under ``folder`` and its digest."""
    return {str(f.relative_to(folder)): hashlib.sha256(f.read_bytes()).hexdigest()
            for f in sorted(folder.rglob("*")) if f.is_file()}  # fmt: skip


def outputs(tmp_path: Path, out: str) -> dict[str, str]:
    return {f"{name}/{k}": v for name in ("models", "metrics") for k, v in tree(tmp_path / out / name).items()}


def mtimes(out: Path) -> dict[Path, int]:
    return {f: f.stat().st_mtime_ns for name in ("models", "metrics") for f in (out / name).rglob("*") if f.is_file()}


def trained(stdout: str) -> int:
    """The number of runs the stage said it trains."""
    line = next(line for line in stdout.splitlines() if "runs to train" in line)
    return int(line.split("train_ppo: ")[1].split()[0])


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> tuple[Path, dict[str, str]]:
    """The local backend, seeds 0 and 1 from scratch: the bytes every other way must give."""
    tmp = tmp_path_factory.mktemp("reference")
    assert trained(ok(train_ppo(tmp, "fresh", [0, 1]))) == 4
    return tmp, outputs(tmp, "fresh")


def test_every_seed_in_one_stage_with_a_receipt_per_seed(reference):
    tmp, files = reference
    for seed in (0, 1):
        receipt = json.loads((tmp / "fresh" / "models" / f"seed{seed}" / "runs.json").read_text())
        assert set(receipt) == {"sparse", "cluster"}
        assert set(receipt["cluster"]["files"]) == {
            "metrics/cluster.json", "metrics/cluster_curve.tsv", "metrics/cluster_diagnostics.tsv",
            "models/cluster_to_cluster.zip", "models/cluster_to_goal.zip",
        }  # fmt: skip
        for name, expected in receipt["sparse"]["files"].items():
            folder, _, file = name.partition("/")
            assert files[f"{folder}/seed{seed}/{file}"] == expected
    assert receipt["sparse"]["key"] != receipt["cluster"]["key"]


def test_a_new_seed_trains_only_its_own_runs(reference, tmp_path):
    """Seed 1 dropped from ``seeds``: its outputs go, seed 0's stay untrained; seed 1 back: only its
    two runs train, to the bytes of both seeds trained at once; once more: nothing is rewritten."""
    ref_tmp, files = reference
    shutil.copytree(ref_tmp / "fresh", tmp_path / "grow")
    shutil.copy(ref_tmp / "clusters.json", tmp_path / "clusters.json")
    assert trained(ok(train_ppo(tmp_path, "grow", [0]))) == 0
    assert {p.name for p in (tmp_path / "grow" / "metrics").iterdir()} == {"seed0"}
    assert {p.name for p in (tmp_path / "grow" / "models").iterdir()} == {"seed0"}
    assert trained(ok(train_ppo(tmp_path, "grow", [0, 1]))) == 2  # seed 1's two runs; seed 0's kept
    assert outputs(tmp_path, "grow") == files  # as if both seeds were trained at once
    times = mtimes(tmp_path / "grow")
    assert trained(ok(train_ppo(tmp_path, "grow", [0, 1]))) == 0  # nothing to do: nothing rewritten
    assert outputs(tmp_path, "grow") == files
    assert times == mtimes(tmp_path / "grow")


@pytest.mark.parametrize(
    "damage",
    ["metrics/seed1/sparse_curve.tsv", "models/seed0/cluster_to_goal.zip", "models/seed1/runs.json", "extra"],
)
def test_a_damaged_missing_or_stray_file_is_trained_again_not_kept(reference, tmp_path, damage):
    ref_tmp, files = reference
    shutil.copytree(ref_tmp / "fresh", tmp_path / "copy")
    shutil.copy(ref_tmp / "clusters.json", tmp_path / "clusters.json")
    target = tmp_path / "copy" / damage
    if damage == "extra":
        (tmp_path / "copy" / "metrics" / "seed0" / "stray.tsv").write_text("x\n")
    elif damage.endswith(".zip"):
        target.unlink()
    else:
        target.write_bytes(target.read_bytes()[:-7] + b"garbage")
    expected = {"metrics/seed1/sparse_curve.tsv": 1, "models/seed0/cluster_to_goal.zip": 1, "models/seed1/runs.json": 2}
    assert trained(ok(train_ppo(tmp_path, "copy", [0, 1]))) == expected.get(damage, 0)
    assert outputs(tmp_path, "copy") == files  # the stray file is gone, every other byte as trained


def test_changed_params_or_code_train_again(reference, tmp_path):
    ref_tmp, _ = reference
    shutil.copytree(ref_tmp / "fresh", tmp_path / "copy")
    shutil.copy(ref_tmp / "clusters.json", tmp_path / "clusters.json")
    assert trained(ok(train_ppo(tmp_path, "copy", [0, 1], envs__umaze__ppo__ent_coef=0.02))) == 4


def test_where_runs_execute_is_not_in_their_bytes(reference, tmp_path):
    """``workers``, ``backend`` and ``ray_cpus`` are left out of the records and the keys: a change
    keeps every run, and two worker processes write what one process did."""
    ref_tmp, files = reference
    shutil.copytree(ref_tmp / "fresh", tmp_path / "copy")
    shutil.copy(ref_tmp / "clusters.json", tmp_path / "clusters.json")
    assert trained(ok(train_ppo(tmp_path, "copy", [0, 1], envs__umaze__ppo__ray_cpus=3))) == 0
    assert outputs(tmp_path, "copy") == files
    apart = tmp_path / "apart"  # not beside "copy": its runs would be copied from there
    assert trained(ok(train_ppo(apart, "two", [0, 1], envs__umaze__ppo__workers=2))) == 4
    assert outputs(apart, "two") == files


NO_CLUSTER = {"RAY_ADDRESS": None}
"""Unset: the stage starts a Ray of its own (``workers`` CPUs)."""


@needs_ray
def test_the_ray_backend_writes_the_local_backends_bytes(reference, tmp_path):
    _, files = reference
    result = train_ppo(tmp_path, "ray", [0, 1], environ=NO_CLUSTER, envs__umaze__ppo__backend="ray",
                       envs__umaze__ppo__workers=2)  # fmt: skip
    assert trained(ok(result)) == 4
    assert outputs(tmp_path, "ray") == files


ONLINE_RUN = {  # potential_online on U-Maze: a round after every rollout, the walk-graph head refitted at each pass
    "envs__umaze__ppo__schemes": ["potential_online"],
    "envs__umaze__ppo__timesteps": 256,
    "envs__umaze__ppo__eval_every": 256,
    "envs__umaze__cpc__geodesic__states": 500,
    "envs__umaze__cpc__context_length": 4,
    "envs__umaze__cpc__predict_length": 3,
    "envs__umaze__online": {"every": 1, "steps": 5, "episodes": 20, "held_out": 0.25, "head_every": 1,
                            "head_steps": 50, "min_accuracy_ratio": 1.0},  # fmt: skip
}


@needs_ray
def test_an_online_run_under_ray_writes_the_local_backends_bytes(tmp_path):
    """CPC and the head learnt during the run, in a Ray task: the bytes of the same run in the stage's
    process; the rounds ran (the diagnostics count them)."""
    local = train_ppo(tmp_path / "local", "out", [0], **ONLINE_RUN)
    ray = train_ppo(tmp_path / "ray", "out", [0], environ=NO_CLUSTER, envs__umaze__ppo__backend="ray", **ONLINE_RUN)
    assert trained(ok(local)) == 1 and trained(ok(ray)) == 1  # apart: the Ray run is not copied from the local one
    assert outputs(tmp_path / "ray", "out") == outputs(tmp_path / "local", "out")
    diagnostics = tmp_path / "ray" / "out" / "metrics" / "seed0" / "potential_online_diagnostics.tsv"
    rows = diagnostics.read_text().splitlines()
    header, last = rows[0].split("\t"), rows[-1].split("\t")
    assert float(last[header.index("online_rounds")]) >= 2


@needs_ray
def test_a_ray_stage_killed_before_a_seed_lands_leaves_no_output_and_a_rerun_completes(reference, tmp_path):
    """Killed (SIGKILL, at the moment seed 0's metrics folder is complete and not yet renamed)."""
    _, files = reference
    aim = tmp_path / "killed" / "metrics" / "seed0"
    result = train_ppo(tmp_path, "killed", [0, 1], environ={**NO_CLUSTER, KILL_BEFORE_RENAME: str(aim)},
                       envs__umaze__ppo__backend="ray")  # fmt: skip
    assert result.returncode == -signal.SIGKILL, result.stderr
    assert not aim.exists() and not (tmp_path / "killed" / "models" / "seed0").exists()
    result = train_ppo(tmp_path, "killed", [0, 1], environ=NO_CLUSTER, envs__umaze__ppo__backend="ray")
    assert trained(ok(result)) in (2, 4)  # seed 1 may have landed before the kill
    assert outputs(tmp_path, "killed") == files


@needs_ray
def test_a_ray_worker_killed_mid_run_is_retried_to_the_same_bytes(reference, tmp_path):
    """The first run to finish its first evaluation SIGKILLs its worker (``pcrl.rl.ppo.KILL_RUN``):
    Ray runs the task again, and nothing of the killed attempt reaches the outputs."""
    _, files = reference
    marker = tmp_path / "killed-once"
    result = train_ppo(tmp_path, "retried", [0, 1], environ={**NO_CLUSTER, KILL_RUN: str(marker)},
                       envs__umaze__ppo__backend="ray")  # fmt: skip
    assert trained(ok(result)) == 4 and marker.exists()  # a worker did die, and the stage completed
    assert outputs(tmp_path, "retried") == files


@needs_ray
def test_an_unreachable_ray_address_is_one_line_naming_it(tmp_path):
    address = "127.0.0.1:9"  # the discard port: nothing listens
    result = train_ppo(tmp_path, "nowhere", [0], environ={"RAY_ADDRESS": address}, envs__umaze__ppo__backend="ray")
    assert_one_line_error(result, "train_ppo: error:", f"RAY_ADDRESS={address}")
    assert not (tmp_path / "nowhere" / "models").exists() and not (tmp_path / "nowhere" / "metrics").exists()


def test_an_env_with_the_same_runs_copies_them_instead_of_training(reference, tmp_path):
    """Two env blocks that differ in name and in their list of schemes run the same ``sparse``
    runs: the second copies them (the curves, diagnostics and policies byte for byte, the record
    rewritten for its own name) and trains only its ``cluster`` runs, which are then the bytes
    training both would give."""
    _, files = reference
    assert trained(ok(train_ppo(tmp_path, "first", [0, 1], envs__umaze__ppo__schemes=["sparse"]))) == 2
    params = yaml.safe_load(yaml.safe_dump(PARAMS))
    twin = {"env": "twin", "envs__twin": params["envs"]["umaze"]}
    twin |= {key.replace("umaze", "twin"): value for key, value in TOY.items()}
    out = ok(train_ppo(tmp_path, "second", [0, 1], **twin))
    assert trained(out) == 2 and "2 copied from another env" in out
    second = outputs(tmp_path, "second")
    assert second.keys() == files.keys()
    differ = sorted(name for name in files if second[name] != files[name])
    assert differ == sorted(f"{folder}/seed{s}/{name}" for s in (0, 1) for folder, name in
                            [("metrics", "cluster.json"), ("metrics", "sparse.json"), ("models", "runs.json")])
    for seed in (0, 1):
        record = json.loads((tmp_path / "second" / "metrics" / f"seed{seed}" / "sparse.json").read_text())
        first = json.loads((tmp_path / "first" / "metrics" / f"seed{seed}" / "sparse.json").read_text())
        assert record["env"] == "twin" and {**record, "env": "umaze"} == {**first, "config": record["config"]}
    assert trained(ok(train_ppo(tmp_path, "second", [0, 1], **twin))) == 0  # its own receipts now stand


@pytest.mark.parametrize(
    ("table", "problem"),
    [
        ({"cells": [[1, 1, 0], [1, 2, 1]], "goal_cluster": 0}, "no cluster for cell (row, col) (1, 3) of this maze"),
        ({"cells": [[0, 0, 1]], "goal_cluster": 1}, "cell (row, col) (0, 0) is no free cell of this maze"),
        ({"cells": None, "goal_cluster": 0}, "not a cluster table"),
        ("quadrants, goal 9", "goal_cluster 9 is not the goal cell's cluster"),
    ],
)
def test_a_cluster_table_that_does_not_fit_the_maze_is_one_line_naming_the_file(tmp_path, table, problem):
    from pcrl.errors import DataError
    from pcrl.rl.ppo import Clusters

    clusters = quadrant_clusters(tmp_path)
    maze = Maze.parse(PARAMS["envs"]["umaze"]["task"]["maze"])
    assert Clusters.read(clusters, maze).cell_cluster.keys() == maze.index.keys()
    if isinstance(table, str):
        table = {**json.loads(clusters.read_text()), "goal_cluster": 9}
    clusters.write_text(json.dumps(table))
    with pytest.raises(DataError) as err:
        Clusters.read(clusters, maze)
    assert str(err.value).startswith(f"{clusters}: {problem}")
    if "(1, 3)" in problem:  # the case, through the stage: one line, nothing written
        result = train_ppo(tmp_path, "bad", [0])
        assert_one_line_error(result, "train_ppo: error:", f"{clusters}: {problem}")
        assert not (tmp_path / "bad" / "models").exists() and not (tmp_path / "bad" / "metrics").exists()


def test_a_seed_listed_twice_is_refused_and_no_seed_folder_goes(tmp_path):
    kept = [tmp_path / "twice" / folder / "seed1" for folder in ("models", "metrics")]
    for folder in kept:
        folder.mkdir(parents=True)
    result = train_ppo(tmp_path, "twice", [0, 0])
    assert_one_line_error(result, "train_ppo: error:", "seeds: 0 listed more than once")
    assert all(folder.is_dir() for folder in kept)


def test_a_ray_task_is_shipped_every_file_its_run_reads(tmp_path):
    """A control env's potential reads the collected walks besides the CPC checkpoint: a Ray task on
    another node gets both, each as bytes it writes into its own folder."""
    from pcrl.params import load_params
    from pcrl.rl.backends import INPUTS, input_files
    from pcrl.rl.sweep import Inputs, run_spec

    cpc, walks = tmp_path / "cpc.pt", tmp_path / "trajectories.parquet"
    cpc.write_bytes(b"cpc")
    walks.write_bytes(b"walks")
    cfg = load_params(ROOT / "params.yaml").envs["pendulum"]
    spec = run_spec(cfg, "potential", 0, Inputs(None, cpc, None, walks), progress=False)
    assert {name for name in INPUTS if getattr(spec, name) is not None} == {"cpc", "walks"}
    assert input_files([spec]) == {str(cpc): {"": b"cpc"}, str(walks): {"": b"walks"}}
