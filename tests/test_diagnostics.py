"""PPO's training diagnostics: one row per update through SB3's logger, no wall clock, the same
bytes for the same seed, and the aggregate's mean over seeds."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import warm_stages
import yaml
from conftest import shipped_params
from stable_baselines3.common.logger import Logger

from pcrl.envs.maze import Maze
from pcrl.rl.diagnostics import (
    DIAGNOSTICS,
    INDEX,
    LEARN_KWARGS,
    PANELS,
    RowWriter,
    as_columns,
    learner_files,
    mean_diagnostics,
    read_diagnostics,
    record_diagnostics,
    seed_means,
)

pytestmark = pytest.mark.xdist_group("diagnostics")  # a module fixture: one worker runs the file

PARAMS = shipped_params()


def test_logger_writes_one_row_per_update_over_chunked_learn_calls(tiny_cfg):
    from pcrl.envs import make_env
    from pcrl.rl.ppo import build_ppo

    model = build_ppo(lambda: make_env(tiny_cfg), tiny_cfg.ppo, seed=0)  # 2 envs x 64 steps per update
    rows: list[dict] = []
    dump = record_diagnostics(model, "sparse", rows, lambda: int(model.num_timesteps) + 1000)
    for chunk in (128, 256, 128):  # like train_run: evaluations between learn calls
        model.learn(chunk, callback=dump, reset_num_timesteps=False, **LEARN_KWARGS)
    assert [r["learner_timesteps"] for r in rows] == [128 * i for i in range(1, 5)]
    assert [r["timesteps"] for r in rows] == [1000 + 128 * i for i in range(1, 5)]
    assert [r["n_updates"] for r in rows] == [2 * i for i in range(1, 5)]  # n_epochs = 2 per update
    assert list(rows[0]) == [*INDEX, *DIAGNOSTICS]  # discrete actions: no std
    assert all(np.isfinite([r[k] for k in DIAGNOSTICS]).all() for r in rows)
    assert rows[0]["learning_rate"] == pytest.approx(tiny_cfg.ppo.learning_rate)


@pytest.mark.parametrize("key", ["value_loss", "loss", "approx_kl"])
@pytest.mark.parametrize("value", [float("inf"), float("nan")])
def test_a_non_finite_loss_stops_the_run_in_one_line_naming_it(key, value):
    """A diverged update (e.g. a huge ``potential_scale``) stops the run instead of training on NaN."""
    from pcrl.errors import TrainingError

    rows: list[dict] = []
    logger = Logger(folder=None, output_formats=[RowWriter(rows, "potential", lambda: 4096, "potential seed 3")])
    logger.record("train/n_updates", 10)
    logger.record("train/explained_variance", float("nan"))  # no loss: an untrained critic may have this
    logger.dump(step=2048)
    assert len(rows) == 1
    logger.record("train/n_updates", 20)
    logger.record(f"train/{key}", value)
    with pytest.raises(TrainingError) as err:
        logger.dump(step=4096)
    text = str(err.value)
    assert len(text.splitlines()) == 1 and text.startswith(f"potential seed 3: PPO's {key} is {value}")
    assert "ppo.potential_scale" in text and len(rows) == 1


def test_potential_scale_is_bounded():
    from pydantic import ValidationError

    from pcrl.config import PpoConfig

    block = shipped_params()["envs"]["umaze"]["ppo"]
    PpoConfig.model_validate({**block, "potential_scale": 1000.0})
    for wrong in (1.0e25, float("inf"), 0.0):
        with pytest.raises(ValidationError):
            PpoConfig.model_validate({**block, "potential_scale": wrong})


def test_writer_drops_sb3s_wall_clock_keys():
    rows: list[dict] = []
    logger = Logger(folder=None, output_formats=[RowWriter(rows, "sparse", lambda: 7)])
    for key, value in {"time/fps": 1234, "time/time_elapsed": 3, "time/iterations": 1, "time/total_timesteps": 64,
                       "train/approx_kl": np.float32(0.5), "train/n_updates": 10}.items():  # fmt: skip
        logger.record(key, value)
    logger.dump(step=64)
    logger.record("time/fps", 99)  # a dump with wall clock only writes nothing
    logger.dump(step=128)
    assert rows == [{"timesteps": 7, "learner": "sparse", "learner_timesteps": 64, "n_updates": 10, "approx_kl": 0.5}]
    assert type(rows[0]["approx_kl"]) is float


def run_stage(tmp_path: Path, name: str) -> Path:
    """train_ppo for seed 0 on U-Maze (sparse and cluster) with a toy budget; returns its metrics folder."""
    maze = Maze.parse(PARAMS["envs"]["umaze"]["task"]["maze"])
    quadrants = [[int(r), int(c), int(r > 8) * 2 + int(c > 8)] for r, c in maze.free_cells]
    goal_cluster = next(k for r, c, k in quadrants if (r, c) == maze.goal)
    clusters = tmp_path / "clusters.json"
    clusters.write_text(json.dumps({"goal_cluster": goal_cluster, "cells": quadrants}))
    params = yaml.safe_load(yaml.safe_dump(PARAMS))
    params["envs"]["umaze"]["ppo"].update(
        schemes=["sparse", "cluster"], timesteps=512, eval_every=256, eval_episodes=3, n_envs=2, n_steps=64,
        batch_size=64, n_epochs=2, workers=2, cluster_first_fraction=0.5,
    )  # fmt: skip
    params["seeds"] = [0]
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    metrics = tmp_path / name / "metrics"
    args = ["--params", str(tmp_path / "params.yaml"), "--clusters", str(clusters), "--cpc",
            str(tmp_path / "unused.pt"), "--models", str(tmp_path / name / "models"), "--metrics", str(metrics),
            "--no-progress"]  # fmt: skip
    result = warm_stages.run_stage(["stages.train_ppo", *args], timeout=300)
    assert result.returncode == 0, result.stderr
    return metrics / "seed0"


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory) -> tuple[Path, Path]:
    """The same toy train_ppo stage twice, same params and seed."""
    tmp = tmp_path_factory.mktemp("diag")
    return run_stage(tmp, "a"), run_stage(tmp, "b")


def read_rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f, delimiter="\t"))


def test_stage_writes_a_diagnostics_file_per_scheme_with_a_row_per_update(two_runs):
    metrics = two_runs[0]
    sparse = read_rows(metrics / "sparse_diagnostics.tsv")
    assert list(sparse[0]) == [*INDEX, *DIAGNOSTICS]
    assert [int(r["timesteps"]) for r in sparse] == [128, 256, 384, 512]  # 512 steps / (2 envs x 64)
    assert {r["learner"] for r in sparse} == {"sparse"}
    cluster = read_rows(metrics / "cluster_diagnostics.tsv")  # 256 steps each, in chunks of 128
    assert [(r["learner"], int(r["learner_timesteps"]), int(r["timesteps"])) for r in cluster] == [
        ("cluster_to_cluster", 128, 128),  # timesteps: the run's, both learners together
        ("cluster_to_goal", 128, 256),
        ("cluster_to_cluster", 256, 384),
        ("cluster_to_goal", 256, 512),
    ]
    assert list(cluster[0]) == [*INDEX, *DIAGNOSTICS]  # no time/fps, time/time_elapsed, ...


def test_same_seed_gives_the_same_bytes(two_runs):
    a, b = two_runs
    names = sorted(p.name for p in a.iterdir())
    assert "sparse_diagnostics.tsv" in names and "cluster_diagnostics.tsv" in names
    assert names == sorted(p.name for p in b.iterdir())
    assert [n for n in names if (a / n).read_bytes() != (b / n).read_bytes()] == []


def row(learner: str, steps: int, kl: float, ev: float) -> dict:
    return {"timesteps": steps, "learner": learner, "learner_timesteps": steps, "n_updates": steps // 64,
            "approx_kl": kl, "explained_variance": ev}  # fmt: skip


def test_mean_over_seeds_per_learner_and_timestep():
    seed0 = [row("a", 128, 0.1, -1.0), row("a", 256, 0.3, 0.0), row("b", 384, 1.0, 0.5)]
    seed1 = [row("a", 128, 0.2, 1.0), row("a", 256, 0.5, 0.5), row("b", 384, 3.0, 0.25), row("b", 512, 4.0, 1.0)]
    means = mean_diagnostics([seed0, seed1])
    assert list(means) == ["a", "b"]
    assert [(r["timesteps"], r["seeds"], r["approx_kl"], r["explained_variance"]) for r in means["a"]] == [
        (128, 2, pytest.approx(0.15), pytest.approx(0.0)),
        (256, 2, pytest.approx(0.4), pytest.approx(0.25)),
    ]
    assert [(r["timesteps"], r["seeds"], r["approx_kl"]) for r in means["b"]] == [(384, 2, 2.0), (512, 1, 4.0)]
    assert list(means["b"][0]) == [*INDEX, "seeds", "approx_kl", "explained_variance"]


def test_seed_means_reads_train_ppos_files_and_names_a_missing_one(tmp_path):
    from pcrl.atomic import write_tsv
    from pcrl.errors import DataError

    for seed, kl in ((0, 0.1), (1, 0.3)):
        write_tsv(tmp_path / f"seed{seed}" / "sparse_diagnostics.tsv", [row("sparse", 128, kl, 0.5)])
    means = seed_means(tmp_path, ["sparse"], [0, 1])
    assert means["sparse"][0]["approx_kl"] == pytest.approx(0.2) and means["sparse"][0]["seeds"] == 2
    with pytest.raises(DataError, match="seed2/sparse_diagnostics.tsv: file not found"):
        seed_means(tmp_path, ["sparse"], [0, 2])


def test_figure_has_a_panel_per_diagnostic(tmp_path):
    from pcrl.atomic import write_tsv
    from pcrl.reporting.plotting import plot_diagnostics

    for learner in ("sparse", "cluster_to_cluster", "cluster_to_goal"):
        write_tsv(tmp_path / f"{learner}.tsv", [row(learner, s, 0.01 * s, 0.5) for s in (128, 256)])
    learners = {}
    for scheme in ("sparse", "cluster"):
        learners |= {f.stem: (scheme, as_columns(read_diagnostics(f))) for f in learner_files(tmp_path, scheme)}
    assert list(learners) == ["sparse", "cluster_to_cluster", "cluster_to_goal"]
    plot_diagnostics(learners, PANELS, "toy", tmp_path / "d.png", {"sparse": "#7f7f7f"})
    assert (tmp_path / "d.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
