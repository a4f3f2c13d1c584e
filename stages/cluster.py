"""Cluster CPC embeddings with k-means (paper §4.2; Figures 'Clustering states', 'CPC representation
of GridWorld', and the embedding panels of the Pendulum, Reacher and HalfCheetah figures).

    python -m stages.cluster --params params.yaml --data data/umaze/trajectories.parquet \\
        --cpc models/umaze/cpc.pt --clusters models/umaze/clusters.json \\
        --metrics metrics/umaze/cluster.json --figure metrics/umaze/figures/clusters.png

A maze clusters every free cell and draws the maze coloured by cluster; ``clusters.json`` maps
each cell to its cluster and names the goal's cluster (the ``cluster`` reward schemes read it). A
k-means cluster may cover several separate pieces of the maze (``regions`` in the metrics): the
goal's cluster in ``clusters.json`` is then only the piece that holds the goal, and each of its
other pieces gets a cluster id of its own (k, k + 1, ...), so that no scheme pays for entering them.
A control env clusters ``cluster.states`` collected states and draws them over two ground-truth
coordinates (Pendulum: angle × angular velocity; Reacher: the two joint angles; HalfCheetah: x
and height; AntMaze: x, y), the goal's cluster being the one most goal states fall in; it has no
``cluster`` scheme, so its ``clusters.json`` is ``{"cells": null}``. Both add a t-SNE.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from pcrl import cli
from pcrl.analysis.geometry import fit_clusters, tsne
from pcrl.atomic import write_json
from pcrl.data.trajectories import read_parquet, sample_rows
from pcrl.envs import kind_of, make_env
from pcrl.envs.gridworld import observation_table
from pcrl.params import Params, load_params
from pcrl.reporting.plotting import plot_clusters, plot_state_clusters
from pcrl.representation.cpc import embed, load_cpc, usable_embeddings

NO_CELL_TABLE = {"cells": None}
"""``clusters.json`` of an env without the ``cluster`` scheme: the same bytes whatever the clusters
are, so that ``train_ppo`` (which depends on the file for GridWorld's sake) does not rerun when
``cluster.k`` changes."""


def cluster(args: argparse.Namespace, params: Params) -> None:
    cfg = params.active
    model = load_cpc(args.cpc)

    def encode(states: np.ndarray) -> np.ndarray:
        return usable_embeddings(embed(model, states), args.cpc)

    title = f"{params.env}: k-means (k={cfg.cluster.k}) of the embeddings"
    kind = kind_of(cfg)
    maze = kind.cells(cfg)
    if maze is not None:  # every free cell
        z = encode(observation_table(maze))
        kmeans = fit_clusters(z, cfg.cluster.k, cfg.seed)
        labels = kmeans.labels_.astype(int)
        goal_cluster = int(labels[maze.index[maze.goal]])
        # The rewards' table: pieces of the goal's cluster away from the goal are not the goal's
        # cluster (a bonus for entering them would lead away from the goal): each gets an id of its own.
        table_labels = maze.cut_to_goal_piece(labels, cfg.cluster.k)
        cells = [[int(r), int(c), int(k)] for (r, c), k in zip(maze.free_cells, table_labels)]
        table: dict[str, Any] = {"goal_cluster": goal_cluster, "cells": cells}
        regions: list[int] | None = maze.regions(labels, cfg.cluster.k)
        draw = lambda xy: plot_clusters(maze, labels, xy, cfg.cluster.k, title, args.figure)  # noqa: E731
    else:
        data = read_parquet(args.data)
        rows = sample_rows(len(data), cfg.cluster.states, cfg.seed)
        obs = data.obs[rows]
        z = encode(obs)
        kmeans = fit_clusters(z, cfg.cluster.k, cfg.seed)
        labels = kmeans.labels_.astype(int)
        task = make_env(cfg)
        goals = task.goal_states(obs).reshape(-1, obs.shape[1])
        goal_labels = kmeans.predict(usable_embeddings(embed(model, goals), args.cpc, distinct=False)).astype(int)
        counts = np.bincount(goal_labels, minlength=cfg.cluster.k)
        goal_cluster = int(counts.argmax())
        truth = {name: data.truth[name][rows] for name in task.truth_fields}
        table = NO_CELL_TABLE
        xy = np.stack([truth[name] for name in list(truth)[:2]], axis=1)
        regions = kind.regions(cfg, xy, labels, cfg.cluster.k)
        one_goal = bool((goals == goals[0]).all())  # Pendulum, HalfCheetah; Reacher's moves with the target
        goal_xy = tuple(task.truth(goals[0]).values())[:2] if one_goal else None
        walls, limits = kind.view(cfg)
        draw = lambda xy: plot_state_clusters(  # noqa: E731
            truth, labels, xy, cfg.cluster.k, title, args.figure, goal=goal_xy, walls=walls, limits=limits
        )
    write_json(args.clusters, table)
    sizes = np.bincount(labels, minlength=cfg.cluster.k)
    write_json(
        args.metrics,
        {
            "k": cfg.cluster.k,
            "sizes": sizes.tolist(),
            "goal_cluster_size": int(sizes[goal_cluster]),
            "regions": regions,  # mazes: connected pieces of the maze each cluster covers
            "goal_cluster_regions": None if regions is None else regions[goal_cluster],
            "inertia": float(kmeans.inertia_),
        },
    )
    draw(tsne(z, cfg.cluster.tsne_perplexity, cfg.seed))


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--data", required=True, help="trajectory Parquet file (the states of a control env)")
    p.add_argument("--cpc", required=True, help="CPC weights from train_cpc")
    p.add_argument("--clusters", required=True, help="output: cluster table (JSON)")
    p.add_argument("--metrics", required=True, help="output: cluster sizes (JSON)")
    p.add_argument("--figure", required=True, help="output: states and t-SNE coloured by cluster (PNG)")
    cli.run(cluster, p.parse_args(), load_params)


if __name__ == "__main__":
    main()
