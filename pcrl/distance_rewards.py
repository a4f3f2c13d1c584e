"""Dense rewards for the control envs (paper §5.2): one batched call for all parallel envs.

| scheme | reward of the transition ``s_t, a_t -> s_{t+1}`` |
|---|---|
| ``hand`` | the env's hand-shaped reward (Appendix A.3) |
| ``raw`` | ``-‖s_{t+1} - s_g‖²``, + the sparse reward for AntMaze ("for AntMaze only", §5.2) |
| ``embedding`` | ``-‖z_{t+1} - z_g‖²``, ``z = g_enc(s)``, ``z_g = g_enc(s_g)``, + control penalty (HalfCheetah) |

Where an env has several goal states (Reacher's two arm poses), the nearest one counts.

:class:`ShapedReward` is a VecEnv wrapper: it replaces the sparse rewards of all envs with
``reward_fn(obs, actions, next_obs)`` computed once per step for the whole batch, so the embedding
reward costs one encoder forward pass for all envs. Episodes and their ends stay those of the
sparse task; the sparse reward is kept as ``info["sparse_reward"]``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch
import torch.nn.functional as F
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from pcrl.cpc import CPC, MlpEncoder
from pcrl.envs.antmaze import AntMaze
from pcrl.envs.task import SparseGoalTask

TransitionReward = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""Maps batches ``obs (N, D)``, ``actions (N, A)``, ``next_obs (N, D)`` to rewards ``(N,)``."""


class ShapedReward(VecEnvWrapper):
    """Replaces every env's reward with ``reward_fn(obs, actions, next_obs)``, batched.

    ``next_obs`` of an env whose episode just ended is its final observation (SB3's
    ``info["terminal_observation"]``), not the first one of the next episode.

    >>> from stable_baselines3.common.vec_env import DummyVecEnv
    >>> from pcrl.envs import Pendulum
    >>> venv = ShapedReward(DummyVecEnv([Pendulum] * 2), lambda s, a, s2: -np.abs(s2[:, 2]))
    >>> _ = venv.seed(0); _ = venv.reset()
    >>> _, rewards, _, infos = venv.step(np.zeros((2, 1)))
    >>> bool((rewards <= 0).all()), infos[0]["sparse_reward"]
    (True, 0.0)
    """

    def __init__(self, venv: VecEnv, reward_fn: TransitionReward) -> None:
        super().__init__(venv)
        self.reward_fn = reward_fn
        self.last_obs: np.ndarray | None = None
        self.actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        self.last_obs = np.array(obs)
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self.actions = np.asarray(actions)
        self.venv.step_async(actions)

    def step_wait(self) -> VecEnvStepReturn:
        if self.last_obs is None:
            raise RuntimeError("ShapedReward: call reset() before step()")
        return self.shape(*self.venv.step_wait())

    def shape(self, obs: np.ndarray, sparse: np.ndarray, dones: np.ndarray, infos: list[dict]) -> VecEnvStepReturn:
        """The wrapper's own work on one step of the wrapped envs: the shaped rewards of the batch."""
        next_obs = np.array(obs)
        for i in np.flatnonzero(dones):
            next_obs[i] = infos[i]["terminal_observation"]
        rewards = np.asarray(self.reward_fn(self.last_obs, self.actions, next_obs), dtype=np.float32)
        for info, r in zip(infos, sparse):
            info["sparse_reward"] = float(r)
        self.last_obs = np.array(obs)
        return obs, rewards, dones, infos


def hand_reward(task: SparseGoalTask) -> TransitionReward:
    """The env's hand-shaped reward (Appendix A.3)."""
    return task.hand_reward


def raw_distance_reward(task: SparseGoalTask | AntMaze) -> TransitionReward:
    """``-‖s_{t+1} - s_g‖²`` in the raw state space; AntMaze adds its sparse reward (1 in the goal
    square), as the paper does for AntMaze only."""
    with_goal = isinstance(task, AntMaze)

    def reward(obs: np.ndarray, action: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        distance = np.square(next_obs[:, None] - task.goal_states(next_obs)).sum(axis=-1).min(axis=1)
        bonus = task.geometry.in_goal(next_obs[:, :2]).astype(float) if with_goal else 0.0
        return bonus - distance

    return reward


def frozen_embedding(cpc: CPC) -> Callable[[torch.Tensor], torch.Tensor]:
    """``cpc.embed`` for inference, as plain tensor functions on the frozen weights.

    For a 16-row batch the arithmetic is cheap and ``nn.Module`` dispatch is half the time; this
    does the same operations on the same tensors (bit-identical results, tested) without it. Other
    encoders than the MLP fall back to ``cpc.embed``.
    """
    cpc.eval()
    if not isinstance(cpc.encoder, MlpEncoder):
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


def scheme_reward(scheme: str, task: SparseGoalTask, cpc: CPC | None) -> TransitionReward:
    """The transition reward of a dense ``scheme`` (``hand``, ``raw`` or ``embedding``)."""
    if scheme == "hand":
        return hand_reward(task)
    if scheme == "raw":
        return raw_distance_reward(task)
    if scheme == "embedding":
        if cpc is None:
            raise ValueError("the embedding scheme needs the CPC encoder")
        return embedding_distance_reward(task, cpc)
    raise ValueError(f"{scheme!r} is not a dense reward scheme (hand, raw, embedding)")
