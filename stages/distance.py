"""Check that distances between CPC embeddings follow the true distances (paper Figure 'true
distance vs distance in representation').

    python -m stages.distance --params params.yaml --data data/umaze/trajectories.parquet \\
        --cpc models/umaze/cpc.pt --metrics metrics/umaze/distance.json --figure metrics/umaze/figures/distance.png \\
        --heatmap metrics/umaze/figures/latent_to_goal.png

A maze: random pairs of distinct free cells, shortest-path length (BFS) against the L2 distance of
their embeddings, and against plain Euclidean distance as the baseline. A control env: collected
states against their goal state s_g, the task's distance to the goal (Pendulum |θ|, Reacher
fingertip to target, HalfCheetah 10 - x) against ‖z - z_g‖ (the ``embedding`` reward) and ‖s - s_g‖
(the ``raw`` reward). AntMaze: random pairs of collected states, the shortest path between their
positions around the walls against the L2 distance of their embeddings and the straight-line
distance, and each sampled state against the goal state s_g: the path distance to the goal square
against ‖z - z_g‖ (what the ``embedding`` reward penalises), by band of path distance. Linear fit,
Pearson and Spearman correlation for each; the same correlations within the near, middle and far
third of the true-distance range (``bands``), and how often two pairs whose true distances differ
by a quarter of the diameter are ordered right (``order``). The heat map draws the latent distance
to the goal over the maze (GridWorld: every cell; AntMaze: the sampled states at their x, y; a
control env: the sampled states over two ground-truth coordinates).
"""

from __future__ import annotations

import argparse
from dataclasses import asdict

import numpy as np

from pcrl import cli
from pcrl.analysis.geometry import (
    Fit,
    band_fits,
    distance_pairs,
    goal_distance_pairs,
    goal_profile,
    order_accuracy,
    state_pairs,
)
from pcrl.atomic import write_json
from pcrl.data.trajectories import read_parquet, sample_rows
from pcrl.envs import kind_of, make_env
from pcrl.envs.gridworld import observation_table
from pcrl.envs.task import SparseGoalTask
from pcrl.params import Params, load_params
from pcrl.reporting.plotting import plot_distances, plot_maze_to_goal, plot_states_to_goal
from pcrl.representation.cpc import embed, load_cpc, usable_embeddings


def distance(args: argparse.Namespace, params: Params) -> None:
    cfg = params.active
    model = load_cpc(args.cpc)

    def encode(states: np.ndarray) -> np.ndarray:  # goal states repeat: only finiteness to check
        return usable_embeddings(embed(model, states), args.cpc, distinct=False)

    goal, extra = None, {}
    heatmap_title = f"{params.env}: latent distance to the goal"
    kind = kind_of(cfg)
    maze, path_distance = kind.cells(cfg), kind.path_distance(cfg)
    xlabel = kind.distance_label
    if maze is not None:  # every free cell against every other
        z = usable_embeddings(embed(model, observation_table(maze)), args.cpc)
        pairs = distance_pairs(maze, z, cfg.distance.pairs, cfg.seed)
        to_goal = np.linalg.norm(z - z[maze.index[maze.goal]], axis=1)
        draw_heatmap = lambda: plot_maze_to_goal(maze, to_goal, heatmap_title, args.heatmap)  # noqa: E731
    elif path_distance is not None:  # a continuous maze: pairs of states, and states against the goal
        data = read_parquet(args.data)
        rows = sample_rows(len(data), 2 * cfg.distance.pairs, cfg.seed)
        xy = np.stack([data.truth["x"][rows], data.truth["y"][rows]], axis=1).astype(np.float64)
        usable_embeddings(embed(model, data.obs[rows]), args.cpc)  # distinct states, not one point
        pairs = state_pairs(data.obs[rows], xy, path_distance, encode, cfg.distance.pairs, cfg.seed)
        task = make_env(cfg)
        to_goal = goal_distance_pairs(task, data.obs[rows], encode)
        profile = goal_profile(to_goal.path, to_goal.latent, cfg.distance.bands)
        goal = (to_goal, profile)
        walls, limits = kind.view(cfg)
        draw_heatmap = lambda: plot_states_to_goal(  # noqa: E731
            {"x": xy[:, 0], "y": xy[:, 1]}, to_goal.latent, heatmap_title, args.heatmap, goal_point(task), walls, limits
        )
        extra = {
            "goal": {
                "states": len(rows),
                "latent": asdict(Fit.of(to_goal.path, to_goal.latent)),
                "raw": asdict(Fit.of(to_goal.path, to_goal.euclidean)),
                "profile": profile,
            }
        }
    else:  # states against their goal state
        data = read_parquet(args.data)
        rows = sample_rows(len(data), cfg.distance.pairs, cfg.seed)
        obs = data.obs[rows]
        usable_embeddings(embed(model, obs), args.cpc)  # distinct states, not one point
        task = make_env(cfg)
        pairs = goal_distance_pairs(task, obs, encode)
        truth = {name: data.truth[name][rows] for name in task.truth_fields}
        walls, limits = kind.view(cfg)
        draw_heatmap = lambda: plot_states_to_goal(  # noqa: E731
            truth, pairs.latent, heatmap_title, args.heatmap, goal_point(task), walls, limits
        )
    latent, euclidean = Fit.of(pairs.path, pairs.latent), Fit.of(pairs.path, pairs.euclidean)
    compared = (("latent", pairs.latent), ("euclidean", pairs.euclidean))
    write_json(
        args.metrics,
        {
            "pairs": len(pairs.path),
            "latent": asdict(latent),
            "euclidean": asdict(euclidean),
            "spearman_gain": latent.spearman - euclidean.spearman,
            "bands": {name: band_fits(pairs.path, d) for name, d in compared},
            "order": {name: order_accuracy(pairs.path, d, cfg.seed) for name, d in compared},
            **extra,
        },
    )
    title = f"{params.env}: true distance vs distance in representation"
    plot_distances(pairs, latent, euclidean, title, args.figure, xlabel, goal)
    draw_heatmap()


def goal_point(task: SparseGoalTask) -> tuple[float, float] | None:
    """Where the goal state sits in the first two ground-truth coordinates, if it is one state."""
    goals = task.goal_states(np.zeros((1, *task.observation_space.shape), np.float32))[0]
    return tuple(task.truth(goals[0]).values())[:2] if len(goals) == 1 else None


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--data", required=True, help="trajectory Parquet file (the states of a control env)")
    p.add_argument("--cpc", required=True, help="CPC weights from train_cpc")
    p.add_argument("--metrics", required=True, help="output: fits and correlations (JSON)")
    p.add_argument("--figure", required=True, help="output: scatter with fitted lines (PNG)")
    p.add_argument("--heatmap", required=True, help="output: the latent distance to the goal over the env (PNG)")
    cli.run(distance, p.parse_args(), load_params)


if __name__ == "__main__":
    main()
