"""``cluster_potential``: ``cluster_bonus`` in potential form (GridWorld). The sparse reward plus
``γΦ(s') − Φ(s)`` with Φ = ``ppo.cluster_bonus`` inside the goal's cluster and 0 outside
(:class:`pcrl.rl.rewards.potential.PotentialShaping`, its episode ends included): entering the
cluster pays the bonus, leaving it takes the bonus back, so, unlike ``cluster_bonus``, the optimal
policy is the sparse task's (Ng et al. 1999) and no flag of "bonus still to come" is needed.
"""

from __future__ import annotations

import numpy as np

from pcrl.envs import make_env
from pcrl.errors import DataError
from pcrl.rl.rewards import MAZE, Learner, Scheme, SchemeRun, Trainer
from pcrl.rl.rewards.potential import PotentialShaping


def build(trainer: Trainer) -> SchemeRun:
    if trainer.clusters is None:
        raise DataError("the cluster_potential scheme needs the cluster stage's output (models/<env>/clusters.json)")
    cfg, ppo = trainer.env, trainer.ppo_config
    task = make_env(cfg)
    cells = [tuple(map(int, c)) for c in task.maze.free_cells]
    goal = trainer.clusters.goal_cluster
    inside = np.array([trainer.clusters.cell_cluster[c] == goal for c in cells], dtype=np.float64)

    def potential(obs: np.ndarray) -> np.ndarray:
        return ppo.cluster_bonus * inside[task.cells_of(obs)]

    def wrap(venv):
        return PotentialShaping(venv, potential, ppo.gamma, ppo.cluster_bonus)

    model = trainer.learner(lambda: make_env(cfg), trainer.seed, wrap=wrap)
    act = trainer.greedy(model)
    return SchemeRun([Learner("cluster_potential", model, 1.0)], lambda obs, infos: act(obs), lambda: make_env(cfg))


SCHEME = Scheme("cluster_potential", families=MAZE, colour="#8c564b", build=build)
