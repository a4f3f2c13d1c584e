"""Random exploration: each trajectory from its own seed, the same bytes for any number of workers."""

import functools
from pathlib import Path

import numpy as np
import pytest
from conftest import shipped
from test_antmaze import ENV, geometry

from pcrl.config import ExploreConfig
from pcrl.data.exploration import random_exploration, trajectory_seed
from pcrl.data.trajectories import StepSchema, read_parquet, write_trajectories
from pcrl.envs import EnvConfig, ground_truth, make_env, step_schema
from pcrl.envs.antmaze import KIND as ANTMAZE
from pcrl.envs.antmaze import AntMaze
from pcrl.envs.kind import StepMany
from pcrl.walker import STATE_DIM


def explorer(cfg: EnvConfig) -> object:
    return make_env(cfg, max_steps=cfg.collect.steps, goal_terminates=False)


def tilt(state: np.ndarray, command: np.ndarray) -> np.ndarray:
    """A walker stand-in that sums over a matrix product, as the real one does, so that its rows'
    last bits depend on the batch (what ``lockstep`` fixes)."""
    weights = np.cos(np.arange(STATE_DIM * 8).reshape(STATE_DIM, 8))
    return np.tanh(state[:, :STATE_DIM] @ weights / 10 + np.sin(command)[:, None])


def toy_antmaze() -> AntMaze:
    return AntMaze(tilt, geometry(), **{**ENV, "low_level_steps": 2, "max_steps": 30}, goal_terminates=False)


def ant_stepper(env: AntMaze) -> StepMany:
    return ANTMAZE.stepper(env.walker)


def collect(folder: Path, make, truth, schema, trajectories: int, **how) -> object:
    """One data set into ``folder``: its table."""
    parquet, mcap = folder / "t.parquet", folder / "t.mcap"
    with write_trajectories(parquet, mcap, schema, {"env": "test"}) as writer:
        random_exploration(make, writer, trajectories, 30, 5, truth, progress=False, hold_steps=3, **how)
    return read_parquet(parquet)


def same(a, b) -> bool:
    columns = ("episode", "t", "obs", "action", "reward", "terminated", "truncated")
    truth = a.truth.keys() == b.truth.keys() and all(np.array_equal(a.truth[k], b.truth[k]) for k in a.truth)
    return truth and all(np.array_equal(getattr(a, c), getattr(b, c)) for c in columns)


def test_trajectory_seeds_differ_by_index_and_data_set_seed():
    seeds = {trajectory_seed(s, i) for s in range(3) for i in range(100)}
    assert len(seeds) == 300


def test_gridworld_walks_are_the_same_bytes_for_any_workers_and_groups(tiny_cfg, tmp_path):
    cfg = tiny_cfg.model_copy(update={"collect": shipped(ExploreConfig, trajectories=7, steps=30)})
    make, truth, schema = functools.partial(explorer, cfg), ground_truth(cfg), step_schema(cfg)
    runs, ways = {}, {"one": {}, "two workers": {"workers": 2}, "groups of 3 on 2": {"lockstep": 3, "workers": 2}}
    for name, how in ways.items():
        (tmp_path / name).mkdir()
        runs[name] = collect(tmp_path / name, make, truth, schema, 7, **how)
    assert same(runs["one"], runs["two workers"]) and same(runs["one"], runs["groups of 3 on 2"])
    # each trajectory depends on its own seed alone: the first 4 of 7 are a data set of 4
    (tmp_path / "four").mkdir()
    four = collect(tmp_path / "four", make, truth, schema, 4)
    first = runs["one"].episode < 4
    assert np.array_equal(runs["one"].obs[first], four.obs) and len(four.obs) < len(runs["one"].obs)


def test_antmaze_groups_step_together_and_workers_do_not_change_the_bytes(tmp_path):
    env = toy_antmaze()
    schema = step_schema_of(env)
    truth = lambda info: {"x": info["x"], "y": info["y"]}  # noqa: E731
    how = {"lockstep": 2, "stepper": ant_stepper}
    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()
    one = collect(tmp_path / "a", toy_antmaze, truth, schema, 5, **how)
    two = collect(tmp_path / "b", toy_antmaze, truth, schema, 5, workers=2, **how)
    assert same(one, two) and len(one.obs) == 5 * 30
    assert len({row.tobytes() for row in one.obs[::30]}) == 5  # five different starts


def step_schema_of(env: AntMaze) -> StepSchema:
    return StepSchema(env.observation_space.shape, 2, {"x": "float32", "y": "float32"})


def test_an_env_instance_cannot_be_shared_out(tiny_cfg, tmp_path):
    with pytest.raises(ValueError, match="lockstep and workers need a function"):
        collect(tmp_path, explorer(tiny_cfg), ground_truth(tiny_cfg), step_schema(tiny_cfg), 3, workers=2)
