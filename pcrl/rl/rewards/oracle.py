"""``oracle``: the ``potential`` scheme with Φ from the task's true distance to the goal, the ceiling
of what a learned distance can give (:mod:`pcrl.rl.rewards.potential`).

The true distance is the task's ``goal_distance``: the shortest path in moves on a GridWorld maze,
the shortest path through the maze on AntMaze, the task's own distance on the other control envs
(Pendulum's angle from upright, Reacher's fingertip to target, HalfCheetah's x to the finish line).
No learned model is read.
"""

from __future__ import annotations

from pcrl.envs import make_env
from pcrl.rl.rewards import ANY, Scheme, SchemeRun, Trainer
from pcrl.rl.rewards.potential import potential_run


def build(trainer: Trainer) -> SchemeRun:
    task = make_env(trainer.env)
    return potential_run(trainer, "oracle", task.goal_distance, task)


SCHEME = Scheme("oracle", families=ANY, colour="#000000", build=build)
