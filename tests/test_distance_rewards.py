"""The dense reward schemes of the control envs, and the batched VecEnv wrapper that applies them."""

import numpy as np
import pytest
import torch
from conftest import ROOT, shipped
from stable_baselines3.common.vec_env import DummyVecEnv

from pcrl.config import CpcConfig, GeodesicConfig, TemporalConfig
from pcrl.envs.halfcheetah import HalfCheetah
from pcrl.envs.pendulum import Pendulum
from pcrl.envs.reacher import Reacher
from pcrl.representation.cpc import CPC
from pcrl.rl.rewards.embedding import embedding_distance_reward
from pcrl.rl.rewards.raw import raw_distance_reward
from pcrl.rl.rewards.shaped import ShapedReward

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
    cfg = shipped(CpcConfig, hidden_dim=16, embedding_dim=8, context_dim=8, context_length=2, predict_length=2)
    return CPC((obs_dim,), cfg)


# Appendix A.3's hand-shaped rewards at the tasks' default constants, written out here from the raw
# observations (not through the envs' own methods, which the wrapper itself calls).
HAND = {
    "pendulum": lambda s, a, s2: -(np.arctan2(s2[1], s2[0]) ** 2 + 0.1 * abs(s2[2]) + 0.001 * np.linalg.norm(a)),
    "reacher": lambda s, a, s2: -(np.linalg.norm(s2[8:10]) + 0.1 * np.linalg.norm(a)),
    "halfcheetah": lambda s, a, s2: (s2[0] - s[0]) - 0.01 * np.linalg.norm(a),
}
CONTROL_PENALTY = {"pendulum": 0.0, "reacher": 0.0, "halfcheetah": 0.01}
"""The embedding scheme's ``-α‖a‖`` (HalfCheetah's control cost; none elsewhere)."""


def expected_reward(kind: str, scheme: str, cpc: CPC, s: np.ndarray, a: np.ndarray, s2: np.ndarray) -> float:
    """The scheme's reward of one transition ``s, a -> s2``, from the formulas of the paper."""
    if scheme == "hand":
        return float(HAND[kind](s, a, s2))
    goals = TASKS[kind]().goal_states(s2[None])[0]  # (G, D): the nearest goal state counts
    if scheme == "raw":
        return float(-((s2 - goals) ** 2).sum(axis=1).min())
    with torch.no_grad():
        z, z_goal = cpc.embed(torch.from_numpy(s2[None])), cpc.embed(torch.from_numpy(goals))
    return float(-((z - z_goal) ** 2).sum(dim=1).min()) - CONTROL_PENALTY[kind] * float(np.linalg.norm(a))


def transitions(make, seed: int, actions: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, bool]]:
    """``(s_t, a_t, s_{t+1}, episode ended)`` of one plain Gymnasium env stepped with ``actions``,
    reset (unseeded, as a VecEnv does) whenever an episode ends: ``s_{t+1}`` is what the env
    itself returned, the episode's true last state."""
    env = make()
    s, _ = env.reset(seed=seed)
    out = []
    for a in actions:
        s2, _, terminated, truncated, _ = env.step(a)
        out.append((s, a, s2, terminated or truncated))
        s = env.reset()[0] if terminated or truncated else s2
    return out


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
def test_wrapper_rewards_are_the_formulas_on_each_envs_own_transitions(kind, scheme):
    """Four envs shaped in one batch get the scheme's formula applied to each env's own transitions,
    recomputed here from plain single-env rollouts. Episodes end inside the run: the step that ends
    one is scored on its true last state, and the next one starts from the reset state."""
    task = TASKS[kind]
    make = lambda: task(max_steps=6)  # noqa: E731
    cpc = encoder(task().observation_space.shape[0])
    n, steps = 4, 14
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, n, task().action_space.shape[0])).astype(np.float32)
    batched, dones = roll(ShapedReward(DummyVecEnv([make] * n), scheme_reward(scheme, task(), cpc)), actions)
    assert dones.sum() >= n  # every env ended an episode mid-rollout
    for i in range(n):
        own = transitions(make, 7 + i, actions[:, i])  # DummyVecEnv seeds env i with seed + i
        assert [ended for *_, ended in own] == dones[:, i].tolist()
        expected = [expected_reward(kind, scheme, cpc, s, a, s2) for s, a, s2, _ in own]
        np.testing.assert_allclose(batched[:, i], expected, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("kind", list(TASKS))
def test_the_step_that_ends_an_episode_is_scored_on_its_terminal_observation(kind):
    """Scored on the observation a VecEnv returns after an auto-reset (the next episode's first),
    the last step's reward would differ: this test would see it."""
    task = TASKS[kind]
    make = lambda: task(max_steps=3)  # noqa: E731
    cpc = encoder(task().observation_space.shape[0])
    venv = ShapedReward(DummyVecEnv([make]), scheme_reward("embedding", task(), cpc))
    venv.seed(3)
    venv.reset()
    action = np.full((1, task().action_space.shape[0]), 0.5, np.float32)
    venv.step(action)
    s = venv.step(action)[0][0]
    reset_obs, reward, done, infos = venv.step(action)
    assert done[0] and infos[0]["TimeLimit.truncated"]
    last = infos[0]["terminal_observation"]
    right = expected_reward(kind, "embedding", cpc, s, action[0], last)
    wrong = expected_reward(kind, "embedding", cpc, s, action[0], reset_obs[0])
    assert abs(right - wrong) > 1e-3  # the two candidates are told apart
    assert reward[0] == pytest.approx(right, rel=1e-5, abs=1e-5)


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


@pytest.mark.parametrize("geodesic", [None, shipped(GeodesicConfig, dimensions=3)])
@pytest.mark.parametrize("normalize", [True, False])
@pytest.mark.parametrize("encoder_kind", ["mlp", "conv"])
def test_frozen_embedding_is_bit_identical_to_cpc_embed(normalize, encoder_kind, geodesic):
    from pcrl.representation.frozen import frozen_embedding

    torch.manual_seed(3)
    cfg = shipped(CpcConfig, encoder=encoder_kind, hidden_dim=64, embedding_dim=64, normalize_embedding=normalize,
                    context_dim=8, context_length=2, predict_length=2, geodesic=geodesic)  # fmt: skip
    cpc = CPC((18,), cfg)
    cpc.obs_mean.normal_()
    cpc.obs_scale.uniform_(0.1, 3.0)
    states = torch.randn(16, 18) * 4
    with torch.no_grad():
        expected = cpc.embed(states)
    with torch.inference_mode():
        assert torch.equal(frozen_embedding(cpc)(states), expected)


HEADS = [None, shipped(GeodesicConfig, dimensions=3), shipped(TemporalConfig, method="temporal", dimensions=4)]


@pytest.mark.parametrize("geodesic", HEADS, ids=["z", "graph", "temporal"])
@pytest.mark.parametrize("normalize", [True, False])
def test_numpy_embedding_matches_cpc_embed_to_float32_rounding(normalize, geodesic):
    from pcrl.representation.frozen import numpy_embedding

    torch.manual_seed(4)
    cfg = shipped(CpcConfig, hidden_dim=64, embedding_dim=64, normalize_embedding=normalize, context_dim=8,
                    context_length=2, predict_length=2, geodesic=geodesic)  # fmt: skip
    cpc = CPC((18,), cfg)
    cpc.obs_mean.normal_()
    cpc.obs_scale.uniform_(0.1, 3.0)
    if cpc.geodesic is not None:  # a trained head's weights are not the init's: perturb every layer
        for p in cpc.geodesic.parameters():
            p.data.normal_(0.0, 0.3)
        for buffer in cpc.geodesic.buffers():
            buffer.uniform_(0.5, 1.5)
    states = torch.randn(16, 18) * 4
    with torch.no_grad():
        expected = cpc.embed(states).numpy()
    got = numpy_embedding(cpc)(states.numpy())
    assert got.dtype == np.float32 and got.shape == expected.shape
    np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-5 * np.abs(expected).max())


def test_conv_encoders_keep_torch():
    from pcrl.representation.frozen import fastest_embedding, numpy_embedding

    cfg = shipped(CpcConfig, encoder="conv", hidden_dim=8, embedding_dim=8, context_dim=8, context_length=2,
                  predict_length=2)  # fmt: skip
    cpc = CPC((18,), cfg)
    assert numpy_embedding(cpc) is None
    states = np.random.default_rng(0).normal(size=(4, 18)).astype(np.float32)
    with torch.no_grad():
        np.testing.assert_array_equal(fastest_embedding(cpc)(states), cpc.embed(torch.from_numpy(states)).numpy())


def reference_embedding_reward(task, cpc: CPC):
    """The embedding reward as the committed results computed it, written out plainly: the numpy
    encoder layer by layer with ``np.linalg.norm``, the scale applied even when it is ones, the
    reward ``-min_g ‖z - z_g‖² + penalty``. Goal states are embedded when an env's goal key changes
    (how many rows go through BLAS at once can move the last bits, so that stays as it was)."""
    from pcrl.rl.rewards.embedding import GoalEmbeddings

    layers = cpc.encoder.net[1], cpc.encoder.net[3]
    weights = [(np.ascontiguousarray(layer.weight.detach().numpy().T), layer.bias.detach().numpy()) for layer in layers]
    mean, scale = cpc.obs_mean.numpy().copy(), cpc.obs_scale.numpy().copy()

    def embed(x: np.ndarray) -> np.ndarray:
        h = np.maximum(((x.reshape(len(x), -1) - mean) * scale) @ weights[0][0] + weights[0][1], np.float32(0.0))
        z = h @ weights[1][0] + weights[1][1]
        return z / np.maximum(np.linalg.norm(z, axis=-1, keepdims=True), 1e-12) if cpc.normalize else z

    goals = GoalEmbeddings(task, embed)
    return lambda s, a, s2: -np.square(embed(s2)[:, None] - goals(s2)).sum(axis=-1).min(axis=1) + task.action_penalty(a)


@pytest.mark.parametrize("standardize", [False, True])
@pytest.mark.parametrize("normalize", [True, False])
@pytest.mark.parametrize("kind", list(TASKS))
def test_embedding_reward_keeps_the_bits_of_the_plain_formula(kind, normalize, standardize):
    """The reward's shortcuts (no scale of ones, the norm's arithmetic without np.linalg.norm,
    ``penalty - d``) change no bit of any reward, so the committed runs stand. The reference shares
    :class:`GoalEmbeddings`: its caching is guarded by the wrapper-formula test and the
    once-per-episode test (a fixed-goal shortcut applied to Reacher's moving target fails both)."""
    task = TASKS[kind]
    make = lambda: task(max_steps=5)  # noqa: E731
    torch.manual_seed(5)
    cfg = shipped(CpcConfig, hidden_dim=64, embedding_dim=64, normalize_embedding=normalize, context_dim=8,
                    context_length=2, predict_length=2)  # fmt: skip
    cpc = CPC(task().observation_space.shape, cfg)
    cpc.obs_mean.normal_()
    if standardize:
        cpc.obs_scale.uniform_(0.1, 3.0)
    n, steps = 4, 30
    actions = np.random.default_rng(1).uniform(-1, 1, (steps, n, task().action_space.shape[0])).astype(np.float32)
    got, dones = roll(ShapedReward(DummyVecEnv([make] * n), embedding_distance_reward(task(), cpc)), actions)
    want, _ = roll(ShapedReward(DummyVecEnv([make] * n), reference_embedding_reward(task(), cpc)), actions)
    assert dones.sum() >= 2 * n  # goals re-read at new episodes (Reacher's target moves)
    assert got.tobytes() == want.tobytes()


def test_goal_states_are_embedded_once_per_episode_and_follow_a_new_target():
    """Reacher's goal poses change with the target: the reward embeds them again only for the envs
    whose target moved, and gets what embedding every goal afresh gets, to float32 rounding (BLAS
    may round a 2-row batch differently from a 6-row one: seen on an AVX2-only AMD EPYC)."""
    from pcrl.representation.frozen import numpy_embedding
    from pcrl.rl.rewards.embedding import GoalEmbeddings

    cpc, task = encoder(10), Reacher()
    calls = []
    embed = numpy_embedding(cpc)
    goals_of = GoalEmbeddings(task, lambda x: calls.append(len(x)) or embed(x))
    obs = np.stack([task.reset(seed=i)[0] for i in range(3)])
    for step in range(4):
        obs[:, :4] += 0.1  # the arm moves: the goal stays
        if step == 2:
            obs[1, 4:6] = [0.05, -0.1]  # env 1 starts an episode with another target
        np.testing.assert_allclose(goals_of(obs), GoalEmbeddings(task, embed)(obs), rtol=1e-5, atol=1e-6)
    assert calls == [3 * 2, 1 * 2]  # every goal pose on the first step, env 1's two after its new target


@pytest.mark.parametrize("kind", [*TASKS, "antmaze"])
def test_goal_states_depend_on_the_goal_key_only(kind):
    """What :class:`GoalEmbeddings` relies on: observations with equal ``goal_key`` have equal goal
    states, whatever their other entries."""
    if kind == "antmaze":
        from pcrl.envs import make_env
        from pcrl.params import load_params

        task = make_env(load_params(ROOT / "params.yaml").envs["antmaze"])
    else:
        task = TASKS[kind]()
    rng = np.random.default_rng(0)
    obs = np.stack([task.reset(seed=i)[0] for i in range(4)])
    other = (obs + rng.normal(0, 1, obs.shape)).astype(np.float32)
    keys = task.goal_key(obs)
    if keys.shape[1]:  # put the first observations' keys into the others
        other[:, _key_columns(task, obs)] = obs[:, _key_columns(task, obs)]
    np.testing.assert_array_equal(task.goal_key(other), keys)
    np.testing.assert_array_equal(task.goal_states(other), task.goal_states(obs))


def _key_columns(task, obs: np.ndarray) -> list[int]:
    """The observation entries ``goal_key`` reads, found by moving one entry at a time."""
    base = task.goal_key(obs)
    columns = []
    for j in range(obs.shape[1]):
        moved = obs.copy()
        moved[:, j] += 1.0
        if not np.array_equal(task.goal_key(moved), base):
            columns.append(j)
    return columns
