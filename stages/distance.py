"""Check that CPC embeddings reflect true distances in the maze (paper Figure 'true distance vs
distance in representation').

    python -m stages.distance --params params.yaml --cpc models/umaze/cpc.pt \\
        --metrics metrics/umaze/distance.json --figure metrics/umaze/figures/distance.png

Random pairs of distinct free cells: shortest-path length (BFS) against the L2 distance of their
embeddings, and against plain Euclidean distance as the baseline; linear fit, Pearson, Spearman.
"""

from __future__ import annotations

import argparse
from dataclasses import asdict

from pcrl import cli
from pcrl.analysis import Fit, distance_pairs
from pcrl.atomic import write_json
from pcrl.config import Params
from pcrl.cpc import embed, load_cpc
from pcrl.envs import maze_of
from pcrl.envs.gridworld import observation_table
from pcrl.plotting import plot_distances


def distance(args: argparse.Namespace, params: Params) -> None:
    cfg = params.active
    maze = maze_of(cfg)
    z = embed(load_cpc(args.cpc), observation_table(maze))
    pairs = distance_pairs(maze, z, cfg.distance.pairs, cfg.seed)
    latent, euclidean = Fit.of(pairs.path, pairs.latent), Fit.of(pairs.path, pairs.euclidean)
    write_json(
        args.metrics,
        {
            "pairs": cfg.distance.pairs,
            "latent": asdict(latent),
            "euclidean": asdict(euclidean),
            "spearman_gain": latent.spearman - euclidean.spearman,
        },
    )
    plot_distances(
        pairs, latent, euclidean, f"{params.env}: true distance vs distance in representation", args.figure
    )


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--cpc", required=True, help="CPC weights from train_cpc")
    p.add_argument("--metrics", required=True, help="output: fits and correlations (JSON)")
    p.add_argument("--figure", required=True, help="output: scatter with fitted lines (PNG)")
    cli.run(distance, p.parse_args())


if __name__ == "__main__":
    main()
