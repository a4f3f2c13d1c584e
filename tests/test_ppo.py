"""PPO runs: the learning-rate decay over chunked ``learn`` calls, and control schemes end to end."""

import subprocess
import sys

import numpy as np
import pytest
from stable_baselines3 import PPO

from pcrl.config import PendulumEnv, PpoConfig
from pcrl.ppo import LinearDecay, RunSpec, train_run


def test_decay_callback_sets_the_schedule_from_the_learners_steps(tiny_cfg, tmp_path):
    from pcrl.envs import make_env
    from pcrl.ppo import DecayCallback, build_ppo

    model = build_ppo(lambda: make_env(tiny_cfg), tiny_cfg.ppo, seed=0)
    schedule = LinearDecay(1e-3, budget=512)
    model.lr_schedule = schedule
    rates = []

    class Spy(DecayCallback):
        def _on_rollout_end(self) -> None:
            super()._on_rollout_end()
            rates.append(schedule(1.0))

    for _ in range(3):  # chunked like train_run: the decay runs on across learn calls
        model.learn(128, callback=Spy(schedule), reset_num_timesteps=False)
    assert rates == pytest.approx([1e-3 * (1 - n / 512) for n in (128, 256, 384)])


def test_linear_decay_follows_the_learners_steps_not_the_learn_call():
    schedule = LinearDecay(1e-3, budget=1000)
    assert schedule(0.0) == 1e-3  # SB3's progress argument is ignored
    schedule.steps = 250
    assert schedule(1.0) == pytest.approx(7.5e-4)
    schedule.steps = 5000
    assert schedule(1.0) == 0.0


@pytest.mark.parametrize("decay", [False, True])
def test_run_trains_with_the_scheduled_learning_rate_and_saves(tiny_cfg, tmp_path, decay):
    ppo = tiny_cfg.ppo.model_copy(update={"learning_rate_decay": decay, "timesteps": 512, "eval_every": 128})
    result = train_run(RunSpec(tiny_cfg, ppo, "sparse", 0, tmp_path, progress=False))
    model = PPO.load(tmp_path / "sparse.zip", device="cpu")
    lr = model.policy.optimizer.param_groups[0]["lr"]
    # like SB3's own schedules, the last update (after the rollout that completes the budget) has reached 0
    assert lr == (0.0 if decay else pytest.approx(ppo.learning_rate))
    assert [row["timesteps"] for row in result.curve] == [0, 128, 256, 384, 512]


@pytest.mark.parametrize("scheme", ["sparse", "hand", "raw", "embedding"])
def test_control_schemes_train_and_are_judged_on_the_sparse_task(tmp_path, scheme):
    from pcrl.config import CollectConfig, CpcConfig
    from pcrl.cpc import CPC, save_cpc

    cpc_cfg = CpcConfig(hidden_dim=8, embedding_dim=4, context_dim=8, context_length=2, predict_length=2)
    save_cpc(CPC((3,), cpc_cfg), cpc_cfg, str(tmp_path / "cpc.pt"))
    ppo = PpoConfig(schemes=[scheme], timesteps=256, eval_every=128, eval_episodes=3, n_envs=2, n_steps=64,
                    batch_size=64, n_epochs=1, workers=1, normalize_reward=True)  # fmt: skip
    cfg = PendulumEnv(kind="pendulum", collect=CollectConfig(), cpc=cpc_cfg, ppo=ppo)
    result = train_run(RunSpec(cfg, ppo, scheme, 0, tmp_path / "m", cpc=tmp_path / "cpc.pt", progress=False))
    final = result.final
    assert 0 <= final["success_rate"] <= 1 and final["sparse_return"] == pytest.approx(final["success_rate"])
    assert final["mean_steps"] <= 200 and (tmp_path / "m" / f"{scheme}.zip").exists()
    assert np.isfinite([row["success_rate"] for row in result.curve]).all()


def test_saved_policy_depends_on_the_weights_only_and_loads_back(tiny_cfg, tmp_path):
    import time

    from pcrl.envs import make_env
    from pcrl.ppo import build_ppo, save_policy

    model = build_ppo(lambda: make_env(tiny_cfg), tiny_cfg.ppo, seed=0)
    model.learn(128)
    save_policy(model, tmp_path / "a.zip")
    model.start_time = time.time_ns() + 10**12  # what SB3 records of the clock on another run
    model.ep_info_buffer.append({"r": 1.0, "l": 5, "t": 123.4})
    time.sleep(2.1)  # zip entry times have a 2 s resolution
    save_policy(model, tmp_path / "b.zip")
    assert (tmp_path / "a.zip").read_bytes() == (tmp_path / "b.zip").read_bytes()
    train = (
        "import sys, gymnasium as gym; from stable_baselines3 import PPO; from pcrl.ppo import save_policy;"
        "m = PPO('MlpPolicy', gym.make('CartPole-v1'), n_steps=64, batch_size=32, seed=0, device='cpu');"
        "m.learn(128); save_policy(m, sys.argv[1])"
    )
    for name in ("p1.zip", "p2.zip"):  # the same run in two processes: memory addresses differ
        subprocess.run([sys.executable, "-c", train, tmp_path / name], check=True)
    assert (tmp_path / "p1.zip").read_bytes() == (tmp_path / "p2.zip").read_bytes()
    loaded = PPO.load(tmp_path / "a.zip", device="cpu")
    obs = np.stack([make_env(tiny_cfg).reset(seed=s)[0] for s in range(4)])
    assert (loaded.predict(obs, deterministic=True)[0] == model.predict(obs, deterministic=True)[0]).all()
    model.policy.mlp_extractor.policy_net[0].bias.data += 1.0  # other weights, other bytes
    save_policy(model, tmp_path / "c.zip")
    assert (tmp_path / "c.zip").read_bytes() != (tmp_path / "a.zip").read_bytes()
