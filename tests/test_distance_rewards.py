"""The dense reward schemes of the control envs, and the batched VecEnv wrapper that applies them."""

import numpy as np
import pytest
import torch
from stable_baselines3.common.vec_env import DummyVecEnv

from pcrl.config import CpcConfig
from pcrl.cpc import CPC
from pcrl.envs import HalfCheetah, Pendulum, Reacher
from pcrl.rewards.embedding import embedding_distance_reward
from pcrl.rewards.raw import raw_distance_reward
from pcrl.rewards.shaped import ShapedReward

TASKS = {"pendulum": Pendulum, "reacher": Reacher, "halfcheetah": HalfCheetah}


def scheme_reward(scheme: str, env, cpc):
    """The transition reward each dense scheme's run trains on."""
    return {
        "hand": lambda: env.hand_reward,
        "raw": lambda: raw_distance_reward(env),
        "embedding": lambda: embedding_distance_reward(env, cpc),
    }[scheme]()


def encoder(obs_dim: int, seed: int = 0) -> CPC:
    torch.manual_seed(seed)
    cfg = CpcConfig(hidden_dim=16, embedding_dim=8, context_dim=8, context_length=2, predict_length=2)
    return CPC((obs_dim,), cfg)


def rewards_of(task, scheme: str):
    env = task()
    cpc = encoder(env.observation_space.shape[0]) if scheme == "embedding" else None
    return env, scheme_reward(scheme, env, cpc)


def roll(venv, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    venv.seed(7)
    venv.reset()
    rewards, dones = [], []
    for a in actions:
        _, r, d, _ = venv.step(a)
        rewards.append(r)
        dones.append(d)
    return np.array(rewards), np.array(dones)


@pytest.mark.parametrize("scheme", ["hand", "raw", "embedding"])
@pytest.mark.parametrize("kind", list(TASKS))
def test_batched_rewards_equal_unbatched(kind, scheme):
    """Four envs shaped in one batch get the rewards each would get alone (episodes end inside
    the run, so the terminal observation path is covered too)."""
    task = TASKS[kind]
    make = lambda: task(max_steps=6)  # noqa: E731
    env, reward_fn = rewards_of(task, scheme)
    n, steps = 4, 14
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, n, env.action_space.shape[0])).astype(np.float32)
    batched, dones = roll(ShapedReward(DummyVecEnv([make] * n), reward_fn), actions)
    assert dones.any()
    for i in range(n):
        single = ShapedReward(DummyVecEnv([make]), reward_fn)
        single.seed(7 + i)  # DummyVecEnv seeds env i with seed + i
        single.reset()
        alone = [single.step(actions[t, i : i + 1])[1][0] for t in range(steps)]
        np.testing.assert_allclose(batched[:, i], alone, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("kind", list(TASKS))
def test_wrapper_rewards_follow_the_formulas(kind):
    """Rewards from the wrapper are the scheme formulas applied to (s_t, a_t, s_{t+1})."""
    task = TASKS[kind]
    env = task()
    cpc = encoder(env.observation_space.shape[0])
    for scheme in ("hand", "raw", "embedding"):
        fn = scheme_reward(scheme, env, cpc)
        venv = ShapedReward(DummyVecEnv([task]), fn)
        venv.seed(1)
        obs = venv.reset()
        action = np.full((1, env.action_space.shape[0]), 0.5, np.float32)
        next_obs, reward, _, _ = venv.step(action)
        goals = env.goal_states(next_obs)[0]  # (G, D): the nearest goal state counts
        if scheme == "hand":
            expected = env.hand_reward(obs, action, next_obs)
        elif scheme == "raw":
            expected = [-((next_obs[0] - goals) ** 2).sum(axis=1).min()]
        else:
            with torch.no_grad():
                z, z_g = cpc.embed(torch.from_numpy(next_obs)), cpc.embed(torch.from_numpy(goals))
            expected = [-((z - z_g) ** 2).sum(dim=1).min().item() + env.action_penalty(action)[0]]
        np.testing.assert_allclose(reward, expected, rtol=1e-5, atol=1e-6)


def test_shaped_reward_uses_the_terminal_observation_not_the_reset_one():
    seen = []

    def record(obs, action, next_obs):
        seen.append(next_obs.copy())
        return np.zeros(len(obs))

    venv = ShapedReward(DummyVecEnv([lambda: Pendulum(max_steps=2)]), record)
    venv.seed(0)
    venv.reset()
    venv.step(np.zeros((1, 1)))
    reset_obs, _, done, infos = venv.step(np.zeros((1, 1)))
    assert done[0]
    np.testing.assert_array_equal(seen[-1][0], infos[0]["terminal_observation"])
    assert not np.array_equal(seen[-1][0], reset_obs[0])


def test_embedding_reward_is_zero_at_the_goal_and_negative_elsewhere():
    env = Pendulum()
    fn = embedding_distance_reward(env, encoder(3))
    goal = env.goal_states(np.zeros((1, 3), np.float32))[:, 0]
    away = np.array([[-1.0, 0.0, 3.0]], np.float32)
    assert fn(goal, np.zeros((1, 1)), goal)[0] == pytest.approx(0.0, abs=1e-6)
    assert fn(goal, np.zeros((1, 1)), away)[0] < 0


def test_raw_reward_is_minus_squared_distance_to_the_goal():
    env = Pendulum()
    obs = np.array([[-1.0, 0.0, 2.0]], np.float32)
    assert raw_distance_reward(env)(obs, np.zeros((1, 1)), obs)[0] == pytest.approx(-(4.0 + 4.0))


def test_step_before_reset_is_refused():
    venv = ShapedReward(DummyVecEnv([Pendulum]), lambda s, a, s2: np.zeros(len(s)))
    with pytest.raises(RuntimeError, match="reset"):
        venv.step(np.zeros((1, 1)))


def test_reacher_rewards_take_the_nearer_of_the_two_arm_poses():
    env = Reacher()
    obs, _ = env.reset(seed=2)
    for pose in env.goal_states(obs[None])[0]:  # at either pose the raw and embedding rewards are 0
        state = pose[None]
        assert raw_distance_reward(env)(state, np.zeros((1, 2)), state)[0] == pytest.approx(0.0, abs=1e-6)
        fn = embedding_distance_reward(env, encoder(10))
        assert fn(state, np.zeros((1, 2)), state)[0] == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("normalize", [True, False])
@pytest.mark.parametrize("encoder_kind", ["mlp", "conv"])
def test_frozen_embedding_is_bit_identical_to_cpc_embed(normalize, encoder_kind):
    from pcrl.rewards.embedding import frozen_embedding

    torch.manual_seed(3)
    cfg = CpcConfig(encoder=encoder_kind, hidden_dim=64, embedding_dim=64, normalize_embedding=normalize,
                    context_dim=8, context_length=2, predict_length=2)  # fmt: skip
    cpc = CPC((18,), cfg)
    cpc.obs_mean.normal_()
    cpc.obs_scale.uniform_(0.1, 3.0)
    states = torch.randn(16, 18) * 4
    with torch.no_grad():
        expected = cpc.embed(states)
    with torch.inference_mode():
        assert torch.equal(frozen_embedding(cpc)(states), expected)
