"""Environments, built from an env block of ``params.yaml`` by its ``kind``.

| kind | class | based on |
|---|---|---|
| ``gridworld`` | :class:`GridWorld` | an ASCII maze (``pcrl.maze``) |
| ``pendulum`` | :class:`Pendulum` | Gymnasium ``Pendulum-v1`` |
| ``reacher`` | :class:`Reacher` | Gymnasium ``Reacher-v5`` |
| ``halfcheetah`` | :class:`HalfCheetah` | Gymnasium ``HalfCheetah-v5``, x kept in the observation |
| ``antmaze`` | :class:`AntMaze` | Gymnasium's Ant in a maze with a thin wall, driven by a frozen walker |

``GridWorld`` is also registered with Gymnasium as ``pcrl/GridWorld-v0``
(``gym.make("pcrl/GridWorld-v0", maze=Maze.parse(text))``).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym

from pcrl.config import AntMazeEnv, EnvConfig, GridWorldEnv
from pcrl.data import StepSchema
from pcrl.envs.antmaze import AntMaze, MazeGeometry
from pcrl.envs.gridworld import GridWorld
from pcrl.envs.halfcheetah import HalfCheetah
from pcrl.envs.pendulum import Pendulum
from pcrl.envs.reacher import Reacher
from pcrl.envs.task import SparseGoalTask
from pcrl.errors import ConfigError, DataError, MazeError
from pcrl.maze import Maze
from pcrl.walker import Policy

gym.register("pcrl/GridWorld-v0", entry_point="pcrl.envs.gridworld:GridWorld")

__all__ = [
    "AntMaze",
    "GridWorld",
    "HalfCheetah",
    "Maze",
    "MazeError",
    "Pendulum",
    "Reacher",
    "SparseGoalTask",
    "WALKER_FILE",
    "ground_truth",
    "load_walker",
    "walker_for",
    "make_env",
    "maze_of",
    "step_schema",
    "tracked_fields",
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


def make_env(cfg: EnvConfig, walker: Policy | None = None, **kwargs: Any) -> GridWorld | SparseGoalTask | AntMaze:
    """The task environment of ``cfg``; keyword arguments override the task block's (e.g.
    ``max_steps`` for collection) or go to the constructor (``goal_terminates``, ``spawn_cells``).
    AntMaze steps with ``walker`` (:class:`pcrl.walker.FrozenWalker`); without one it can be
    reset and asked for goals and distances, not stepped."""
    if cfg.kind == "antmaze":
        return make_antmaze(cfg, walker, **kwargs)
    task = {**cfg.task.model_dump(), **kwargs}
    if cfg.kind == "gridworld":
        task.pop("maze")
        return GridWorld(maze_of(cfg), **task)
    return CONTROL_TASKS[cfg.kind](**task)


def make_antmaze(cfg: AntMazeEnv, walker: Policy | None, start_anywhere: bool = False, **kwargs: Any) -> AntMaze:
    """``start_anywhere``: episodes start in any free cell, not only the ``S`` cells (exploration)."""
    t = cfg.task
    geometry = geometry_of(cfg)
    if start_anywhere:
        geometry = dataclasses.replace(geometry, start_cells=tuple(map(tuple, geometry.maze.free_cells)))
    args = {
        "low_level_steps": t.low_level_steps,
        "max_steps": t.max_steps,
        "start_noise": t.start_noise,
        "contact_forces": t.contact_forces,
        "wall_height": t.wall_height,
        "recover_fallen": t.recover_fallen,
        **kwargs,
    }
    return AntMaze(walker if walker is not None else _no_walker, geometry, **args)


WALKER_FILE = "walker.pt"
"""The frozen walker inside the train_walker stage's output folder."""


def load_walker(folder: str | Path) -> Policy | None:
    """The frozen walker the train_walker stage left in ``folder``; None for an env without one."""
    from pcrl.walker import FrozenWalker

    folder = Path(folder)
    if (folder / "none.json").is_file():
        return None
    return FrozenWalker(folder / WALKER_FILE)


def walker_for(cfg: EnvConfig, folder: str | Path | None) -> Policy | None:
    """The walker an env steps with: AntMaze's from ``folder`` (which it needs), None otherwise.

    Raises:
        ConfigError: an AntMaze without a walker folder.
        DataError: a missing or damaged walker file.
    """
    if cfg.kind != "antmaze":
        return None
    if folder is None:
        raise ConfigError("antmaze needs its walker: pass --walker models/<env>/walker (the train_walker stage)")
    walker = load_walker(folder)
    if walker is None:
        raise DataError(f"{folder}: holds no walker (train_walker ran for an env without one)")
    return walker


def geometry_of(cfg: AntMazeEnv) -> MazeGeometry:
    return cfg.task.geometry()  # built once per maze, when the params were validated


def maze_view(cfg: AntMazeEnv) -> tuple[tuple[Any, ...], tuple[float, float, float, float]]:
    """AntMaze from above, for figures: its wall boxes ``(centre, half sizes, yaw)`` and the free
    cells with half a cell of wall around them as ``(x0, x1, y0, y1)``."""
    geometry = geometry_of(cfg)
    centres = geometry.cell_center(geometry.maze.free_cells)
    margin = cfg.task.cell_size
    (x0, y0), (x1, y1) = centres.min(axis=0) - margin, centres.max(axis=0) + margin
    return tuple(geometry.boxes), (float(x0), float(x1), float(y0), float(y1))


def _no_walker(states: Any, commands: Any) -> Any:
    raise RuntimeError("this AntMaze was built without a walker (make_env(cfg, walker=FrozenWalker(path)))")


def step_schema(cfg: EnvConfig) -> StepSchema:
    """What a collected step of this environment holds."""
    if cfg.kind == "gridworld":
        shape = maze_of(cfg).shape
        return StepSchema(obs_shape=(*shape, 3), action_dim=None, truth={"row": "int32", "col": "int32"})
    env = make_env(cfg)
    return StepSchema(
        obs_shape=env.observation_space.shape,
        action_dim=env.action_space.shape[0],
        truth={name: "float32" for name in env.truth_fields},
    )


def ground_truth(cfg: EnvConfig) -> Callable[[dict[str, Any]], dict[str, Any]]:
    """The ground-truth fields of a step, from the env's ``info``."""
    if cfg.kind == "gridworld":
        return _cell
    fields = AntMaze.truth_fields if cfg.kind == "antmaze" else CONTROL_TASKS[cfg.kind].truth_fields
    return lambda info: {name: info[name] for name in fields}


def tracked_fields(cfg: EnvConfig) -> tuple[str, ...]:
    """The truth fields evaluation records at episode end (:attr:`SparseGoalTask.tracked`); none
    for the mazes."""
    return CONTROL_TASKS[cfg.kind].tracked if cfg.kind in CONTROL_TASKS else ()


def _cell(info: dict[str, Any]) -> dict[str, Any]:
    row, col = info["cell"]
    return {"row": row, "col": col}
