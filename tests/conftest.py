"""Shared fixtures: a tiny maze, its config, and a small trajectory data set."""

from __future__ import annotations

from pathlib import Path

import pytest

from pcrl.config import CollectConfig, CpcConfig, EnvConfig, GridWorldConfig, GridWorldEnv, PpoConfig
from pcrl.data import write_trajectories
from pcrl.envs import ground_truth, make_env, step_schema
from pcrl.exploration import random_exploration

ROOT = Path(__file__).resolve().parents[1]

TINY_MAZE = """
#######
#.....#
#.###.#
#.#G..#
#######
"""


@pytest.fixture
def tiny_cfg() -> EnvConfig:
    return GridWorldEnv(
        kind="gridworld",
        seed=3,
        task=GridWorldConfig(maze=TINY_MAZE, max_steps=20),
        collect=CollectConfig(trajectories=12, steps=25),
        cpc=CpcConfig(hidden_dim=16, embedding_dim=8, context_dim=16, context_length=4, predict_length=3,
                      epochs=1, batch_size=8),  # fmt: skip
        ppo=PpoConfig(schemes=["sparse", "cluster"], timesteps=512, eval_every=256, eval_episodes=5, n_envs=2,
                      n_steps=64, batch_size=64, n_epochs=2, workers=1),  # fmt: skip
    )


def collect_to(cfg: EnvConfig, folder: Path) -> tuple[Path, Path]:
    """Collects ``cfg``'s exploration data into ``folder``; returns (parquet, mcap)."""
    parquet, mcap = folder / "t.parquet", folder / "t.mcap"
    env = make_env(cfg, max_steps=cfg.collect.steps, goal_terminates=False)
    with write_trajectories(parquet, mcap, step_schema(cfg), {"env": "tiny"}) as writer:
        random_exploration(
            env, writer, cfg.collect.trajectories, cfg.collect.steps, cfg.seed, ground_truth(cfg), progress=False
        )
    return parquet, mcap


@pytest.fixture
def tiny_data(tiny_cfg: EnvConfig, tmp_path: Path) -> tuple[Path, Path]:
    return collect_to(tiny_cfg, tmp_path)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The end-to-end pipeline first. ``make test`` runs the suite on two pytest-xdist workers, the
    file of each module fixture on one worker (its ``xdist_group``); the pipeline's is the longest
    (half the suite), so it starts at once on one worker while the other takes all the rest."""
    items.sort(key=lambda item: item.path.name != "test_pipeline.py")
