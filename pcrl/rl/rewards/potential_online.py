"""``potential_online``: ``potential`` with Φ from CPC learnt on the agent's own episodes during the
run (:mod:`pcrl.rl.rewards.online`): the sparse reward until the encoder passes its quality gate,
then the sparse reward + ``γ Φ(s') − Φ(s)``, Φ falling with ``‖z − z_g‖`` (the encoder's z), ``D``
the largest distance over a maze's every free cell, or over the agent's kept episodes and the
starts of 16 episodes on a control env (no walks are read). Each passing round gives Φ the
newest encoder: dynamic shaping, whose guarantee the shared module's doc gives."""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env import VecEnv

from pcrl.envs import make_env
from pcrl.representation.cpc import CPC
from pcrl.representation.online import AgentWalks
from pcrl.rl.rewards import ANY, Learner, Scheme, SchemeRun, Trainer
from pcrl.rl.rewards.online import online_learner
from pcrl.rl.rewards.potential import (
    PotentialShaping,
    embedding_distance,
    largest_distance,
    linear_potential,
    start_states,
)


def reference_states(task, walks: AgentWalks) -> np.ndarray:
    """The states ``D`` is the largest distance over: a maze's every free cell, else the agent's
    kept episodes and the starts of 16 episodes."""
    if hasattr(task, "every_state"):
        return task.every_state()
    return np.concatenate([walks.data()[0], start_states(task)])


def build(trainer: Trainer) -> SchemeRun:
    cfg, walker, ppo = trainer.env, trainer.walker, trainer.ppo_config
    task = make_env(cfg)
    shaping: list[PotentialShaping] = []

    def wrap(venv: VecEnv) -> VecEnv:  # Φ = 0 everywhere, and at the goal, until the gate opens
        shaping.append(PotentialShaping(venv, lambda obs: np.zeros(len(obs)), ppo.gamma, goal_potential=0.0))
        return shaping[-1]

    def on_pass(encoder: CPC, walks: AgentWalks) -> None:
        distance = embedding_distance(task, encoder)
        largest = largest_distance(distance, reference_states(task, walks))
        shaping[-1].potential = linear_potential(distance, largest, ppo.potential_scale)
        shaping[-1].goal_potential = ppo.potential_scale

    model = online_learner(trainer, wrap, on_pass)
    act = trainer.greedy(model)
    run = [Learner("potential_online", model, 1.0)]
    return SchemeRun(run, lambda obs, infos: act(obs), lambda: make_env(cfg, walker))


SCHEME = Scheme("potential_online", families=ANY, colour="#e377c2", build=build)
