"""``raw``: ``-‖s_{t+1} - s_g‖²`` in the raw state space, the nearest goal state counting where an
env has several (Reacher's two arm poses); AntMaze adds its sparse reward (1 in the goal square),
as the paper does "for AntMaze only" (§5.2)."""

from __future__ import annotations

import numpy as np

from pcrl.envs import make_env
from pcrl.envs.antmaze import AntMaze
from pcrl.envs.task import SparseGoalTask
from pcrl.rl.rewards import CONTROL, Scheme, SchemeRun, Trainer
from pcrl.rl.rewards.shaped import TransitionReward, dense_run


def raw_distance_reward(task: SparseGoalTask | AntMaze) -> TransitionReward:
    """``-‖s_{t+1} - s_g‖²`` for a batch of transitions (+ the sparse reward for AntMaze)."""
    with_goal = isinstance(task, AntMaze)

    def reward(obs: np.ndarray, action: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        distance = np.square(next_obs[:, None] - task.goal_states(next_obs)).sum(axis=-1).min(axis=1)
        bonus = task.geometry.in_goal(next_obs[:, :2]).astype(float) if with_goal else 0.0
        return bonus - distance

    return reward


def build(trainer: Trainer) -> SchemeRun:
    return dense_run(trainer, "raw", raw_distance_reward(make_env(trainer.env)))


SCHEME = Scheme("raw", families=CONTROL, colour="#e377c2", build=build)
