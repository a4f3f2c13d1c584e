"""Potential-based shaping (pcrl.rl.rewards.potential): the sum telescopes, standing still earns
nothing, episode ends are the documented ones; the centred policy input; far starts; success by
the start's third of the distance to the goal."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import TINY_MAZE, collect_to, shipped
from stable_baselines3.common.vec_env import DummyVecEnv

from pcrl.config import PpoConfig
from pcrl.envs import make_env, start_bands
from pcrl.envs.gridworld import GridWorld, GridWorldEnv, GridWorldTask, far_cells, mean_observation
from pcrl.envs.kind import band_of
from pcrl.envs.maze import Maze
from pcrl.errors import ConfigError, DataError
from pcrl.rl import rewards
from pcrl.rl.evaluation import evaluate
from pcrl.rl.ppo import PolicyInput, RunSpec, policy_input, train_run
from pcrl.rl.rewards.potential import PotentialShaping, linear_potential

CORRIDOR = Maze.parse("#########\n#......G#\n#########")
"""Cells (1, 1) … (1, 6), the goal at (1, 7): the distance to the goal is 7 - col."""
GAMMA, SCALE = 0.9, 10.0


def corridor_env(max_steps: int = 50, start: tuple[int, int] = (1, 1)) -> GridWorld:
    return GridWorld(CORRIDOR, max_steps=max_steps, spawn_cells=[start])


def true_potential() -> object:
    env = corridor_env()
    return linear_potential(env.goal_distance, float(env.goal_distance(env.every_state()).max()), SCALE)


def shaped_venv(max_steps: int = 50, start: tuple[int, int] = (1, 1)) -> PotentialShaping:
    venv = DummyVecEnv([lambda: corridor_env(max_steps, start)])
    return PotentialShaping(venv, true_potential(), GAMMA, goal_potential=SCALE)


def play(venv: PotentialShaping, actions: list[int]) -> tuple[list[float], list[float], list[bool], list[dict]]:
    obs = venv.reset()
    observations, rewards_, dones, infos = [obs[0]], [], [], []
    for a in actions:
        obs, r, done, info = venv.step(np.array([a]))
        rewards_.append(float(r[0]))
        dones.append(bool(done[0]))
        infos.append(info[0])
        observations.append(info[0]["terminal_observation"] if done[0] else obs[0])
        if done[0]:
            break
    return rewards_, observations, dones, infos


def discounted(values: list[float]) -> float:
    return float(sum(GAMMA**t * v for t, v in enumerate(values)))


def test_potential_is_the_scale_at_the_goal_and_zero_at_the_farthest_cell():
    env = corridor_env()
    phi = true_potential()(env.every_state())
    distance = env.goal_distance(env.every_state())
    assert phi[distance == 0] == pytest.approx(SCALE) and phi[distance == distance.max()] == pytest.approx(0.0)
    assert (np.diff(phi[np.argsort(distance)]) < 0).all()  # falls with every move away from the goal


def test_shaping_telescopes_over_a_truncated_episode():
    """Σ γ^t F_t = γ^T Φ(s_T) − Φ(s_0) for a wandering episode cut by the time limit (sparse reward 0)."""
    venv = shaped_venv(max_steps=12)
    actions = [1, 1, 3, 0, 1, 1, 2, 3, 1, 1, 3, 1]  # never reaches the goal in 12 steps
    shaped, observations, dones, infos = play(venv, actions)
    assert dones[-1] and infos[-1]["TimeLimit.truncated"] and not infos[-1]["is_success"]
    phi = true_potential()(np.stack(observations))
    assert discounted(shaped) == pytest.approx(GAMMA ** len(shaped) * phi[-1] - phi[0])


def test_shaping_telescopes_to_a_multiple_of_the_sparse_return_at_the_goal():
    """A terminated episode that reached the goal: Σ γ^t r'_t = (1 + γ·scale)·R_sparse − Φ(s_0)."""
    venv = shaped_venv()
    shaped, observations, dones, infos = play(venv, [1, 3, 1, 1, 1, 1, 1, 1, 1])
    assert dones[-1] and infos[-1]["is_success"] and not infos[-1]["TimeLimit.truncated"]
    sparse = discounted([info["sparse_reward"] for info in infos])
    phi0 = true_potential()(observations[0][None])[0]
    assert discounted(shaped) == pytest.approx((1 + GAMMA * SCALE) * sparse - phi0)


def test_standing_still_earns_no_shaping_reward():
    """Moves into a wall, anywhere in the maze: every step pays (γ − 1)·Φ ≤ 0, never more."""
    for start in [(1, c) for c in range(1, 7)]:
        venv = shaped_venv(max_steps=6, start=start)
        shaped, observations, _, _ = play(venv, [0] * 6)  # up: always a wall here
        phi = true_potential()(np.stack(observations[:1]))[0]
        assert all(r <= 0 for r in shaped)
        assert shaped == pytest.approx([(GAMMA - 1) * phi] * 6)


def test_terminal_potential_is_the_goals_on_success_and_zero_on_another_termination():
    venv = shaped_venv(start=(1, 6))
    obs = venv.reset()
    _, reward, done, info = venv.step(np.array([1]))
    phi0 = true_potential()(obs)[0]
    assert done[0] and info[0]["is_success"]
    assert float(reward[0]) == pytest.approx(1.0 + GAMMA * SCALE - phi0)

    class Fails(GridWorld):  # an episode that terminates without success (a robot that fell)
        def step(self, action):
            obs, _, _, _, info = super().step(action)
            return obs, 0.0, True, False, {**info, "is_success": False}

    venv = DummyVecEnv([lambda: Fails(CORRIDOR, spawn_cells=[(1, 3)])])
    failing = PotentialShaping(venv, true_potential(), GAMMA, SCALE)
    obs = failing.reset()
    _, reward, done, _ = failing.step(np.array([1]))
    assert done[0] and float(reward[0]) == pytest.approx(0.0 - true_potential()(obs)[0])


def test_after_an_auto_reset_the_next_step_starts_from_the_new_episodes_potential():
    venv = shaped_venv(start=(1, 6))
    venv.reset()
    _, _, done, _ = venv.step(np.array([1]))  # the goal: SB3 resets the env to (1, 6) at once
    assert done[0]
    _, reward, _, _ = venv.step(np.array([3]))  # (1, 6) -> (1, 5)
    phi = true_potential()(corridor_env().every_state())
    index = {tuple(map(int, c)): i for i, c in enumerate(CORRIDOR.free_cells)}
    assert float(reward[0]) == pytest.approx(GAMMA * phi[index[(1, 5)]] - phi[index[(1, 6)]])


def test_a_distance_that_is_zero_everywhere_is_refused():
    with pytest.raises(DataError, match="no potential to shape with"):
        linear_potential(lambda obs: np.zeros(len(obs)), 0.0, SCALE)


# The policy's input ----------------------------------------------------------------------------
def test_centred_input_zeroes_the_constant_layers_and_keeps_the_agent():
    cfg = shipped(GridWorldEnv, task=GridWorldTask(maze=TINY_MAZE, max_steps=20, spawn="all"),
                  ppo=shipped(PpoConfig, input="centred"))  # fmt: skip
    inputs = policy_input(cfg, cfg.ppo)
    env = make_env(cfg)
    x = inputs(env.every_state())
    assert np.abs(x[..., :2]).max() == 0.0  # walls and goal: the same in every state
    agent = x[..., 2].reshape(len(x), -1)
    flat_cells = np.ravel_multi_index(tuple(env.maze.free_cells.T), env.maze.shape)
    assert (agent.argmax(axis=1) == flat_cells).all()
    assert x.mean(axis=0) == pytest.approx(np.zeros_like(x[0]), abs=1e-6)
    assert policy_input(cfg, shipped(PpoConfig, input="observation")) is None
    np.testing.assert_allclose(mean_observation(env.maze), env.every_state().mean(axis=0))


def test_policy_input_maps_the_final_observation_too():
    cfg = shipped(GridWorldEnv, task=GridWorldTask(maze=TINY_MAZE, max_steps=2, spawn="all"),
                  ppo=shipped(PpoConfig, input="centred"))  # fmt: skip
    inputs = policy_input(cfg, cfg.ppo)
    venv = PolicyInput(DummyVecEnv([lambda: make_env(cfg)]), inputs)
    venv.seed(0)
    venv.reset()
    venv.step(np.array([0]))
    _, _, done, info = venv.step(np.array([0]))
    assert done[0] and np.abs(info[0]["terminal_observation"][..., :2]).max() == 0.0


def test_centred_input_on_a_control_kind_is_a_params_error():
    from pcrl.envs.pendulum import PendulumEnv

    cfg = shipped(PendulumEnv)
    cfg = cfg.model_copy(update={"ppo": cfg.ppo.model_copy(update={"input": "centred"})})
    with pytest.raises(ConfigError, match=r"envs\.pendulum\.ppo\.input: centred is for maze kinds"):
        rewards.check_schemes("pendulum", cfg)


def test_the_greedy_policy_sees_the_input_it_was_trained_on(tiny_cfg):
    """A run under ``centred`` acts in evaluation on centred observations: a policy that saw raw ones
    would not give the curve the run recorded (checked by replaying the final policy by hand)."""
    cfg = tiny_cfg.model_copy(update={"ppo": tiny_cfg.ppo.model_copy(update={"input": "centred"})})
    spec = RunSpec(cfg, cfg.ppo, "sparse", 0, progress=False)
    result = train_run(spec)
    import io

    from stable_baselines3 import PPO

    model = PPO.load(io.BytesIO(result.policies["sparse"]), device="cpu")
    inputs = policy_input(cfg, cfg.ppo)
    from pcrl.rl.ppo import EVAL_SEED

    def act(obs, infos):
        return model.predict(inputs(obs), deterministic=True)[0]

    replay = evaluate(act, lambda: make_env(cfg), cfg.ppo.eval_episodes, EVAL_SEED, bands=start_bands(cfg))
    assert replay.success_rate == result.final["success_rate"]
    assert replay.mean_steps == result.final["mean_steps"]


# Far starts and start bands --------------------------------------------------------------------
def test_far_starts_are_the_far_third_of_the_path_distance():
    maze = Maze.parse(TINY_MAZE)
    to_goal = maze.path_lengths()[maze.index[maze.goal]]
    far = far_cells(maze)
    largest = to_goal.max()
    assert far and all(to_goal[maze.index[c]] > 2 * largest / 3 for c in far)
    assert len(far) == int((to_goal > 2 * largest / 3).sum())
    cfg = shipped(GridWorldEnv, task=GridWorldTask(maze=TINY_MAZE, max_steps=20, spawn="far"))
    env = make_env(cfg)
    assert {env.reset(seed=s)[1]["cell"] for s in range(200)} == set(far)
    explore = make_env(cfg, **{"spawn": "all"})
    assert len({explore.reset(seed=s)[1]["cell"] for s in range(400)}) == maze.n_free - 1


def test_bands_split_the_largest_distance_in_thirds():
    assert band_of(np.array([0, 1, 2, 3, 4, 5, 6]), 6).tolist() == [0, 0, 0, 1, 1, 2, 2]
    cfg = shipped(GridWorldEnv, task=GridWorldTask(maze=TINY_MAZE, max_steps=20, spawn="all"))
    names, band = start_bands(cfg)
    env = make_env(cfg)
    states = env.every_state()
    d = env.goal_distance(states)
    assert names == ("near", "middle", "far")
    assert (band(states) == band_of(d, d.max())).all() and set(band(states)) == {0, 1, 2}


def test_evaluation_counts_success_per_start_band():
    """In the corridor (distance 7 − col, largest 6) a policy that moves right from column 4 on and
    left before it reaches the goal from the near third only, from half the middle one's cells."""
    maze = "#########\n#......G#\n#########"
    cfg = shipped(GridWorldEnv, task=GridWorldTask(maze=maze, max_steps=20, spawn="all"))
    env = make_env(cfg)

    def act(obs, infos):
        return np.where(CORRIDOR.free_cells[env.cells_of(obs)][:, 1] >= 4, 1, 3)

    ev = evaluate(act, lambda: make_env(cfg), 60, 0, bands=start_bands(cfg))
    assert ev.by_start["near"] == 1.0 and ev.by_start["far"] == 0.0 and 0.0 < ev.by_start["middle"] < 1.0
    row = ev.as_dict()
    assert [row[f"success_{b}"] for b in ("near", "middle", "far")] == list(ev.by_start.values())


def test_a_start_band_no_episode_started_in_is_none():
    cfg = shipped(GridWorldEnv, task=GridWorldTask(maze=TINY_MAZE, max_steps=20, spawn="far"))
    def stay(obs, infos):
        return np.zeros(len(obs), dtype=int)

    ev = evaluate(stay, lambda: make_env(cfg), 10, 0, bands=start_bands(cfg))
    assert ev.by_start["near"] is None and ev.by_start["middle"] is None and ev.by_start["far"] == 0.0


def test_summary_and_headline_give_success_by_start_third():
    from pathlib import Path

    from pcrl.analysis.summary import headline, summarize
    from pcrl.config import StatisticsConfig

    cfg = shipped(StatisticsConfig, resamples=200)

    def item(scheme: str, seed: int, far: list[float], near: list[float] | None) -> tuple:
        curve = {"timesteps": np.array([0.0, 10.0, 20.0]), "success_rate": np.array(far), "success_far": np.array(far),
                 "success_near": np.array(near if near is not None else [np.nan] * 3)}  # fmt: skip
        final = {"success_rate": far[-1], "sparse_return": far[-1], "mean_steps": 5.0, "steps_to_goal": None}
        return Path(f"seed{seed}/{scheme}.json"), {"scheme": scheme, "seed": seed, "final": final}, curve

    runs = {
        "sparse": [item("sparse", s, [0.0, 0.0, 0.1 * s], None) for s in range(3)],
        "potential": [item("potential", s, [0.0, 0.5, 0.9], None) for s in range(3)],
    }
    summary = summarize(runs, cfg)
    far = summary["potential"]["by_start"]["far"]
    assert far["success_rate"]["mean"]["estimate"] == pytest.approx(0.9)
    assert far["success_auc"]["mean"]["estimate"] == pytest.approx(0.475)
    assert far["improvement"]["success_rate"]["estimate"] == 1.0
    assert summary["sparse"]["by_start"]["far"]["improvement"] is None
    assert "near" not in summary["potential"]["by_start"]  # no episode started near: no band
    distance = {"latent": {"spearman": 1.0}, "euclidean": {"spearman": 0.5},
                "order": {"latent": {"fraction_right": 1.0}, "euclidean": {"fraction_right": 0.5}}}  # fmt: skip
    top = headline(summary, {"accuracy_mean": 0.4}, distance)
    assert top["success_far"] == {"sparse": pytest.approx(0.1), "potential": 0.9}
    assert top["success_far_ci"]["potential"] == {"low": 0.9, "high": 0.9}


@pytest.mark.parametrize("scheme", ["oracle", "cluster_potential"])
def test_a_potential_scheme_trains_on_a_maze(tiny_cfg, scheme):
    from pcrl.rl.ppo import Clusters

    maze = Maze.parse(TINY_MAZE)
    table = {"cells": [[int(r), int(c), int(c >= 3)] for r, c in maze.free_cells], "goal_cluster": 1}
    import json
    import tempfile

    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(table, f)
    cfg = tiny_cfg.model_copy(update={"ppo": tiny_cfg.ppo.model_copy(update={"schemes": [scheme]})})
    result = train_run(RunSpec(cfg, cfg.ppo, scheme, 0, clusters=Clusters.read(f.name, maze), progress=False))
    assert [row["timesteps"] for row in result.curve] == [0, 256, 512]
    assert {"success_near", "success_middle", "success_far"} <= set(result.final)


@pytest.mark.parametrize("scheme", ["oracle", "raw_potential"])
def test_a_potential_scheme_trains_on_a_control_env(scheme, tmp_path):
    from pcrl.envs.pendulum import PendulumEnv

    cfg = shipped(PendulumEnv)
    ppo = cfg.ppo.model_copy(update={"schemes": [scheme], "timesteps": 256, "eval_every": 128, "eval_episodes": 2,
                                     "n_envs": 2, "n_steps": 64, "batch_size": 64, "n_epochs": 1})  # fmt: skip
    collect = cfg.collect.model_copy(update={"trajectories": 4, "steps": 50})
    cfg = cfg.model_copy(update={"ppo": ppo, "collect": collect})
    walks, _ = collect_to(cfg, tmp_path)  # Φ's range comes from the walks on a control env
    result = train_run(RunSpec(cfg, ppo, scheme, 0, walks=walks, progress=False))
    assert [row["timesteps"] for row in result.curve] == [0, 128, 256]
    assert "success_far" not in result.final  # a control env has no start bands
