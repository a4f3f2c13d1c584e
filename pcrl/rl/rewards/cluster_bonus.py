"""``cluster_bonus``: the other reading of §5.1's two-step policy (GridWorld). One policy, trained
on the task's own sparse reward plus ``ppo.cluster_bonus`` the first time in an episode that the
agent enters the goal's cluster ("the reward (adjusted to remove cluster reward)": the bonus is paid
once, so circling the cluster's border earns nothing). Evaluated on the sparse task like every
scheme; it starts anywhere, as ``sparse`` does.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym

from pcrl.envs import make_env
from pcrl.errors import DataError
from pcrl.rl.rewards import MAZE, Learner, Scheme, SchemeRun, Trainer
from pcrl.rl.rewards.cluster import GoalClusterReached

Cell = tuple[int, int]


class GoalClusterBonus(GoalClusterReached):
    """Adds ``bonus`` to the reward of the step on which the agent first enters the goal's cluster
    in an episode (none for an episode that starts inside it); termination is the task's.

    >>> from pcrl.envs.maze import Maze
    >>> from pcrl.envs.gridworld import GridWorld
    >>> maze = Maze.parse("######\\n#...G#\\n######")
    >>> env = GoalClusterBonus(GridWorld(maze), {(1, 1): 0, (1, 2): 0, (1, 3): 1, (1, 4): 1}, 1, bonus=0.5)
    >>> _ = env.reset(seed=0, options={"cell": (1, 2)})
    >>> [env.step(a)[1] for a in (1, 3, 1, 1)]  # in (bonus), out, in again (none), the goal
    [0.5, 0.0, 0.0, 1.0]
    """

    def __init__(self, env: gym.Env, cell_cluster: Mapping[Cell, int], goal_cluster: int, bonus: float) -> None:
        super().__init__(env, cell_cluster, goal_cluster)
        self.bonus = bonus

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        before = self.reached
        obs, reward, terminated, truncated, info = super().step(action)
        return obs, reward + self.bonus * (self.reached and not before), terminated, truncated, info


def build(trainer: Trainer) -> SchemeRun:
    if trainer.clusters is None:
        raise DataError("the cluster_bonus scheme needs the cluster stage's output (models/<env>/clusters.json)")
    cfg, bonus = trainer.env, trainer.ppo_config.cluster_bonus
    cc, goal = trainer.clusters.cell_cluster, trainer.clusters.goal_cluster
    model = trainer.learner(lambda: GoalClusterBonus(make_env(cfg), cc, goal, bonus), trainer.seed)
    act = trainer.greedy(model)
    return SchemeRun([Learner("cluster_bonus", model, 1.0)], lambda obs, infos: act(obs), lambda: make_env(cfg))


SCHEME = Scheme("cluster_bonus", families=MAZE, colour="#17becf", build=build)
