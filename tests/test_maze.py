import numpy as np
import pytest

from pcrl.envs.maze import Maze
from pcrl.errors import MazeError


def test_parse_finds_goal_and_free_cells():
    maze = Maze.parse("#####\n#.#G#\n#...#\n#####")
    assert maze.goal == (1, 3)
    assert maze.shape == (4, 5)
    assert maze.n_free == 5
    assert maze.walls[1, 2] and not maze.walls[1, 1]


def test_path_lengths_go_around_walls():
    maze = Maze.parse("#####\n#.#G#\n#...#\n#####")
    d = maze.path_lengths()
    a, g = maze.index[(1, 1)], maze.index[(1, 3)]
    assert d[a, g] == 4  # down, right, right, up: the wall between them is no shortcut
    assert np.allclose(d, d.T) and (np.diag(d) == 0).all()


def test_step_blocks_walls_and_border():
    maze = Maze.parse("#..G")
    assert maze.step((0, 1), 3) == (0, 1)  # wall to the left
    assert maze.step((0, 1), 0) == (0, 1)  # off the grid
    assert maze.step((0, 1), 1) == (0, 2)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "empty"),
        ("####\n#..#\n###", "not rectangular"),
        ("####\n#..#\n####", "exactly one goal"),
        ("####\n#GG#\n####", "exactly one goal"),
        ("####\n#.x#\n#G.#", "unknown characters"),
        ("#####\n#.#G#\n#####", "disconnected"),
        ("###\n#G#\n###", "at least one free cell"),
    ],
)
def test_bad_layouts_raise_clear_errors(text, message):
    with pytest.raises(MazeError, match=message):
        Maze.parse(text)
