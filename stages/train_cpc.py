"""Train the CPC encoder on the collected trajectories (paper §4.1, eq. 2, Table A.2).

    python -m stages.train_cpc --params params.yaml --data data/umaze/trajectories.parquet \\
        --model models/umaze/cpc.pt --metrics metrics/umaze/cpc.json --curve metrics/umaze/cpc_curve.tsv

Writes the weights (with the config that built them), the final InfoNCE loss and per-k top-1
accuracy of the positive among the batch's candidates, on training windows and on the windows of
the ``cpc.held_out`` trajectories CPC never saw, and the training curve (a DVC plot). An encoder
whose held-out accuracy is not ``cpc.min_accuracy_ratio`` × chance fails the stage, nothing written.
"""

from __future__ import annotations

import argparse
from dataclasses import asdict

import torch

from pcrl import cli
from pcrl.atomic import atomic_paths, write_json, write_tsv
from pcrl.data.trajectories import read_parquet
from pcrl.params import Params, load_params
from pcrl.representation.cpc import check_quality, embed, save_cpc, train_cpc
from pcrl.representation.geodesic import fit_geodesic, fit_qrl, fit_temporal, state_graph, subsample


def train(args: argparse.Namespace, params: Params) -> None:
    cfg = params.active
    torch.set_num_threads(1)  # small model: one thread is as fast, and bit-for-bit repeatable
    data = read_parquet(args.data)
    result = train_cpc(data.obs, data.episode, cfg.cpc, cfg.seed, progress=not args.no_progress)
    check_quality(result, cfg.cpc, data.obs)
    settings, geodesic = cfg.cpc.geodesic, None
    if settings is not None and settings.method == "graph":  # shortest paths over the collected states
        rows, gap = subsample(data.episode, settings.states)
        z = embed(result.model, data.obs[rows], local=True)
        graph = state_graph(data.obs[rows], z, gap, settings.neighbours)
        geodesic = asdict(fit_geodesic(result.model.geodesic, graph.z, graph.distances, settings, cfg.seed))
    elif settings is not None:  # steps between states learnt from the walks, by TD or by QRL's objective
        z = embed(result.model, data.obs, local=True)
        fit = fit_temporal if settings.method == "temporal" else fit_qrl
        fitted = fit(result.model.geodesic, z, data.episode, settings, cfg.seed, progress=not args.no_progress)
        geodesic = asdict(fitted)
    metrics = {
        "loss": result.loss,
        "accuracy_mean": result.mean_accuracy(held_out=False),
        "accuracy_per_k": per_k(result.accuracy),
        "held_out_loss": result.held_out_loss,
        "held_out_accuracy_mean": result.mean_accuracy(),
        "held_out_accuracy_per_k": per_k(result.held_out_accuracy),
        "chance_accuracy": result.chance,
        "windows": result.windows,
        "held_out_windows": result.held_out_windows,
        "held_out_trajectories": result.held_out_trajectories,
        "steps": result.curve[-1]["step"],
        "geodesic": geodesic,
    }
    with atomic_paths(args.model, args.curve, args.metrics) as (model, curve, metrics_file):  # all or none
        save_cpc(result.model, cfg.cpc, str(model), extra={"env": params.env, "seed": cfg.seed})
        write_tsv(curve, result.curve)
        write_json(metrics_file, metrics)


def per_k(accuracy: list[float]) -> dict[str, float]:
    return {f"k{k + 1:02d}": a for k, a in enumerate(accuracy)}


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--data", required=True, help="trajectory Parquet file")
    p.add_argument("--model", required=True, help="output: CPC weights (.pt)")
    p.add_argument("--metrics", required=True, help="output: final loss and accuracy (JSON)")
    p.add_argument("--curve", required=True, help="output: training curve (TSV)")
    cli.run(train, p.parse_args(), load_params)


if __name__ == "__main__":
    main()
