"""Aggregate the PPO runs of every seed into a summary per reward scheme, and the env's headline.

    python -m stages.aggregate --params params.yaml --runs metrics/umaze/ppo \\
        --cpc-metrics metrics/umaze/cpc.json --distance-metrics metrics/umaze/distance.json \\
        --walker-metrics metrics/umaze/walker.json \\
        --headline metrics/umaze/headline.json --summary metrics/umaze/summary.json \\
        --table metrics/umaze/summary.md --curves metrics/umaze/curves --diagnostics metrics/umaze/diagnostics

``headline.json`` (the env's one DVC metrics file): per scheme final success and success AUC, mean
and std over seeds, the mean success's 95 % bootstrap interval, and the probability that a run of the
scheme beats a ``sparse`` run; latent and Euclidean Spearman; CPC mean top-1 accuracy; and
AntMaze's walker quality (speed, heading error, falls).
``summary.json`` (committed, not a DVC metric): everything per scheme — final success, AUC, sparse
return and steps, per-seed success, the run files; mean and IQM of success and AUC with intervals,
the probability of improvement over ``sparse`` with its interval — plus the env's params.
``curves/<scheme>.tsv``: the mean success curve with its std and its bootstrap interval (the DVC plot),
and for an env with tracked fields (HalfCheetah's x) their mean at episode end with its interval.
``diagnostics/<learner>.tsv``: SB3's training diagnostics per PPO update, mean over seeds at each
step (``pcrl.rl.diagnostics``); the learner is the scheme, except the ``cluster`` scheme's two
(``cluster_to_cluster.tsv``, ``cluster_to_goal.tsv``), whose updates are of two different policies.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pcrl import cli
from pcrl.analysis.summary import (
    collect_runs,
    headline,
    markdown_table,
    mean_curve,
    read_json,
    summarize,
    tracked_columns,
)
from pcrl.atomic import atomic_paths, write_json, write_text, write_tsv
from pcrl.config import PpoConfig
from pcrl.errors import DataError, first_line
from pcrl.params import Params, load_params
from pcrl.rl import rewards
from pcrl.rl.diagnostics import seed_means


def aggregate(args: argparse.Namespace, params: Params) -> None:
    rewards.check_schemes(params.env, params.active)
    runs = collect_runs(Path(args.runs))
    expected = set(params.active.ppo.schemes)
    missing = {s: sorted(set(params.seeds) - {r["seed"] for _, r, _ in runs.get(s, [])}) for s in expected}
    missing = {s: m for s, m in missing.items() if m}
    if missing:
        raise DataError(f"{args.runs}: runs missing for {missing} (re-run train_ppo)")
    runs = {s: [r for r in runs[s] if r[1]["seed"] in params.seeds] for s in params.active.ppo.schemes}
    diagnostics = seed_means(Path(args.runs), params.active.ppo.schemes, params.seeds)  # read before any write
    summary = summarize(runs, params.statistics)
    record = {
        "env": params.env,
        "params": params.active.model_dump(exclude={"ppo": set(PpoConfig.EXECUTION)}),
        "seeds": params.seeds,
        "schemes": summary,
    }
    cpc, distance = read_json(Path(args.cpc_metrics)), read_json(Path(args.distance_metrics))
    walker = read_json(Path(args.walker_metrics))
    try:
        numbers = headline(summary, cpc, distance, None if walker == {"walker": None} else walker)
    except (KeyError, TypeError, ValueError) as err:  # ValueError: a field that is no number
        raise DataError(
            f"{args.cpc_metrics}, {args.distance_metrics} or {args.walker_metrics}: missing or malformed field "
            f"({first_line(err)})"
        ) from None
    outputs = (args.summary, args.headline, args.table)
    with atomic_paths(*outputs, folders=(args.curves, args.diagnostics)) as staged:  # all or none
        summary_file, headline_file, table, curves, diagnostics_folder = staged
        write_json(summary_file, record)
        write_json(headline_file, numbers, sort_keys=False)  # in the order a reader compares them
        write_text(table, markdown_table(params.env, summary))
        for scheme, items in runs.items():
            write_tsv(curves / f"{scheme}.tsv", curve_rows(items, params.statistics))
        for learner, rows in diagnostics.items():
            write_tsv(diagnostics_folder / f"{learner}.tsv", rows)


def curve_rows(items: list, statistics) -> list[dict]:
    """A scheme's mean success curve over seeds with its interval, and the tracked columns' (e.g. end_x)."""
    c = mean_curve(items, statistics)
    rows = [
        {"timesteps": int(t), "success_rate": m, "success_std": s, "success_low": lo, "success_high": hi}
        for t, m, s, lo, hi in zip(c["timesteps"], c["mean"], c["std"], c["low"], c["high"])
    ]
    for column in tracked_columns(items):  # e.g. end_x, end_x_low, end_x_high
        t = mean_curve(items, statistics, column)
        for row, m, lo, hi in zip(rows, t["mean"], t["low"], t["high"]):
            row |= {column: m, f"{column}_low": lo, f"{column}_high": hi}
    return rows


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--runs", required=True, help="folder of train_ppo metrics (seed*/...)")
    p.add_argument("--cpc-metrics", required=True, help="train_cpc's metrics JSON")
    p.add_argument("--distance-metrics", required=True, help="the distance stage's metrics JSON")
    p.add_argument("--walker-metrics", required=True, help="the train_walker stage's metrics JSON")
    p.add_argument("--headline", required=True, help="output: the headline metrics JSON")
    p.add_argument("--summary", required=True, help="output: summary JSON")
    p.add_argument("--table", required=True, help="output: summary as a markdown table")
    p.add_argument("--curves", required=True, help="output folder: mean success curve per scheme (TSV)")
    p.add_argument("--diagnostics", required=True, help="output folder: mean PPO diagnostics per learner (TSV)")
    cli.run(aggregate, p.parse_args(), load_params)


if __name__ == "__main__":
    main()
