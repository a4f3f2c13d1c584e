"""Environments, built from an env block of ``params.yaml`` by its ``kind``.

| kind | class | based on |
|---|---|---|
| ``gridworld`` | :class:`GridWorld` | an ASCII maze (``pcrl.maze``) |
| ``pendulum`` | :class:`Pendulum` | Gymnasium ``Pendulum-v1`` |
| ``reacher`` | :class:`Reacher` | Gymnasium ``Reacher-v5`` |
| ``halfcheetah`` | :class:`HalfCheetah` | Gymnasium ``HalfCheetah-v5``, x kept in the observation |

``GridWorld`` is also registered with Gymnasium as ``pcrl/GridWorld-v0``
(``gym.make("pcrl/GridWorld-v0", maze=Maze.parse(text))``).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import gymnasium as gym

from pcrl.config import EnvConfig, GridWorldEnv
from pcrl.data import StepSchema
from pcrl.envs.gridworld import GridWorld
from pcrl.envs.halfcheetah import HalfCheetah
from pcrl.envs.pendulum import Pendulum
from pcrl.envs.reacher import Reacher
from pcrl.envs.task import SparseGoalTask
from pcrl.errors import MazeError
from pcrl.maze import Maze

gym.register("pcrl/GridWorld-v0", entry_point="pcrl.envs.gridworld:GridWorld")

__all__ = [
    "GridWorld",
    "HalfCheetah",
    "Maze",
    "MazeError",
    "Pendulum",
    "Reacher",
    "SparseGoalTask",
    "ground_truth",
    "make_env",
    "maze_of",
    "step_schema",
]

CONTROL_TASKS: dict[str, type[SparseGoalTask]] = {
    "pendulum": Pendulum,
    "reacher": Reacher,
    "halfcheetah": HalfCheetah,
}


def maze_of(cfg: GridWorldEnv) -> Maze:
    return _parse(cfg.task.maze)


@functools.lru_cache(maxsize=16)
def _parse(text: str) -> Maze:  # evaluation builds many envs of one maze
    return Maze.parse(text)


def make_env(cfg: EnvConfig, **kwargs: Any) -> GridWorld | SparseGoalTask:
    """The task environment of ``cfg``; keyword arguments override the task block's (e.g.
    ``max_steps`` for collection) or go to the constructor (``goal_terminates``, ``spawn_cells``)."""
    task = {**cfg.task.model_dump(), **kwargs}
    if cfg.kind == "gridworld":
        task.pop("maze")
        return GridWorld(maze_of(cfg), **task)
    return CONTROL_TASKS[cfg.kind](**task)


def step_schema(cfg: EnvConfig) -> StepSchema:
    """What a collected step of this environment holds."""
    if cfg.kind == "gridworld":
        shape = maze_of(cfg).shape
        return StepSchema(obs_shape=(*shape, 3), action_dim=None, truth={"row": "int32", "col": "int32"})
    task = CONTROL_TASKS[cfg.kind]
    env = make_env(cfg)
    return StepSchema(
        obs_shape=env.observation_space.shape,
        action_dim=env.action_space.shape[0],
        truth={name: "float32" for name in task.truth_fields},
    )


def ground_truth(cfg: EnvConfig) -> Callable[[dict[str, Any]], dict[str, Any]]:
    """The ground-truth fields of a step, from the env's ``info``."""
    if cfg.kind == "gridworld":
        return _cell
    fields = CONTROL_TASKS[cfg.kind].truth_fields
    return lambda info: {name: info[name] for name in fields}


def _cell(info: dict[str, Any]) -> dict[str, Any]:
    row, col = info["cell"]
    return {"row": row, "col": col}
