"""AntMaze in the pipeline: its params block, the walker a stage needs, exploration, distances, rewards."""

import numpy as np
import pytest
from conftest import ROOT
from test_stages import PARAMS, assert_one_line_error, params_with, run

from pcrl.analysis.geometry import goal_profile, state_pairs
from pcrl.data.exploration import random_exploration
from pcrl.envs import make_env, walker_for
from pcrl.errors import ConfigError, DataError
from pcrl.params import load_params
from pcrl.rl.rewards.raw import raw_distance_reward

ANTMAZE = load_params(ROOT / "params.yaml").envs["antmaze"]


@pytest.mark.parametrize(
    ("changes", "fragments"),
    [
        ({"envs__antmaze__task__maze": "#####\n#S..#\n#...#\n#####\n"}, ("envs.antmaze.task", "goal")),
        ({"envs__antmaze__task__maze": "#####\n#...#\n#G..#\n#####\n"}, ("envs.antmaze.task", "start cell")),
        ({"envs__antmaze__task__thin_walls": [[[0.0, 1.0]]]}, ("envs.antmaze.task.thin_walls",)),
        ({"envs__antmaze__walker__timesteps": -5}, ("envs.antmaze.walker.timesteps", "greater than 0")),
        ({"envs__umaze__walker": {"timesteps": 10}},
         ("envs.umaze", "walker: kind 'gridworld' has no walker; set it to null")),  # fmt: skip
    ],
)
def test_bad_antmaze_params_are_one_line_naming_the_key(tmp_path, changes, fragments):
    params = params_with(tmp_path, env="antmaze", **changes)
    with pytest.raises(ConfigError) as err:
        load_params(params)
    assert all(f in str(err.value) for f in fragments), str(err.value)
    assert "\n" not in str(err.value)


def test_an_antmaze_stage_without_its_walker_fails_in_one_line(tmp_path):
    params = params_with(tmp_path, env="antmaze")
    out = tmp_path / "data"
    args = ["stages.collect", "--params", str(params), "--out", str(out), "--metrics", str(out / "c.json")]
    assert_one_line_error(run(*args, cwd=ROOT), "--walker")
    missing = tmp_path / "walker"
    assert_one_line_error(run(*args, "--walker", str(missing), cwd=ROOT), "walker.pt", "not found")
    missing.mkdir()
    (missing / "walker.pt").write_bytes(b"PK\x03\x04 not a walker")
    assert_one_line_error(run(*args, "--walker", str(missing), cwd=ROOT), "walker.pt", "damaged")
    assert not out.exists()


def test_walker_for_is_none_for_envs_without_one(tmp_path):
    assert walker_for(load_params(ROOT / "params.yaml").envs["umaze"], None) is None
    with pytest.raises(ConfigError, match="--walker"):
        walker_for(ANTMAZE, None)
    (tmp_path / "none.json").write_text('{"walker": null}')
    with pytest.raises(DataError, match="holds no walker"):
        walker_for(ANTMAZE, tmp_path)


def test_an_antmaze_without_a_walker_can_be_asked_but_not_stepped():
    env = make_env(ANTMAZE)
    obs, info = env.reset(seed=0)
    assert obs.shape == (107,) and {"x", "y", "is_success"} <= set(info)
    assert env.goal_distance(obs[None])[0] > 20.0  # the start is across the thin wall from the goal
    with pytest.raises(RuntimeError, match="without a walker"):
        env.step(np.array([1.0, 0.0]))


def test_exploration_holds_each_random_action_for_hold_steps():
    class Recorder:
        def __init__(self):
            self.actions = []
            self.n_rows = 0

        def add(self, episode, t, obs, action, *rest):
            self.actions.append(np.array(action))
            self.n_rows += 1

    still = lambda states, commands: np.zeros((len(states), 8))  # noqa: E731
    env = make_env(ANTMAZE, still, max_steps=12, goal_terminates=False, low_level_steps=1)
    writer = Recorder()
    random_exploration(
        env, writer, trajectories=1, steps=12, seed=0, ground_truth=lambda i: {}, progress=False, hold_steps=4
    )
    actions = np.stack(writer.actions)
    for block in range(3):
        assert (actions[block * 4 : block * 4 + 4] == actions[block * 4]).all()
    assert len({tuple(a) for a in actions}) == 3


def test_state_pairs_measure_the_path_around_the_thin_wall():
    geometry = make_env(ANTMAZE).geometry
    xy = np.array([[0.0, 0.0], [0.0, 8.0], [16.0, 8.0]])  # goal, across the thin wall, far corner
    obs = np.zeros((3, 5))
    pairs = state_pairs(obs, xy, geometry.path_distance, lambda s: s[:, :2] * 0, n_pairs=50, seed=0)
    across = pairs.first + pairs.second == 1  # the goal and the start cell, 8 m apart in a straight line
    assert across.any()
    assert (pairs.euclidean[across] == pytest.approx(8.0)) and (pairs.path[across] > 24.0).all()


def test_goal_profile_averages_each_band_and_shows_a_dip():
    to_goal = np.array([0.0, 1.0, 2.0, 9.0, 10.0, 10.0])  # nothing in the bands of 4-8
    latent = np.array([0.1, 0.3, 0.5, 2.0, 1.0, 1.0])  # rising, then lower again far away
    profile = goal_profile(to_goal, latent, bands=5)
    assert [(b["from"], b["to"], b["states"]) for b in profile] == [(0, 2, 2), (2, 4, 1), (8, 10, 3)]
    assert [b["latent_mean"] for b in profile] == pytest.approx([0.2, 0.5, 4 / 3])
    assert profile[0]["latent_std"] == pytest.approx(0.1)


def test_antmaze_raw_reward_adds_the_sparse_goal_reward():
    env = make_env(ANTMAZE)
    goal = env.goal_states(np.zeros((1, 107), np.float32))[:, 0]
    reward = raw_distance_reward(env)
    assert reward(goal, np.zeros((1, 2)), goal)[0] == pytest.approx(1.0)  # at s_g, inside the goal square
    away = goal.copy()
    away[0, :2] = (16.0, 8.0)
    assert reward(away, np.zeros((1, 2)), away)[0] == pytest.approx(-(256.0 + 64.0))


def test_shipped_antmaze_block_has_the_papers_settings():
    a = PARAMS["envs"]["antmaze"]
    assert a["task"]["max_steps"] == 600 and a["task"]["goal_size"] == 2.0  # Table A.1, Appendix A.1
    assert (a["collect"]["trajectories"], a["collect"]["steps"]) == (500, 1000)  # Table A.2
    assert (a["cpc"]["context_length"], a["cpc"]["predict_length"], a["cpc"]["epochs"]) == (30, 30, 5)
    assert a["ppo"]["schemes"] == ["sparse", "hand", "raw", "embedding", "potential", "oracle"]
