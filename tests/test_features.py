"""The ``features`` scheme (§6.1): the sparse task with the CPC embedding appended to the input."""


import numpy as np
import torch
from conftest import shipped
from stable_baselines3.common.vec_env import DummyVecEnv

from pcrl.config import CpcConfig, PpoConfig
from pcrl.envs.reacher import Reacher, ReacherEnv, ReacherTask
from pcrl.representation.cpc import CPC, embed, save_cpc
from pcrl.representation.frozen import frozen_embedding
from pcrl.rl.ppo import RunSpec, train_run
from pcrl.rl.rewards.features import ObservationMap, with_embedding

CPC_CFG = shipped(CpcConfig, hidden_dim=16, embedding_dim=5, context_dim=8, context_length=2, predict_length=1)


def encoder() -> CPC:
    torch.manual_seed(0)
    return CPC((10,), CPC_CFG).eval()


def counting(model: CPC):
    calls = []
    inner = with_embedding(frozen_embedding(model))

    def features(obs):
        calls.append(len(obs))
        return inner(obs)

    return features, calls


def test_every_env_sees_its_state_and_its_embedding_from_one_forward_pass_per_step():
    model = encoder()
    features, calls = counting(model)
    venv = ObservationMap(DummyVecEnv([lambda: Reacher(max_steps=7)] * 3), features, 15)
    assert venv.observation_space.shape == (15,)
    inner = venv.venv
    venv.seed(0)
    obs = venv.reset()
    for _ in range(10):
        raw = np.stack([e.unwrapped._get_obs() for e in inner.envs]).astype(np.float32)
        assert np.allclose(obs[:, :10], raw)
        assert np.allclose(obs[:, 10:], embed(model, raw), atol=1e-6)
        obs, rewards, dones, infos = venv.step(np.zeros((3, 2)))
        assert set(np.unique(rewards)) <= {0.0, 1.0}  # the sparse reward, unchanged
    assert calls == [3] + [3] * 6 + [6] + [3] * 3  # step 7 ends every episode: 3 states + 3 final states


def test_a_final_observation_is_mapped_too():
    model = encoder()
    venv = ObservationMap(DummyVecEnv([lambda: Reacher(max_steps=2)]), with_embedding(frozen_embedding(model)), 15)
    venv.seed(1)
    venv.reset()
    venv.step(np.zeros((1, 2)))
    _, _, dones, infos = venv.step(np.zeros((1, 2)))
    final = infos[0]["terminal_observation"]
    assert dones[0] and final.shape == (15,)
    assert np.allclose(final[10:], embed(model, final[None, :10]), atol=1e-6)


def test_a_features_run_trains_and_is_evaluated_on_the_sparse_task(tmp_path):
    cpc = tmp_path / "cpc.pt"
    save_cpc(encoder(), CPC_CFG, str(cpc))
    ppo = shipped(PpoConfig, schemes=["features"], timesteps=256, eval_every=128, eval_episodes=3, n_envs=2,
                  n_steps=64, batch_size=64, n_epochs=1, workers=1)  # fmt: skip
    cfg = shipped(ReacherEnv, task=shipped(ReacherTask, max_steps=10), ppo=ppo)
    result = train_run(RunSpec(cfg, cfg.ppo, "features", 0, cpc=cpc, progress=False))
    assert [row["timesteps"] for row in result.curve] == [0, 128, 256]
    assert list(result.policies) == ["features"] and result.policies["features"][:2] == b"PK"  # a zip archive
