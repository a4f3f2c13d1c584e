import numpy as np

from pcrl.envs.gridworld import GridWorld
from pcrl.evaluation import evaluate
from pcrl.maze import MOVES, Maze

MAZE = Maze.parse("#######\n#.#...#\n#.#.#.#\n#...#G#\n#######")


def shortest_path_policy(obs, infos):
    """Moves to the neighbour closest to the goal (an oracle that always succeeds)."""
    dist = MAZE.path_lengths()[MAZE.index[MAZE.goal]]
    actions = []
    for info in infos:
        options = [(dist[MAZE.index[MAZE.step(info["cell"], a)]], a) for a in range(len(MOVES))]
        actions.append(min(options)[1])
    return np.array(actions)


def test_oracle_succeeds_everywhere_in_the_fewest_steps():
    ev = evaluate(shortest_path_policy, lambda: GridWorld(MAZE), episodes=30, seed=0)
    starts = [GridWorld(MAZE).reset(seed=i)[1]["cell"] for i in range(30)]
    optimal = np.mean([MAZE.path_lengths()[MAZE.index[s], MAZE.index[MAZE.goal]] for s in starts])
    assert ev.success_rate == 1.0 and ev.sparse_return == 1.0
    assert ev.mean_steps == ev.steps_to_goal == optimal


def test_a_policy_that_never_moves_fails_with_full_horizon():
    ev = evaluate(lambda obs, infos: np.zeros(len(obs), int), lambda: GridWorld(MAZE, max_steps=7), 10, 0)
    assert (ev.success_rate, ev.sparse_return, ev.mean_steps, ev.steps_to_goal) == (0.0, 0.0, 7.0, None)


def test_same_seed_same_numbers():
    rng = np.random.default_rng(0)
    table = rng.integers(4, size=(5, 7))
    act = lambda obs, infos: np.array([table[i["cell"]] for i in infos])  # noqa: E731
    a = evaluate(act, lambda: GridWorld(MAZE), 20, seed=5)
    b = evaluate(act, lambda: GridWorld(MAZE), 20, seed=5)
    assert a == b
