"""Environments, built from an env block of ``params.yaml``.

``GridWorld`` is also registered with Gymnasium as ``pcrl/GridWorld-v0``
(``gym.make("pcrl/GridWorld-v0", maze=Maze.parse(text))``).
"""

from __future__ import annotations

import functools
from typing import Any

import gymnasium as gym

from pcrl.config import EnvConfig
from pcrl.data import StepSchema
from pcrl.envs.gridworld import GridWorld
from pcrl.errors import MazeError
from pcrl.maze import Maze

gym.register("pcrl/GridWorld-v0", entry_point="pcrl.envs.gridworld:GridWorld")

__all__ = ["GridWorld", "Maze", "MazeError", "ground_truth", "make_env", "maze_of", "step_schema"]


def maze_of(cfg: EnvConfig) -> Maze:
    return _parse(cfg.gridworld.maze)


@functools.lru_cache(maxsize=16)
def _parse(text: str) -> Maze:  # evaluation builds many envs of one maze
    return Maze.parse(text)


def make_env(cfg: EnvConfig, **kwargs: Any) -> GridWorld:
    """The task environment of ``cfg`` (extra keyword arguments go to its constructor)."""
    kwargs.setdefault("max_steps", cfg.gridworld.max_steps)
    return GridWorld(maze_of(cfg), **kwargs)


def step_schema(cfg: EnvConfig) -> StepSchema:
    """What a collected step of this environment holds."""
    shape = maze_of(cfg).shape
    return StepSchema(obs_shape=(*shape, 3), action_dim=None, truth={"row": "int32", "col": "int32"})


def ground_truth(info: dict[str, Any]) -> dict[str, Any]:
    """The ground-truth fields of a step, from the env's ``info``."""
    row, col = info["cell"]
    return {"row": row, "col": col}
