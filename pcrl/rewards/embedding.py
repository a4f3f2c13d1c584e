"""``embedding``: ``-‖z_{t+1} - z_g‖²`` with ``z = g_enc(s)`` the frozen CPC encoder's output and
``z_g = g_enc(s_g)`` (§5.2), plus the task's control penalty (HalfCheetah's; 0 elsewhere); the
nearest goal state counts where an env has several. States and goal states of the whole batch go
through the encoder in one forward pass."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch
import torch.nn.functional as F

from pcrl.cpc import CPC, MlpEncoder, embed, load_cpc, usable_embeddings
from pcrl.envs import make_env
from pcrl.envs.task import SparseGoalTask
from pcrl.errors import DataError
from pcrl.rewards import CONTROL_KINDS, Scheme, SchemeRun, Trainer
from pcrl.rewards.shaped import TransitionReward, dense_run


def frozen_embedding(cpc: CPC) -> Callable[[torch.Tensor], torch.Tensor]:
    """``cpc.embed`` for inference, as plain tensor functions on the frozen weights.

    For a 16-row batch the arithmetic is cheap and ``nn.Module`` dispatch is half the time; this
    does the same operations on the same tensors (bit-identical results, tested) without it. Other
    encoders than the MLP, and models with geodesic coordinates, fall back to ``cpc.embed``.
    """
    cpc.eval()
    if not isinstance(cpc.encoder, MlpEncoder) or cpc.geodesic is not None:
        return cpc.embed
    first, second = cpc.encoder.net[1], cpc.encoder.net[3]
    mean, scale, normalize = cpc.obs_mean, cpc.obs_scale, cpc.normalize

    def embed(obs: torch.Tensor) -> torch.Tensor:
        hidden = torch.relu(F.linear((obs.reshape(len(obs), -1) - mean) * scale, first.weight, first.bias))
        z = F.linear(hidden, second.weight, second.bias)
        return F.normalize(z, dim=-1) if normalize else z

    return embed


def embedding_distance_reward(task: SparseGoalTask, cpc: CPC) -> TransitionReward:
    """``-‖g_enc(s_{t+1}) - g_enc(s_g)‖²`` plus the task's control penalty: states and goals of
    the whole batch go through the encoder in one forward pass."""
    embed = frozen_embedding(cpc)

    @torch.inference_mode()
    def reward(obs: np.ndarray, action: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        goals = task.goal_states(next_obs)  # (N, G, D)
        n, g = goals.shape[:2]
        states = np.concatenate([next_obs, goals.reshape(n * g, -1)]).astype(np.float32)
        z = embed(torch.from_numpy(states)).numpy()
        z_goal = z[n:].reshape(n, g, -1)
        return -np.square(z[:n, None] - z_goal).sum(axis=-1).min(axis=1) + task.action_penalty(action)

    return reward


PROBE_STATES = 16
"""Start states embedded before training: an encoder that maps them all to one point is refused."""


def build(trainer: Trainer) -> SchemeRun:
    if trainer.cpc is None:
        raise DataError("the embedding scheme needs the train_cpc stage's output (models/<env>/cpc.pt)")
    task, cpc = make_env(trainer.env), load_cpc(trainer.cpc)
    starts = np.stack([task.reset(seed=i)[0] for i in range(PROBE_STATES)])
    usable_embeddings(embed(cpc, starts), str(trainer.cpc))  # a collapsed encoder would pay a constant
    return dense_run(trainer, "embedding", embedding_distance_reward(task, cpc))


SCHEME = Scheme("embedding", kinds=CONTROL_KINDS, colour="#9467bd", build=build)
