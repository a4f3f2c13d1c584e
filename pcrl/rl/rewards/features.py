"""``features``: the sparse reward, with the frozen CPC embedding as extra input (paper §6.1).

The policy and value networks see ``[s, g_enc(s)]``, the raw state with its embedding appended;
the reward is the task's own sparse one. This is §6.1's "embeddings as features" against
``embedding``'s "embeddings as rewards". The raw state stays in the input so that the comparison
asks whether the embedding *adds* anything: an embedding alone would also test whether it keeps
the fingertip-to-target offset at the task's precision (0.02), which is a different question.

:class:`ObservationMap` is the VecEnv wrapper: the observations of all parallel envs (and the
final observation of an env whose episode just ended) go through the encoder in one forward pass.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from pcrl.envs import make_env
from pcrl.errors import DataError
from pcrl.representation.cpc import load_cpc
from pcrl.representation.frozen import frozen_embedding
from pcrl.rl.rewards import CONTROL, Learner, Scheme, SchemeRun, Trainer

Features = Callable[[np.ndarray], np.ndarray]
"""Maps a batch of raw states ``(N, D)`` to the policy's input ``(N, D + E)``."""


def with_embedding(embed: Callable[[torch.Tensor], torch.Tensor]) -> Features:
    """``s -> [s, embed(s)]`` for a batch, in one forward pass.

    >>> f = with_embedding(lambda x: 2 * x[:, :1])
    >>> f(np.array([[1.0, 3.0], [2.0, 5.0]], np.float32)).tolist()
    [[1.0, 3.0, 2.0], [2.0, 5.0, 4.0]]
    """

    @torch.inference_mode()
    def features(obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, np.float32)
        return np.concatenate([obs, embed(torch.from_numpy(obs)).numpy()], axis=1)

    return features


class ObservationMap(VecEnvWrapper):
    """Observations ``s`` of every env become ``features(s)``, of ``dim`` entries, for the whole
    batch in one call; rewards and episode ends unchanged.

    An env whose episode just ended reports its final state in ``info["terminal_observation"]``
    (PPO bootstraps a truncated episode's value from it): that one is mapped too, in the same call.
    """

    def __init__(self, venv: VecEnv, features: Features, dim: int) -> None:
        inner = venv.observation_space
        if not isinstance(inner, spaces.Box) or len(inner.shape) != 1:
            raise ValueError(f"ObservationMap: needs flat Box observations, not {inner}")
        super().__init__(venv, observation_space=spaces.Box(-np.inf, np.inf, (dim,), np.float32))
        self.features = features

    def reset(self) -> np.ndarray:
        return self.features(self.venv.reset())

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        ended = np.flatnonzero(dones)
        finals = [infos[i]["terminal_observation"] for i in ended]
        mapped = self.features(np.concatenate([obs, np.reshape(finals, (len(ended), obs.shape[1]))]))
        for i, final in zip(ended, mapped[len(obs) :]):
            infos[i]["terminal_observation"] = final
        return mapped[: len(obs)], rewards, dones, infos


def build(trainer: Trainer) -> SchemeRun:
    if trainer.cpc is None:
        raise DataError("the features scheme needs the train_cpc stage's output (models/<env>/cpc.pt)")
    cfg, walker, cpc = trainer.env, trainer.walker, load_cpc(trainer.cpc)
    features = with_embedding(frozen_embedding(cpc))
    dim = features(np.zeros((1, *cpc.obs_shape), np.float32)).shape[1]
    model = trainer.learner(
        lambda: make_env(cfg, walker), trainer.seed, wrap=lambda venv: ObservationMap(venv, features, dim)
    )
    act = trainer.greedy(model)
    return SchemeRun(
        [Learner("features", model, 1.0)], lambda obs, infos: act(features(obs)), lambda: make_env(cfg, walker)
    )


SCHEME = Scheme("features", families=CONTROL, colour="#17becf", build=build)
