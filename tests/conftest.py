"""Shared fixtures: a tiny maze, its config, and a small trajectory data set."""

from __future__ import annotations

import functools
import importlib.util
from pathlib import Path
from typing import Any, TypeVar

import pytest
import yaml
from pydantic import BaseModel

from pcrl.config import (
    CpcConfig,
    ExploreConfig,
    GeodesicConfig,
    PpoConfig,
    StatisticsConfig,
    TemporalConfig,
    WalkerSettings,
)
from pcrl.data.exploration import random_exploration
from pcrl.data.trajectories import write_trajectories
from pcrl.envs import EnvConfig, ground_truth, make_env, step_schema
from pcrl.envs.gridworld import GridWorldEnv, GridWorldTask
from pcrl.envs.pendulum import PendulumEnv
from pcrl.envs.reacher import ReacherEnv, ReacherTask
from pcrl.params import load_params

ROOT = Path(__file__).resolve().parents[1]
needs_ray = pytest.mark.skipif(
    importlib.util.find_spec("ray") is None, reason="Ray is not installed (pip install '.[ray]'; .ci/run installs it)"
)
"""For the tests of the optional Ray backend: ``make test`` runs without it, ``.ci/run`` installs it."""
TEST_ENV = "umaze"
"""The env the tests' params are on, whatever env the workspace's params.yaml was switched to
(``dvc exp run -S env=four_rooms`` writes it there)."""


def shipped_params() -> dict[str, Any]:
    """The workspace's params.yaml as a dict, on :data:`TEST_ENV`."""
    return {**yaml.safe_load((ROOT / "params.yaml").read_text()), "env": TEST_ENV}

Model = TypeVar("Model", bound=BaseModel)


@functools.cache
def _shipped() -> dict[type, BaseModel]:
    params = load_params(ROOT / "params.yaml")
    umaze, pendulum = params.envs["umaze"], params.envs["pendulum"]
    temporal = {"method": "temporal", "dimensions": 16, "fit_steps": 60000, "batch_size": 512, "learning_rate": 3e-4,
                "discount": 0.99, "expectile": 0.9, "future_goals": 0.625, "target_rate": 0.005}  # fmt: skip
    return {
        CpcConfig: umaze.cpc.model_copy(update={"geodesic": None}),  # the paper's CPC
        ExploreConfig: umaze.collect,
        PpoConfig: umaze.ppo,
        StatisticsConfig: params.statistics,
        GeodesicConfig: umaze.cpc.geodesic,
        TemporalConfig: TemporalConfig.model_validate(temporal),  # no shipped env uses it
        WalkerSettings: params.envs["antmaze"].walker,
        ReacherTask: params.envs["reacher"].task,
        ReacherEnv: params.envs["reacher"],
        PendulumEnv: pendulum,
        GridWorldEnv: umaze,
    }


def shipped(model: type[Model], **changes: Any) -> Model:
    """A ``model`` block as ``params.yaml`` ships it (the schema has no defaults), ``changes`` over it."""
    data = _shipped()[model].model_dump()
    data.update({k: v.model_dump() if isinstance(v, BaseModel) else v for k, v in changes.items()})
    return model.model_validate(data)


TINY_MAZE = """
#######
#.....#
#.###.#
#.#G..#
#######
"""


@pytest.fixture
def tiny_cfg() -> EnvConfig:
    return shipped(GridWorldEnv, 
        kind="gridworld",
        seed=3,
        task=GridWorldTask(maze=TINY_MAZE, max_steps=20, spawn="all"),
        collect=shipped(ExploreConfig, trajectories=12, steps=25),
        cpc=shipped(CpcConfig, hidden_dim=16, embedding_dim=8, context_dim=16, context_length=4, predict_length=3,
                      epochs=1, batch_size=8),  # fmt: skip
        ppo=shipped(PpoConfig, schemes=["sparse", "cluster"], timesteps=512, eval_every=256, eval_episodes=5, n_envs=2,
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
    """The end-to-end files first. ``make test`` runs the suite on two pytest-xdist workers, the
    file of each module fixture on one worker (its ``xdist_group``); the two end-to-end files are
    the longest (a quarter of the suite each), so each starts at once on a worker of its own and
    the rest fills in around them."""
    items.sort(key=lambda item: item.path.name not in ("test_pipeline.py", "test_pipeline_switch.py"))
