"""Check that distances between CPC embeddings follow the true distances (paper Figure 'true
distance vs distance in representation').

    python -m stages.distance --params params.yaml --data data/umaze/trajectories.parquet \\
        --cpc models/umaze/cpc.pt --metrics metrics/umaze/distance.json --figure metrics/umaze/figures/distance.png

A maze: random pairs of distinct free cells, shortest-path length (BFS) against the L2 distance of
their embeddings, and against plain Euclidean distance as the baseline. A control env: collected
states against their goal state s_g, the task's distance to the goal (Pendulum |θ|, Reacher
fingertip to target, HalfCheetah 10 - x) against ‖z - z_g‖ (the ``embedding`` reward) and ‖s - s_g‖
(the ``raw`` reward). AntMaze: random pairs of collected states, the shortest path between their
positions around the walls against the L2 distance of their embeddings and the straight-line
distance, and each sampled state against the goal state s_g: the path distance to the goal square
against ‖z - z_g‖ (what the ``embedding`` reward penalises), by band of path distance. Linear fit,
Pearson and Spearman correlation for each.
"""

from __future__ import annotations

import argparse
from dataclasses import asdict

import numpy as np

from pcrl import cli
from pcrl.analysis import (
    Fit,
    distance_pairs,
    goal_distance_pairs,
    goal_profile,
    sample_rows,
    state_pairs,
)
from pcrl.atomic import write_json
from pcrl.config import Params
from pcrl.cpc import embed, load_cpc, usable_embeddings
from pcrl.data import read_parquet
from pcrl.envs import geometry_of, make_env, maze_of
from pcrl.envs.gridworld import observation_table
from pcrl.plotting import plot_distances

GOAL_DISTANCE = {
    "pendulum": "true distance to the goal (|θ|, radians)",
    "reacher": "true distance to the goal (fingertip to target)",
    "halfcheetah": "true distance to the goal (goal_x - x)",
}


def distance(args: argparse.Namespace, params: Params) -> None:
    cfg = params.active
    model = load_cpc(args.cpc)

    def encode(states: np.ndarray) -> np.ndarray:  # goal states repeat: only finiteness to check
        return usable_embeddings(embed(model, states), args.cpc, distinct=False)

    goal, extra = None, {}
    if cfg.kind == "gridworld":
        maze = maze_of(cfg)
        z = usable_embeddings(embed(model, observation_table(maze)), args.cpc)
        pairs = distance_pairs(maze, z, cfg.distance.pairs, cfg.seed)
        xlabel = "true distance (shortest path, moves)"
    elif cfg.kind == "antmaze":
        data = read_parquet(args.data)
        rows = sample_rows(len(data), 2 * cfg.distance.pairs, cfg.seed)
        xy = np.stack([data.truth["x"][rows], data.truth["y"][rows]], axis=1).astype(np.float64)
        geometry = geometry_of(cfg)
        usable_embeddings(embed(model, data.obs[rows]), args.cpc)  # distinct states, not one point
        pairs = state_pairs(data.obs[rows], xy, geometry.path_distance, encode, cfg.distance.pairs, cfg.seed)
        xlabel = "true distance (shortest path through the maze, m)"
        to_goal = goal_distance_pairs(make_env(cfg), data.obs[rows], encode)
        profile = goal_profile(to_goal.path, to_goal.latent, cfg.distance.bands)
        goal = (to_goal, profile)
        extra = {
            "goal": {
                "states": len(rows),
                "latent": asdict(Fit.of(to_goal.path, to_goal.latent)),
                "raw": asdict(Fit.of(to_goal.path, to_goal.euclidean)),
                "profile": profile,
            }
        }
    else:
        data = read_parquet(args.data)
        obs = data.obs[sample_rows(len(data), cfg.distance.pairs, cfg.seed)]
        usable_embeddings(embed(model, obs), args.cpc)  # distinct states, not one point
        pairs = goal_distance_pairs(make_env(cfg), obs, encode)
        xlabel = GOAL_DISTANCE[cfg.kind]
    latent, euclidean = Fit.of(pairs.path, pairs.latent), Fit.of(pairs.path, pairs.euclidean)
    write_json(
        args.metrics,
        {
            "pairs": len(pairs.path),
            "latent": asdict(latent),
            "euclidean": asdict(euclidean),
            "spearman_gain": latent.spearman - euclidean.spearman,
            **extra,
        },
    )
    title = f"{params.env}: true distance vs distance in representation"
    plot_distances(pairs, latent, euclidean, title, args.figure, xlabel, goal)


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--data", required=True, help="trajectory Parquet file (the states of a control env)")
    p.add_argument("--cpc", required=True, help="CPC weights from train_cpc")
    p.add_argument("--metrics", required=True, help="output: fits and correlations (JSON)")
    p.add_argument("--figure", required=True, help="output: scatter with fitted lines (PNG)")
    cli.run(distance, p.parse_args())


if __name__ == "__main__":
    main()
