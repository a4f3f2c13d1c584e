"""``embedding_online``: ``embedding`` with CPC learnt on the agent's own episodes during the run
(:mod:`pcrl.rl.rewards.online`): the sparse reward until the encoder passes its quality gate, then
``-‖z_{t+1} − z_g‖²`` (+ the task's control penalty) from the newest encoder that passed."""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from pcrl.envs import make_env
from pcrl.representation.cpc import CPC
from pcrl.representation.online import AgentWalks
from pcrl.rl.rewards import ANY, Learner, Scheme, SchemeRun, Trainer
from pcrl.rl.rewards.embedding import embedding_distance_reward
from pcrl.rl.rewards.online import online_learner
from pcrl.rl.rewards.shaped import ShapedReward


class UntilGate(ShapedReward):
    """:class:`ShapedReward` that pays the task's own reward while ``reward_fn`` is None."""

    def shape(self, obs: np.ndarray, sparse: np.ndarray, dones: np.ndarray, infos: list[dict]) -> VecEnvStepReturn:
        if self.reward_fn is not None:
            return super().shape(obs, sparse, dones, infos)
        for info, r in zip(infos, sparse.tolist()):
            info["sparse_reward"] = r
        self.last_obs = np.array(obs)
        return obs, sparse, dones, infos


def build(trainer: Trainer) -> SchemeRun:
    cfg, walker = trainer.env, trainer.walker
    task = make_env(cfg)
    shaping: list[UntilGate] = []

    def wrap(venv: VecEnv) -> VecEnv:
        shaping.append(UntilGate(venv, None))
        return shaping[-1]

    def on_pass(encoder: CPC, walks: AgentWalks) -> None:
        shaping[-1].reward_fn = embedding_distance_reward(task, encoder)

    model = online_learner(trainer, wrap, on_pass)
    act = trainer.greedy(model)
    run = [Learner("embedding_online", model, 1.0)]
    return SchemeRun(run, lambda obs, infos: act(obs), lambda: make_env(cfg, walker))


SCHEME = Scheme("embedding_online", families=ANY, colour="#bcbd22", build=build)
