import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from pcrl.envs.gridworld import GridWorld, observation_table
from pcrl.envs.maze import Maze

MAZE = Maze.parse("""
######
#..#G#
#....#
######
""")


def test_passes_gymnasium_env_checker():
    check_env(GridWorld(MAZE), skip_render_check=True)


def test_layers_are_walls_goal_agent():
    env = GridWorld(MAZE)
    obs, info = env.reset(seed=0, options={"cell": (2, 1)})
    assert obs.shape == (4, 6, 3) and obs.dtype == np.float32
    assert (obs[..., 0] == MAZE.walls).all()
    assert obs[..., 1].sum() == 1 and obs[1, 4, 1] == 1
    assert obs[..., 2].sum() == 1 and obs[2, 1, 2] == 1
    assert info["cell"] == (2, 1)


def test_walls_block_moves():
    env = GridWorld(MAZE)
    env.reset(seed=0, options={"cell": (1, 2)})
    _, reward, terminated, truncated, info = env.step(1)  # right: wall at (1, 3)
    assert info["cell"] == (1, 2) and reward == 0 and not terminated and not truncated
    assert env.step(0)[4]["cell"] == (1, 2)  # up: outer wall


def test_reaching_goal_pays_one_and_terminates():
    env = GridWorld(MAZE)
    env.reset(seed=0, options={"cell": (2, 4)})
    _, reward, terminated, truncated, info = env.step(0)
    assert (reward, terminated, truncated, info["cell"]) == (1.0, True, False, (1, 4))


def test_goal_does_not_terminate_exploration():
    env = GridWorld(MAZE, goal_terminates=False)
    env.reset(seed=0, options={"cell": (2, 4)})
    _, reward, terminated, _, _ = env.step(0)
    assert reward == 1.0 and not terminated


def test_truncates_at_max_steps():
    env = GridWorld(MAZE, max_steps=3)
    env.reset(seed=0, options={"cell": (1, 1)})
    flags = [env.step(3)[3] for _ in range(3)]  # walk into the wall
    assert flags == [False, False, True]


def test_spawns_are_seeded_free_and_never_the_goal():
    env = GridWorld(MAZE)
    cells = [env.reset(seed=s)[1]["cell"] for s in range(200)]
    assert MAZE.goal not in cells
    assert all(not MAZE.walls[c] for c in cells)
    assert len(set(cells)) == MAZE.n_free - 1
    assert cells == [GridWorld(MAZE).reset(seed=s)[1]["cell"] for s in range(200)]


def test_spawn_cells_restrict_the_start():
    env = GridWorld(MAZE, spawn_cells=[(2, 1), (2, 2)])
    assert {env.reset(seed=s)[1]["cell"] for s in range(50)} == {(2, 1), (2, 2)}
    with pytest.raises(ValueError, match="walls, the goal"):
        GridWorld(MAZE, spawn_cells=[(0, 0)])


def test_custom_ascii_maze_via_gym_make():
    maze = Maze.parse("#########\n#G......#\n#########")
    env = gym.make("pcrl/GridWorld-v0", maze=maze, max_steps=10)
    obs, info = env.reset(seed=1)
    assert obs.shape == (3, 9, 3)
    for _ in range(10):
        obs, reward, terminated, truncated, info = env.step(3)  # always left, towards the goal
        if terminated or truncated:
            break
    assert terminated and info["cell"] == (1, 1)


def test_observation_table_matches_env():
    table = observation_table(MAZE)
    env = GridWorld(MAZE)
    for k, cell in enumerate(MAZE.free_cells):
        obs, _ = env.reset(seed=0, options={"cell": tuple(cell)})
        assert (table[k] == obs).all()
