"""GridWorld: a point agent in an ASCII maze with a sparse goal reward (paper §5.1, Appendix A.1).

## Observation
``Box(0, 1, (H, W, 3), float32)``, three binary layers:

| layer | content |
|---|---|
| 0 | walls |
| 1 | the goal cell |
| 2 | the agent's cell |

## Action
``Discrete(4)``: 0 up, 1 right, 2 down, 3 left. A move into a wall or off the grid leaves the
agent where it is.

## Reward
1 on the step the agent enters the goal cell, 0 otherwise.

## Start state
A free cell other than the goal, uniform at random (or uniform over ``spawn_cells``; the task's
``spawn: far`` keeps the far third of the path distance to the goal, :func:`far_cells`).

## Episode end
Terminated on reaching the goal; truncated after ``max_steps`` steps (100 in the paper). With
``goal_terminates=False`` (random exploration for CPC) the goal is an ordinary cell that still
pays 1 on entry: otherwise the goal state never appears in the data and its embedding, hence its
cluster, would be arbitrary.

``info["cell"]`` is the agent's ``(row, col)``: the ground truth used by evaluation and the cluster
reward. ``info["is_success"]`` says whether this step reached the goal (False after ``reset``):
what evaluation counts as success.

>>> env = GridWorld(Maze.parse("#####\\n#..G#\\n#####"))
>>> obs, info = env.reset(seed=0, options={"cell": (1, 2)})
>>> _, reward, terminated, _, info = env.step(1)
>>> reward, terminated, info["cell"]
(1.0, True, (1, 3))
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from pydantic import model_validator

from pcrl.config import Block, EnvBlock, PositiveInt
from pcrl.data.trajectories import StepSchema
from pcrl.envs.kind import Kind, band_of
from pcrl.envs.maze import Maze
from pcrl.errors import MazeError


class GridWorld(gym.Env[np.ndarray, np.int64]):
    metadata = {"render_modes": ["rgb_array"]}

    def __init__(
        self,
        maze: Maze,
        max_steps: int = 100,
        spawn_cells: Iterable[tuple[int, int]] | None = None,
        goal_terminates: bool = True,
        render_mode: str | None = None,
    ) -> None:
        if max_steps <= 0:
            raise ValueError(f"max_steps must be positive, got {max_steps}")
        self.maze = maze
        self.max_steps = max_steps
        self.goal_terminates = goal_terminates
        self.render_mode = render_mode
        cells = [tuple(map(int, c)) for c in maze.free_cells if tuple(c) != maze.goal]
        if spawn_cells is not None:
            wanted = {tuple(map(int, c)) for c in spawn_cells}
            unknown = wanted - set(cells)
            if unknown:
                raise ValueError(f"spawn cells {sorted(unknown)} are walls, the goal or off the grid")
            cells = [c for c in cells if c in wanted]
            if not cells:
                raise ValueError("spawn_cells is empty")
        self.spawn_cells: list[tuple[int, int]] = cells
        self._observations = observation_table(maze)
        self._to_goal = maze.path_lengths()[maze.index[maze.goal]]  # moves from each free cell
        self.observation_space = gym.spaces.Box(0.0, 1.0, (*maze.shape, 3), np.float32)
        self.action_space = gym.spaces.Discrete(4)
        self.cell: tuple[int, int] = cells[0]
        self._t = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if options and "cell" in options:
            self.cell = tuple(options["cell"])  # type: ignore[assignment]
        else:
            self.cell = self.spawn_cells[int(self.np_random.integers(len(self.spawn_cells)))]
        self._t = 0
        return self._obs(), {"cell": self.cell, "is_success": False}

    def step(self, action: np.int64 | int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self.cell = self.maze.step(self.cell, int(action))
        self._t += 1
        on_goal = self.cell == self.maze.goal
        terminated = on_goal and self.goal_terminates
        truncated = not terminated and self._t >= self.max_steps
        return self._obs(), float(on_goal), terminated, truncated, {"cell": self.cell, "is_success": on_goal}

    def _obs(self) -> np.ndarray:
        return self._observations[self.maze.index[self.cell]].copy()

    # What the distance-based reward schemes need (batched, like pcrl.envs.task.SparseGoalTask)
    def cells_of(self, obs: np.ndarray) -> np.ndarray:
        """The free-cell index (row of ``maze.free_cells``) of the agent in each observation ``(N, H, W, 3)``."""
        flat = np.asarray(obs).reshape(len(obs), -1, 3)[:, :, 2].argmax(axis=1)
        return self.maze.flat_index[flat]

    def every_state(self) -> np.ndarray:
        """The observation of the agent on each free cell, ``(N, H, W, 3)`` (row of ``maze.free_cells``)."""
        return self._observations.copy()

    def goal_states(self, obs: np.ndarray) -> np.ndarray:
        """``(N, 1, H, W, 3)``: the agent standing on the goal."""
        goal = self._observations[self.maze.index[self.maze.goal]]
        return np.broadcast_to(goal, (len(obs), 1, *goal.shape)).copy()

    def goal_key(self, obs: np.ndarray) -> np.ndarray:
        """None of the observation: the goal is the same for every state."""
        return np.zeros((len(obs), 0), dtype=np.float32)

    def goal_distance(self, obs: np.ndarray) -> np.ndarray:
        """Shortest-path moves from the agent's cell to the goal, ``(N,)``."""
        return self._to_goal[self.cells_of(obs)]

    def action_penalty(self, action: np.ndarray) -> np.ndarray:
        return np.zeros(len(action))

    def render(self) -> np.ndarray:
        """An RGB image, one pixel per cell: walls black, goal green, agent blue."""
        img = np.full((*self.maze.shape, 3), 255, np.uint8)
        img[self.maze.walls] = 0
        img[self.maze.goal] = (0, 170, 0)
        img[self.cell] = (30, 60, 220)
        return img


def observation_table(maze: Maze) -> np.ndarray:
    """The observation of the agent standing on each free cell, ``(N, H, W, 3)`` float32.

    The walls and goal layers never change, so every observation is precomputed once and a step
    only copies a row.
    """
    base = np.zeros((*maze.shape, 3), np.float32)
    base[..., 0] = maze.walls
    base[(*maze.goal, 1)] = 1.0
    table = np.repeat(base[None], maze.n_free, axis=0)
    rows, cols = maze.free_cells.T
    table[np.arange(maze.n_free), rows, cols, 2] = 1.0
    return table


def mean_observation(maze: Maze) -> np.ndarray:
    """The mean observation over the free cells, ``(H, W, 3)``: the wall and goal layers as they
    are, the agent layer ``1 / N`` on each free cell (the ``centred`` input subtracts it)."""
    return observation_table(maze).mean(axis=0)


def far_cells(maze: Maze) -> list[tuple[int, int]]:
    """The free cells in the far third of the path distance to the goal (:func:`band_of`)."""
    to_goal = maze.path_lengths()[maze.index[maze.goal]]
    far = band_of(to_goal, float(to_goal.max())) == 2
    return [tuple(map(int, c)) for c in maze.free_cells[far]]


# The kind -------------------------------------------------------------------------------------
class GridWorldTask(Block):
    maze: str
    """The ASCII layout: ``#`` wall, ``.`` free, ``G`` goal (see ``pcrl.envs.maze``)."""
    max_steps: PositiveInt
    """Task horizon: an episode is truncated after this many steps (paper Table A.1: 100)."""
    spawn: Literal["all", "far"]
    """Where an episode starts: ``all`` free cells but the goal (the paper), or only the ``far``
    third of the path distance to the goal (:func:`far_cells`). Random exploration for CPC starts
    anywhere either way."""

    @model_validator(mode="after")
    def _maze_is_valid(self) -> GridWorldTask:
        try:
            parse_maze(self.maze)
        except MazeError as err:
            raise ValueError(f"{err.key}: {err}") from None
        return self


class GridWorldEnv(EnvBlock):
    kind: Literal["gridworld"]
    task: GridWorldTask


@functools.lru_cache(maxsize=16)
def parse_maze(text: str) -> Maze:
    """The maze of an ASCII layout, parsed once (evaluation builds many envs of one maze)."""
    return Maze.parse(text)


class GridWorldKind(Kind):
    """A point agent in an ASCII maze: every free cell is a state."""

    name, config, family = "gridworld", GridWorldEnv, "maze"
    distance_label = "true distance (shortest path, moves)"

    def make_env(self, cfg: GridWorldEnv, walker: Any = None, **overrides: Any) -> GridWorld:
        task = {**cfg.task.model_dump(), **overrides}
        maze = parse_maze(task.pop("maze"))
        if task.pop("spawn") == "far" and "spawn_cells" not in task:  # a scheme's own starts win
            task["spawn_cells"] = far_cells(maze)
        return GridWorld(maze, **task)

    def explore_overrides(self, cfg: GridWorldEnv) -> dict[str, Any]:
        return {"spawn": "all"}

    def mean_observation(self, cfg: GridWorldEnv) -> np.ndarray:
        return mean_observation(parse_maze(cfg.task.maze))

    def largest_goal_distance(self, cfg: GridWorldEnv) -> float:
        maze = parse_maze(cfg.task.maze)
        return float(maze.path_lengths()[maze.index[maze.goal]].max())

    def step_schema(self, cfg: GridWorldEnv) -> StepSchema:
        shape = parse_maze(cfg.task.maze).shape
        return StepSchema(obs_shape=(*shape, 3), action_dim=None, truth={"row": "int32", "col": "int32"})

    def ground_truth(self, cfg: GridWorldEnv) -> Callable[[dict[str, Any]], dict[str, Any]]:
        return _cell

    def tracked_fields(self, cfg: GridWorldEnv) -> tuple[str, ...]:
        return ()

    def cells(self, cfg: GridWorldEnv) -> Maze:
        return parse_maze(cfg.task.maze)


def _cell(info: dict[str, Any]) -> dict[str, Any]:
    row, col = info["cell"]
    return {"row": row, "col": col}


KIND = GridWorldKind()
