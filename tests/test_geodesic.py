"""Global distances from the walks: the state graph, its subsampling and the head fitted to it."""

import numpy as np
import pytest
import torch
from conftest import shipped
from scipy import stats

from pcrl.config import GeodesicConfig, QrlConfig, TemporalConfig
from pcrl.envs.maze import Maze
from pcrl.errors import ConfigError
from pcrl.representation.geodesic import fit_geodesic, fit_qrl, fit_temporal, make_head, state_graph, subsample


def _corridor_walks(length: int, walks: int, steps: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Random walks on a corridor of ``length`` cells, one-hot states ``(N, length)``."""
    rng = np.random.default_rng(seed)
    cells, episode = [], []
    for w in range(walks):
        cell = int(rng.integers(length))
        for _ in range(steps):
            cells.append(cell)
            episode.append(w)
            cell = int(np.clip(cell + rng.choice([-1, 1]), 0, length - 1))
    return np.eye(length, dtype=np.float32)[cells], np.array(episode)


def test_subsample_keeps_every_mth_row_of_each_walk_and_the_steps_between():
    episode = np.array([0] * 7 + [1] * 5)
    rows, gap = subsample(episode, states=6)  # 12 rows -> stride 2
    assert rows.tolist() == [0, 2, 4, 6, 7, 9, 11]
    assert gap.tolist() == [0, 2, 2, 2, 0, 2, 2]  # a walk's first kept row has no edge back
    rows, gap = subsample(episode, states=100)
    assert rows.tolist() == list(range(12)) and gap.tolist() == [0] + [1] * 6 + [0] + [1] * 4


def test_recurring_states_make_the_walks_graph_exact():
    obs, episode = _corridor_walks(length=30, walks=40, steps=30, seed=0)
    rows, gap = subsample(episode, states=len(episode))
    z = np.random.default_rng(1).normal(size=(len(rows), 4))  # the latent plays no part at 0 neighbours
    graph = state_graph(obs[rows], z[rows], gap, neighbours=0)
    cells = np.argmax(np.unique(obs[rows], axis=0), axis=1)  # nodes come in np.unique's order
    assert np.array_equal(graph.distances, np.abs(cells[:, None] - cells[None]).astype(float))


def test_walks_that_never_meet_are_refused_and_latent_neighbours_join_them():
    # two walks along one line, 0.1 apart per step, the second offset by half a step: they pass
    # the same places but no state recurs
    x = np.r_[np.arange(50) * 0.1, np.arange(50) * 0.1 + 0.05]
    obs, episode = x[:, None].astype(np.float32), np.repeat([0, 1], 50)
    rows, gap = subsample(episode, states=len(episode))
    with pytest.raises(ConfigError, match=r"cpc\.geodesic\.neighbours: .* 2 pieces"):
        state_graph(obs[rows], obs[rows], gap, neighbours=0)
    graph = state_graph(obs[rows], obs[rows], gap, neighbours=2)
    assert np.isfinite(graph.distances).all()
    # nodes come sorted (np.unique): along the line the distance from the first only grows, by half a
    # step per 0.05 (the latent distance per step along the walks is 0.1)
    assert (np.diff(graph.distances[0]) > 0).all()
    assert np.isclose(graph.distances[0, -2], 49.0)  # x = 4.9, the first walk's last state


def test_the_head_learns_the_graph_distances():
    obs, episode = _corridor_walks(length=25, walks=30, steps=40, seed=2)
    rows, gap = subsample(episode, states=len(episode))
    graph = state_graph(obs[rows], obs[rows], gap, neighbours=0)
    cfg = shipped(GeodesicConfig, states=len(episode), neighbours=0, dimensions=2, fit_steps=1500)
    head = make_head(graph.z.shape[1], cfg)
    fit = fit_geodesic(head, graph.z, graph.distances, cfg, seed=0)
    with torch.no_grad():
        y = head(torch.from_numpy(graph.z)).numpy()
    fitted = np.linalg.norm(y[:, None] - y[None], axis=-1)
    iu = np.triu_indices(len(y), 1)
    assert stats.spearmanr(fitted[iu], graph.distances[iu]).statistic > 0.99
    assert fit.states == 25 and fit.diameter == 24 and fit.stress < 0.05
    assert np.isclose(fitted.max(), 2.0, rtol=0.1)  # scaled to the unit sphere's diameter


def test_regions_count_the_connected_pieces_of_each_cluster():
    maze = Maze.parse("#######\n#.....#\n#.###.#\n#..G..#\n#######")
    labels = np.zeros(maze.n_free, dtype=int)
    for k, (r, c) in enumerate(maze.free_cells):
        labels[k] = 1 if r == 1 and c in (1, 5) else 2 if (r, c) == (3, 3) else 0  # two far corners share 1
    # 0 is cut by 1 and 2 into the top row's middle, the left and the right: 3 pieces
    assert maze.regions(labels, 4) == [3, 2, 1, 0]


def _u_walks(arm: int, walks: int, steps: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random walks along a U of two arms ``arm`` points long, 1 apart, joined at the bottom by one
    step: a point on the left arm is 1 away from its twin on the right in the plane and 2 y + 1 steps
    away along the U. Returns the points ``(N, 2)``, their walk and their position along the U."""
    path = np.r_[[(0.0, y) for y in range(arm - 1, -1, -1)], [(1.0, y) for y in range(arm)]]
    rng = np.random.default_rng(seed)
    at, episode = [], []
    for w in range(walks):
        i = int(rng.integers(len(path)))
        for _ in range(steps):
            at.append(i)
            episode.append(w)
            i = int(np.clip(i + rng.choice([-1, 1]), 0, len(path) - 1))
    at = np.array(at)
    return path[at].astype(np.float32), np.array(episode), at


def _head_against_steps(head, z: np.ndarray, at: np.ndarray):
    """The head's distances between the walks' distinct points, their true distances in steps
    along the U, the pairs' upper-triangle indices, and each point's first row."""
    points, first = np.unique(at, return_index=True)
    with torch.no_grad():
        y = head(torch.from_numpy(z[first])).numpy()
    learnt = np.linalg.norm(y[:, None] - y[None], axis=-1)
    steps = np.abs(points[:, None] - points[None]).astype(float)
    return learnt, steps, np.triu_indices(len(points), 1), first


def test_the_temporal_head_learns_steps_along_the_walks_not_the_inputs_geometry():
    z, episode, at = _u_walks(arm=12, walks=150, steps=60, seed=0)
    cfg = shipped(TemporalConfig, 
        method="temporal", dimensions=4, fit_steps=800, batch_size=128, learning_rate=1e-3, target_rate=0.1
    )
    head = make_head(z.shape[1], cfg)
    fit = fit_temporal(head, z, episode, cfg, seed=0, progress=False)
    learnt, steps, iu, first = _head_against_steps(head, z, at)
    plane = np.linalg.norm(z[first][:, None] - z[first][None], axis=-1)
    assert stats.spearmanr(plane[iu], steps[iu]).statistic < 0.5  # the input's geometry misleads
    assert stats.spearmanr(learnt[iu], steps[iu]).statistic > 0.9
    assert np.isclose(learnt.max(), 2.0, rtol=1e-4)  # every collected state measured: diameter exactly 2
    assert 18 < fit.diameter < 30 and np.isfinite(fit.loss)  # 23 steps end to end


def test_the_temporal_fit_is_repeatable_and_needs_walks_that_move():
    z, episode, _ = _u_walks(arm=5, walks=20, steps=10, seed=1)
    cfg = shipped(TemporalConfig, method="temporal", dimensions=2, fit_steps=20, batch_size=16)
    a, b = torch.manual_seed(0) and make_head(2, cfg), torch.manual_seed(0) and make_head(2, cfg)
    fit_temporal(a, z, episode, cfg, seed=3, progress=False)
    fit_temporal(b, z, episode, cfg, seed=3, progress=False)
    assert all(torch.equal(p, q) for p, q in zip(a.state_dict().values(), b.state_dict().values()))
    with pytest.raises(ConfigError, match="cpc.geodesic: .*at least two steps"):
        fit_temporal(make_head(2, cfg), z[:3], np.arange(3), cfg, seed=0, progress=False)


QRL = {"method": "qrl", "dimensions": 4, "fit_steps": 1500, "batch_size": 256, "learning_rate": 1e-3, "margin": 0.05}


def test_the_qrl_head_learns_steps_along_the_walks_without_a_graph_or_td():
    z, episode, at = _u_walks(arm=12, walks=150, steps=60, seed=0)
    cfg = QrlConfig(**QRL)
    head = make_head(z.shape[1], cfg)
    fit = fit_qrl(head, z, episode, cfg, seed=0, progress=False)
    learnt, steps, iu, _ = _head_against_steps(head, z, at)
    assert stats.spearmanr(learnt[iu], steps[iu]).statistic > 0.9
    assert np.isclose(learnt.max(), 2.0, rtol=1e-4)
    assert 18 < fit.diameter < 60 and fit.multiplier > 1  # 23 steps end to end; the constraint was active


def test_the_qrl_fit_is_repeatable_and_needs_walks_that_move():
    z, episode, _ = _u_walks(arm=5, walks=20, steps=10, seed=1)
    cfg = QrlConfig(**{**QRL, "dimensions": 2, "fit_steps": 20, "batch_size": 16})
    a, b = torch.manual_seed(0) and make_head(2, cfg), torch.manual_seed(0) and make_head(2, cfg)
    fit_qrl(a, z, episode, cfg, seed=3, progress=False)
    fit_qrl(b, z, episode, cfg, seed=3, progress=False)
    assert all(torch.equal(p, q) for p, q in zip(a.state_dict().values(), b.state_dict().values()))
    with pytest.raises(ConfigError, match="cpc.geodesic: .*at least two steps"):
        fit_qrl(make_head(2, cfg), z[:3], np.arange(3), cfg, seed=0, progress=False)


def test_a_split_goal_cluster_is_cut_to_the_piece_that_holds_the_goal():
    """A maze built to split: the goal's cluster also holds the two far top corners, which are
    pieces of their own; the cluster rewards must not pay for entering them."""
    from pcrl.envs.gridworld import GridWorld
    from pcrl.rl.rewards.cluster import GoalClusterReward, spawn_partition

    maze = Maze.parse("#######\n#.....#\n#.###.#\n#..G..#\n#######")
    cells = [tuple(int(v) for v in c) for c in maze.free_cells]
    cell = {c: i for i, c in enumerate(cells)}
    labels = np.zeros(maze.n_free, dtype=int)
    for c in ((1, 1), (1, 5), (3, 2), (3, 3), (3, 4)):
        labels[cell[c]] = 1  # the goal's row middle, and the two top corners
    assert maze.regions(labels, 2) == [3, 3]  # 0: the top middle, the left and the right sides
    cut = maze.cut_to_goal_piece(labels, 2)
    assert {c for c in cells if cut[cell[c]] == 1} == {(3, 2), (3, 3), (3, 4)}
    assert sorted({int(cut[cell[(1, 1)]]), int(cut[cell[(1, 5)]])}) == [2, 3]  # one new id per piece
    assert (cut[labels == 0] == 0).all()
    table = {c: int(cut[cell[c]]) for c in cells}
    outside, inside = spawn_partition(table, 1, maze.goal)
    assert (1, 1) in outside and (1, 5) in outside and set(inside) == {(3, 2), (3, 4)}
    env = GoalClusterReward(GridWorld(maze), table, goal_cluster=1)
    env.reset(seed=0, options={"cell": (1, 2)})
    assert env.step(2)[1:3] == (0.0, False)  # left into the far corner (1, 1): no reward
