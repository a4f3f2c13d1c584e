"""Cluster CPC embeddings of every free cell with k-means (paper §4.2, Figures 'Clustering states',
'CPC representation of GridWorld').

    python -m stages.cluster --params params.yaml --cpc models/umaze/cpc.pt \\
        --kmeans models/umaze/kmeans.pkl --clusters models/umaze/clusters.json \\
        --metrics metrics/umaze/cluster.json --figure metrics/umaze/figures/clusters.png

``clusters.json`` maps each free cell to its cluster and names the goal's cluster: the ``cluster``
reward scheme reads it.
"""

from __future__ import annotations

import argparse
import pickle

import numpy as np

from pcrl import cli
from pcrl.analysis import fit_clusters, tsne
from pcrl.atomic import atomic_path, write_json
from pcrl.config import Params
from pcrl.cpc import embed, load_cpc
from pcrl.envs import maze_of
from pcrl.envs.gridworld import observation_table
from pcrl.plotting import plot_clusters


def cluster(args: argparse.Namespace, params: Params) -> None:
    cfg = params.active
    maze = maze_of(cfg)
    z = embed(load_cpc(args.cpc), observation_table(maze))
    kmeans = fit_clusters(z, cfg.cluster.k, cfg.seed)
    labels = kmeans.labels_.astype(int)
    goal_cluster = int(labels[maze.index[maze.goal]])
    with atomic_path(args.kmeans) as tmp:
        tmp.write_bytes(pickle.dumps(kmeans))
    cells = [[int(r), int(c), int(k)] for (r, c), k in zip(maze.free_cells, labels)]
    write_json(args.clusters, {"goal_cluster": goal_cluster, "cells": cells})
    sizes = np.bincount(labels, minlength=cfg.cluster.k)
    write_json(
        args.metrics,
        {
            "k": cfg.cluster.k,
            "sizes": sizes.tolist(),
            "goal_cluster_size": int(sizes[goal_cluster]),
            "inertia": float(kmeans.inertia_),
        },
    )
    xy = tsne(z, cfg.cluster.tsne_perplexity, cfg.seed)
    plot_clusters(
        maze,
        labels,
        xy,
        cfg.cluster.k,
        f"{params.env}: k-means (k={cfg.cluster.k}) of CPC embeddings",
        args.figure,
    )


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--cpc", required=True, help="CPC weights from train_cpc")
    p.add_argument("--kmeans", required=True, help="output: fitted k-means (pickle)")
    p.add_argument("--clusters", required=True, help="output: cell -> cluster table (JSON)")
    p.add_argument("--metrics", required=True, help="output: cluster sizes (JSON)")
    p.add_argument("--figure", required=True, help="output: maze and t-SNE coloured by cluster (PNG)")
    cli.run(cluster, p.parse_args())


if __name__ == "__main__":
    main()
