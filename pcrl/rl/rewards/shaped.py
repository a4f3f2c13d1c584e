"""Dense rewards in place of the sparse one, for all parallel envs in one batched call.

:class:`ShapedReward` is a VecEnv wrapper: it replaces the sparse rewards of all envs with
``reward_fn(obs, actions, next_obs)`` computed once per step for the whole batch, so the embedding
reward costs one encoder forward pass for all envs. Episodes and their ends stay those of the
sparse task; the sparse reward is kept as ``info["sparse_reward"]``. :func:`dense_run` is the run of
a scheme made of one such reward (``hand``, ``raw``, ``embedding``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from pcrl.envs import make_env
from pcrl.rl.rewards import Learner, SchemeRun, Trainer

TransitionReward = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""Maps batches ``obs (N, D)``, ``actions (N, A)``, ``next_obs (N, D)`` to rewards ``(N,)``."""


class ShapedReward(VecEnvWrapper):
    """Replaces every env's reward with ``reward_fn(obs, actions, next_obs)``, batched.

    ``next_obs`` of an env whose episode just ended is its final observation (SB3's
    ``info["terminal_observation"]``), not the first one of the next episode.

    >>> from stable_baselines3.common.vec_env import DummyVecEnv
    >>> from pcrl.envs.pendulum import Pendulum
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
        next_obs, ended = obs, np.flatnonzero(dones)
        if len(ended):
            next_obs = np.array(obs)
            for i in ended:
                next_obs[i] = infos[i]["terminal_observation"]
        rewards = np.asarray(self.reward_fn(self.last_obs, self.actions, next_obs), dtype=np.float32)
        for info, r in zip(infos, sparse.tolist()):
            info["sparse_reward"] = r
        self.last_obs = np.array(obs)
        return obs, rewards, dones, infos


def dense_run(trainer: Trainer, name: str, reward: TransitionReward) -> SchemeRun:
    """One learner trained on ``reward`` in place of the sparse one, evaluated on the sparse task."""
    cfg, walker = trainer.env, trainer.walker
    model = trainer.learner(lambda: make_env(cfg, walker), trainer.seed, wrap=lambda venv: ShapedReward(venv, reward))
    act = trainer.greedy(model)
    return SchemeRun([Learner(name, model, 1.0)], lambda obs, infos: act(obs), lambda: make_env(cfg, walker))
