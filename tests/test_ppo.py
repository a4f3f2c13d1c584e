"""PPO runs: the learning-rate decay over chunked ``learn`` calls, and control schemes end to end."""

import io
import subprocess
import sys

import numpy as np
import pytest
from conftest import shipped
from stable_baselines3 import PPO

from pcrl.config import PpoConfig
from pcrl.envs.pendulum import PendulumEnv
from pcrl.rl.ppo import LinearDecay, RunSpec, train_run


def scheme_run(spec: RunSpec):
    """The learners, evaluated policy and evaluation env a run of ``spec`` trains and evaluates."""
    from pcrl.rl import rewards
    from pcrl.rl.ppo import RunTrainer

    return rewards.build(spec.scheme, RunTrainer(spec))


def test_linear_decay_follows_the_learners_steps_not_the_learn_call():
    schedule = LinearDecay(1e-3, budget=1000)
    assert schedule(0.0) == 1e-3  # SB3's progress argument is ignored
    schedule.steps = 250
    assert schedule(1.0) == pytest.approx(7.5e-4)
    schedule.steps = 5000
    assert schedule(1.0) == 0.0


@pytest.mark.parametrize("decay", [False, True])
def test_each_update_runs_at_the_scheduled_learning_rate_over_the_steps_trained(tiny_cfg, tmp_path, decay):
    """4 rollouts in 4 learn calls: the updates run at lr × 1, 3/4, 1/2, 1/4 (decay) or lr: the first
    at the full rate, none at 0, whatever the chunking."""
    ppo = tiny_cfg.ppo.model_copy(update={"learning_rate_decay": decay, "timesteps": 512, "eval_every": 128})
    assert ppo.rollout == 128
    result = train_run(RunSpec(tiny_cfg, ppo, "sparse", 0, progress=False))
    rates = [row["learning_rate"] for row in result.diagnostics]
    expected = [ppo.learning_rate * (1 - k / 4 if decay else 1) for k in range(4)]
    assert rates == pytest.approx(expected, rel=1e-6)
    model = PPO.load(io.BytesIO(result.policies["sparse"]), device="cpu")
    assert model.policy.optimizer.param_groups[0]["lr"] == pytest.approx(expected[-1])
    assert [row["timesteps"] for row in result.curve] == [0, 128, 256, 384, 512]


def test_every_scheme_trains_exactly_the_budget_and_is_evaluated_at_the_same_steps(tiny_cfg, tmp_path):
    """10 rollouts of 128, evaluated every 3 and at the end; the cluster scheme's two policies split
    each chunk by a share (0.37) that is no whole number of rollouts."""
    ppo = tiny_cfg.ppo.model_copy(update={"timesteps": 1280, "eval_every": 384, "cluster_first_fraction": 0.37})
    curves, steps = {}, {}
    for scheme in ("sparse", "cluster", "cluster_bonus"):
        result = train_run(RunSpec(tiny_cfg, ppo, scheme, 0, clusters=tiny_clusters(), progress=False))
        curves[scheme] = [row["timesteps"] for row in result.curve]
        steps[scheme] = result.learner_steps
    assert all(curve == [0, 384, 768, 1152, 1280] for curve in curves.values()), curves
    assert steps["sparse"] == {"sparse": 1280} and steps["cluster_bonus"] == {"cluster_bonus": 1280}
    assert steps["cluster"] == {"cluster_to_cluster": 512, "cluster_to_goal": 768}  # 0.37 × 10 → 4 rollouts


def test_learner_steps_split_whole_rollouts_and_sum_to_the_run():
    from pcrl.rl.ppo import learner_steps

    assert learner_steps(384, [1.0], 128) == [384]
    assert learner_steps(1280, [0.37, 0.63], 128) == [512, 768]
    for run in range(0, 20 * 64, 64):
        for share in (0.1, 0.37, 0.5, 0.9):
            first, second = learner_steps(run, [share, 1 - share], 64)
            assert first + second == run and first % 64 == second % 64 == 0
            assert abs(first - share * run) <= 32  # the nearest whole rollout


@pytest.mark.parametrize("scheme", ["sparse", "hand", "raw", "embedding"])
def test_control_schemes_train_and_are_judged_on_the_sparse_task(tmp_path, scheme):
    from pcrl.config import CpcConfig, ExploreConfig
    from pcrl.representation.cpc import CPC, save_cpc

    cpc_cfg = shipped(CpcConfig, hidden_dim=8, embedding_dim=4, context_dim=8, context_length=2, predict_length=2)
    save_cpc(CPC((3,), cpc_cfg), cpc_cfg, str(tmp_path / "cpc.pt"))
    ppo = shipped(PpoConfig, schemes=[scheme], timesteps=256, eval_every=128, eval_episodes=3, n_envs=2, n_steps=64,
                    batch_size=64, n_epochs=1, workers=1, normalize_reward=True)  # fmt: skip
    cfg = shipped(PendulumEnv, kind="pendulum", collect=shipped(ExploreConfig), cpc=cpc_cfg, ppo=ppo)
    result = train_run(RunSpec(cfg, ppo, scheme, 0, cpc=tmp_path / "cpc.pt", progress=False))
    final = result.final
    assert 0 <= final["success_rate"] <= 1 and final["sparse_return"] == pytest.approx(final["success_rate"])
    assert final["mean_steps"] <= 200 and list(result.policies) == [scheme]
    assert np.isfinite([row["success_rate"] for row in result.curve]).all()


def test_policy_bytes_depend_on_the_weights_only_and_load_back(tiny_cfg, tmp_path):
    import time

    from pcrl.envs import make_env
    from pcrl.rl.ppo import build_ppo, policy_bytes

    model = build_ppo(lambda: make_env(tiny_cfg), tiny_cfg.ppo, seed=0)
    model.learn(128)
    (tmp_path / "a.zip").write_bytes(policy_bytes(model))
    model.start_time = time.time_ns() + 10**12  # what SB3 records of the clock on another run
    model.ep_info_buffer.append({"r": 1.0, "l": 5, "t": 123.4})
    time.sleep(2.1)  # zip entry times have a 2 s resolution
    (tmp_path / "b.zip").write_bytes(policy_bytes(model))
    assert (tmp_path / "a.zip").read_bytes() == (tmp_path / "b.zip").read_bytes()
    train = (
        "import sys, gymnasium as gym; from stable_baselines3 import PPO; from pcrl.rl.ppo import policy_bytes;"
        "m = PPO('MlpPolicy', gym.make('CartPole-v1'), n_steps=64, batch_size=32, seed=0, device='cpu');"
        "m.learn(128); open(sys.argv[1], 'wb').write(policy_bytes(m))"
    )
    for name in ("p1.zip", "p2.zip"):  # the same run in two processes: memory addresses differ
        subprocess.run([sys.executable, "-c", train, tmp_path / name], check=True)
    assert (tmp_path / "p1.zip").read_bytes() == (tmp_path / "p2.zip").read_bytes()
    loaded = PPO.load(tmp_path / "a.zip", device="cpu")
    obs = np.stack([make_env(tiny_cfg).reset(seed=s)[0] for s in range(4)])
    assert (loaded.predict(obs, deterministic=True)[0] == model.predict(obs, deterministic=True)[0]).all()
    model.policy.mlp_extractor.policy_net[0].bias.data += 1.0  # other weights, other bytes
    (tmp_path / "c.zip").write_bytes(policy_bytes(model))
    assert (tmp_path / "c.zip").read_bytes() != (tmp_path / "a.zip").read_bytes()


@pytest.mark.parametrize("scheme", ["hand", "raw", "embedding"])
def test_dense_schemes_train_on_the_shaped_reward_not_the_sparse_one(tmp_path, scheme):
    """What PPO collected is the scheme's reward: negative on every Pendulum step (the sparse one is
    0 away from the goal), and for ``hand`` exactly -(θ² + α|ω| + β|a|) of the state reached."""
    from pcrl.config import CpcConfig, ExploreConfig
    from pcrl.representation.cpc import CPC, save_cpc
    cpc_cfg = shipped(CpcConfig, hidden_dim=8, embedding_dim=4, context_dim=8, context_length=2, predict_length=2)
    save_cpc(CPC((3,), cpc_cfg), cpc_cfg, str(tmp_path / "cpc.pt"))
    ppo = shipped(PpoConfig, schemes=[scheme], timesteps=128, eval_every=128, eval_episodes=1, n_envs=2, n_steps=64,
                    batch_size=64, n_epochs=1, workers=1, normalize_reward=False)  # fmt: skip
    cfg = shipped(PendulumEnv, kind="pendulum", collect=shipped(ExploreConfig), cpc=cpc_cfg, ppo=ppo)
    model = scheme_run(RunSpec(cfg, ppo, scheme, 0, cpc=tmp_path / "cpc.pt")).learners[0].model
    model.learn(128)
    buffer = model.rollout_buffer  # the last rollout: (n_steps, n_envs)
    assert (buffer.rewards < 0).all()
    if scheme == "hand":
        steps, n = buffer.rewards.shape  # the update flattened observations and actions env by env
        obs = buffer.observations.reshape(n, steps, -1).swapaxes(0, 1)
        actions = np.clip(buffer.actions.reshape(n, steps, -1).swapaxes(0, 1), -2.0, 2.0)  # as the env got them
        nxt = obs[1:]  # s_{t+1} of step t, within the rollout (no episode ends: 64 steps < the horizon of 200)
        theta = np.arctan2(nxt[..., 1], nxt[..., 0])
        expected = -(theta**2 + 0.1 * np.abs(nxt[..., 2]) + 0.001 * np.abs(actions[:-1, ..., 0]))
        np.testing.assert_allclose(buffer.rewards[:-1], expected, rtol=1e-4, atol=1e-5)


# The tiny maze (conftest.TINY_MAZE) split at column 3: the goal (3, 3) and the cells right of it
# form the goal's cluster.
#######
#.....#
#.###.#
#.#G..#
#######
OUTSIDE = {(1, 1), (1, 2), (2, 1), (3, 1)}
INSIDE = {(1, 3), (1, 4), (1, 5), (2, 5), (3, 4), (3, 5)}  # the goal's cluster without the goal


def tiny_clusters():
    from pcrl.rl.ppo import Clusters

    cells = {**{c: 0 for c in OUTSIDE}, **{c: 1 for c in INSIDE}, (3, 3): 1}
    return Clusters(cells, goal_cluster=1)


def start_cells(model: PPO, resets: int = 200) -> set[tuple[int, int]]:
    """The cells episodes of ``model``'s training env start from, over many seeded resets."""
    env = model.get_env().envs[0]
    return {tuple(env.reset(seed=i)[1]["cell"]) for i in range(resets)}


@pytest.mark.parametrize(("first_fraction", "share"), [(0.5, 0.5), (None, 0.4), (0.25, 0.25)])
def test_cluster_scheme_spawns_each_policy_in_its_part_and_splits_the_budget(tiny_cfg, tmp_path, first_fraction,
                                                                             share):  # fmt: skip
    """First policy: spawned outside the goal's cluster, paid for entering it. Second: spawned in
    the goal's cluster (never on the goal), on the task's own reward. The budget splits by
    ``cluster_first_fraction`` or, when None, by the spawn cells each serves (4 of 10 here)."""
    from pcrl.rl.rewards.cluster import GoalClusterReward

    ppo = tiny_cfg.ppo.model_copy(update={"cluster_first_fraction": first_fraction, "timesteps": 1280,
                                          "eval_every": 1280})  # fmt: skip
    spec = RunSpec(tiny_cfg, ppo, "cluster", 0, clusters=tiny_clusters(), progress=False)
    run = scheme_run(spec)
    (to_cluster, to_goal), make_eval_env = run.learners, run.make_eval_env
    assert (to_cluster.name, to_goal.name) == ("cluster_to_cluster", "cluster_to_goal")
    assert start_cells(to_cluster.model) == OUTSIDE and start_cells(to_goal.model) == INSIDE
    first_env, second_env = to_cluster.model.get_env().envs[0], to_goal.model.get_env().envs[0]
    first_env.reset(seed=0, options={"cell": (1, 2)})
    assert first_env.step(1)[1:3] == (1.0, True)  # (1, 3): entering the goal's cluster pays and ends
    second_env.reset(seed=0, options={"cell": (1, 3)})
    assert second_env.step(2)[1:3] == (0.0, False)  # (1, 3) -> a wall: stays, the task's reward 0
    assert not any(isinstance(w, GoalClusterReward) for w in wrappers(second_env))
    assert to_cluster.share == pytest.approx(share) and to_goal.share == pytest.approx(1 - share)
    # the evaluated env is the whole task: spawns anywhere but the goal
    eval_starts = {tuple(make_eval_env().reset(seed=i)[1]["cell"]) for i in range(300)}
    assert eval_starts == OUTSIDE | INSIDE


def test_cluster_run_trains_each_policy_for_its_share(tiny_cfg, tmp_path):
    ppo = tiny_cfg.ppo.model_copy(update={"cluster_first_fraction": None, "timesteps": 1280, "eval_every": 1280})
    result = train_run(RunSpec(tiny_cfg, ppo, "cluster", 0, clusters=tiny_clusters(), progress=False))
    assert result.learner_steps == {"cluster_to_cluster": 0.4 * 1280, "cluster_to_goal": 0.6 * 1280}
    assert result.curve[-1]["timesteps"] == 1280


def test_cluster_bonus_scheme_is_one_policy_from_anywhere_paid_once_for_the_goals_cluster(tiny_cfg, tmp_path):
    ppo = tiny_cfg.ppo.model_copy(update={"timesteps": 1280, "eval_every": 1280, "cluster_bonus": 0.5})
    run = scheme_run(RunSpec(tiny_cfg, ppo, "cluster_bonus", 0, clusters=tiny_clusters(), progress=False))
    (learner,) = run.learners
    assert learner.name == "cluster_bonus" and learner.share == 1.0
    assert start_cells(learner.model) == OUTSIDE | INSIDE  # the whole task, like sparse
    env = learner.model.get_env().envs[0]
    env.reset(seed=0, options={"cell": (1, 2)})
    assert [env.step(a)[1:3] for a in (1, 3, 1)] == [(0.5, False), (0.0, False), (0.0, False)]


def wrappers(env):
    """The chain of Gymnasium wrappers around an env, outermost first."""
    while hasattr(env, "env"):
        yield env
        env = env.env


@pytest.mark.parametrize("damage", ["constant", "nan"])
def test_embedding_scheme_refuses_an_encoder_that_collapsed_or_broke(tmp_path, damage):
    import torch

    from pcrl.config import CpcConfig, ExploreConfig
    from pcrl.errors import DataError
    from pcrl.representation.cpc import CPC, save_cpc

    cpc_cfg = shipped(CpcConfig, hidden_dim=8, embedding_dim=4, context_dim=8, context_length=2, predict_length=2)
    model = CPC((3,), cpc_cfg)
    with torch.no_grad():
        model.encoder.net[3].weight.mul_(0.0 if damage == "constant" else float("nan"))
    save_cpc(model, cpc_cfg, str(tmp_path / "cpc.pt"))
    ppo = shipped(PpoConfig, schemes=["embedding"], timesteps=128, eval_every=128, eval_episodes=1, n_envs=2,
                  n_steps=64, batch_size=64, n_epochs=1, workers=1)  # fmt: skip
    cfg = shipped(PendulumEnv, kind="pendulum", collect=shipped(ExploreConfig), cpc=cpc_cfg, ppo=ppo)
    spec = RunSpec(cfg, ppo, "embedding", 0, cpc=tmp_path / "cpc.pt")
    with pytest.raises(DataError, match="same point" if damage == "constant" else "not finite"):
        scheme_run(spec)


@pytest.mark.parametrize("clip_vf", [None, 0.2])
def test_value_clipping_reaches_sb3(tiny_cfg, clip_vf):
    """The ppo2 preset clips value updates as stable-baselines' PPO2 does; SB3's default does not."""
    from pcrl.envs import make_env
    from pcrl.rl.ppo import build_ppo

    model = build_ppo(lambda: make_env(tiny_cfg), tiny_cfg.ppo.model_copy(update={"clip_range_vf": clip_vf}), seed=0)
    assert (model.clip_range_vf if clip_vf is None else model.clip_range_vf(1.0)) == clip_vf
