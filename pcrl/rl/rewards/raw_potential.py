"""``raw_potential``: ``raw`` in potential form. The sparse reward plus ``γΦ(s') − Φ(s)`` with Φ
falling linearly with the raw-state distance ``min_g ‖s − s_g‖`` to the goal states
(:mod:`pcrl.rl.rewards.potential`): the same distance ``raw`` pays ``−d²`` of on every step, which
on HalfCheetah makes standing still pay better than running. As a potential it leaves the sparse
task's optimal policy unchanged, and a step that stays put earns ``(γ − 1)Φ ≤ 0``."""

from __future__ import annotations

import numpy as np

from pcrl.envs import make_env
from pcrl.rl.rewards import CONTROL, Scheme, SchemeRun, Trainer
from pcrl.rl.rewards.potential import Distance, potential_run


def raw_distance(task) -> Distance:
    """``min_g ‖s − s_g‖`` over the goal states of each observation's episode."""

    def distance(obs: np.ndarray) -> np.ndarray:
        return np.sqrt(np.square(obs[:, None] - task.goal_states(obs)).sum(axis=-1)).min(axis=1)

    return distance


def build(trainer: Trainer) -> SchemeRun:
    task = make_env(trainer.env)
    return potential_run(trainer, "raw_potential", raw_distance(task), task)


SCHEME = Scheme("raw_potential", families=CONTROL, colour="#bcbd22", build=build)
