"""``cluster``: reward shaping from CPC clusters, the two-step policy of paper §5.1 (GridWorld).

Step one: a policy rewarded for entering the goal's cluster (:class:`GoalClusterReward`).
Step two: a policy trained on the environment's own sparse reward, spawned inside that cluster.
:class:`TwoStepPolicy` acts with the first policy until the agent has entered the goal's cluster
and with the second from then on (:class:`GoalClusterReached` keeps that flag), and is what gets
evaluated on the original task. The switch is one-way: switching back whenever the agent steps
out of the cluster lets the two policies hand the agent back and forth across the border forever.

The run's budget is split between the two policies by ``ppo.cluster_first_fraction`` (by default in
proportion to the cells each one starts from): the first starts from the task's starts
(``task.spawn``) outside the goal's cluster (none is an error: it would never act), the second
anywhere inside it except on the goal.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from pcrl.envs import make_env
from pcrl.errors import ConfigError, DataError
from pcrl.rl.rewards import MAZE, Learner, Scheme, SchemeRun, Trainer

Cell = tuple[int, int]
Policy = Callable[[np.ndarray], np.ndarray]
"""Maps a batch of observations to a batch of actions."""
SECOND_SEED_OFFSET = 1_000
"""The second policy's seed is the run's + this (two learners, distinct random streams)."""


class GoalClusterReward(gym.Wrapper):
    """Reward 1 and end the episode when the agent enters the goal's cluster; 0 otherwise.

    The wrapped env must report the agent's cell as ``info["cell"]``. This is the first policy's
    task, so ``info["is_success"]`` becomes whether the agent is inside the goal's cluster.

    >>> from pcrl.envs.maze import Maze
    >>> from pcrl.envs.gridworld import GridWorld
    >>> maze = Maze.parse("######\\n#...G#\\n######")
    >>> clusters = {(1, 1): 0, (1, 2): 0, (1, 3): 1, (1, 4): 1}
    >>> env = GoalClusterReward(GridWorld(maze), clusters, goal_cluster=1)
    >>> _ = env.reset(seed=0, options={"cell": (1, 2)})
    >>> env.step(1)[1:3]
    (1.0, True)
    """

    def __init__(self, env: gym.Env, cell_cluster: Mapping[Cell, int], goal_cluster: int) -> None:
        super().__init__(env)
        if goal_cluster not in set(cell_cluster.values()):
            raise ValueError(
                f"goal_cluster={goal_cluster} is none of the clusters {sorted(set(cell_cluster.values()))}"
            )
        self.cell_cluster = dict(cell_cluster)
        self.goal_cluster = goal_cluster

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, _, terminated, truncated, info = self.env.step(action)
        cell = tuple(info["cell"])
        if cell not in self.cell_cluster:
            raise KeyError(f"cell {cell} has no cluster; re-run the cluster stage for this maze")
        inside = self.cell_cluster[cell] == self.goal_cluster
        return obs, float(inside), terminated or inside, truncated and not inside, {**info, "is_success": inside}


class GoalClusterReached(gym.Wrapper):
    """Adds ``info["goal_cluster_reached"]``: whether the agent has entered the goal's cluster at
    any step of this episode so far. Reward and termination are left as they are.

    >>> from pcrl.envs.maze import Maze
    >>> from pcrl.envs.gridworld import GridWorld
    >>> maze = Maze.parse("######\\n#...G#\\n######")
    >>> env = GoalClusterReached(GridWorld(maze), {(1, 1): 0, (1, 2): 0, (1, 3): 1, (1, 4): 1}, 1)
    >>> env.reset(seed=0, options={"cell": (1, 2)})[1]["goal_cluster_reached"]
    False
    >>> [env.step(a)[4]["goal_cluster_reached"] for a in (1, 3)]  # in, then out again
    [True, True]
    """

    def __init__(self, env: gym.Env, cell_cluster: Mapping[Cell, int], goal_cluster: int) -> None:
        super().__init__(env)
        self.cell_cluster, self.goal_cluster = dict(cell_cluster), goal_cluster
        self.reached = False

    def _mark(self, info: dict[str, Any]) -> dict[str, Any]:
        self.reached |= self.cell_cluster[tuple(info["cell"])] == self.goal_cluster
        return {**info, "goal_cluster_reached": self.reached}

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self.reached = False
        return obs, self._mark(info)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, self._mark(info)


class TwoStepPolicy:
    """Acts with ``to_cluster`` until the goal's cluster was reached, then with ``to_goal``."""

    def __init__(self, to_cluster: Policy, to_goal: Policy) -> None:
        self.to_cluster, self.to_goal = to_cluster, to_goal

    def __call__(self, obs: np.ndarray, infos: Sequence[dict[str, Any]]) -> np.ndarray:
        """Actions for a batch; each info must carry ``goal_cluster_reached``."""
        inside = np.array([bool(i["goal_cluster_reached"]) for i in infos])
        actions = np.empty(len(obs), dtype=np.int64)
        if inside.any():
            actions[inside] = self.to_goal(obs[inside])
        if (~inside).any():
            actions[~inside] = self.to_cluster(obs[~inside])
        return actions


def spawn_partition(cell_cluster: Mapping[Cell, int], goal_cluster: int, goal: Cell) -> tuple[list[Cell], list[Cell]]:
    """The cells the first policy starts from (outside the goal's cluster) and the second's (inside
    it, the goal itself excepted)."""
    outside = [c for c, k in cell_cluster.items() if k != goal_cluster]
    inside = [c for c, k in cell_cluster.items() if k == goal_cluster and c != goal]
    if not outside or not inside:
        raise ConfigError("cluster.k: the goal's cluster holds every cell or only the goal; change k")
    return outside, inside


def first_policy_starts(outside: Sequence[Cell], starts: set[Cell]) -> list[Cell]:
    """The task's starts (``task.spawn``) outside the goal's cluster: where the first policy starts.

    Raises:
        ConfigError: none of the task's starts lies outside the goal's cluster (e.g. every far start
            of ``task.spawn: far`` inside it): the first policy would never act on the task.
    """
    own = [c for c in outside if c in starts]
    if not own:
        raise ConfigError(
            "cluster.k: every start of the task (task.spawn) lies in the goal's cluster, so the two-step "
            "policy's first one would never act; raise k for a smaller goal cluster"
        )
    return own


def build(trainer: Trainer) -> SchemeRun:
    if trainer.clusters is None:
        raise DataError("the cluster scheme needs the cluster stage's output (models/<env>/clusters.json)")
    cfg, ppo = trainer.env, trainer.ppo_config
    cc, goal = trainer.clusters.cell_cluster, trainer.clusters.goal_cluster
    task = make_env(cfg)
    outside, inside = spawn_partition(cc, goal, tuple(task.maze.goal))
    outside = first_policy_starts(outside, set(task.spawn_cells))
    to_cluster = trainer.learner(lambda: GoalClusterReward(make_env(cfg, spawn_cells=outside), cc, goal), trainer.seed)
    to_goal = trainer.learner(lambda: make_env(cfg, spawn_cells=inside), trainer.seed + SECOND_SEED_OFFSET)
    policy = TwoStepPolicy(trainer.greedy(to_cluster), trainer.greedy(to_goal))
    first = ppo.cluster_first_fraction or len(outside) / (len(outside) + len(inside))
    learners = [Learner("cluster_to_cluster", to_cluster, first), Learner("cluster_to_goal", to_goal, 1 - first)]
    return SchemeRun(learners, policy, lambda: GoalClusterReached(make_env(cfg), cc, goal))


SCHEME = Scheme("cluster", families=MAZE, colour="#9467bd", build=build)
