"""Train PPO under every reward scheme of the environment for one seed (paper §5, Table A.4).

    python -m stages.train_ppo --params params.yaml --seed 0 --clusters models/umaze/clusters.json \\
        --cpc models/umaze/cpc.pt --models models/umaze/ppo/seed0 --metrics metrics/umaze/ppo/seed0

The schemes run side by side in ``ppo.workers`` processes. Per scheme it writes the policies
(``<learner>.zip``), ``<scheme>.json`` (final evaluation on the sparse task and the effective config),
``<scheme>_curve.tsv`` (the learning curve) and ``<scheme>_diagnostics.tsv`` (SB3's training
diagnostics, one row per PPO update of each learner; columns in ``pcrl.diagnostics``), the same
bytes for the same params and seed on any machine; both folders appear whole, once every run is
done. Wall times go to the log only (a clock in an output would change ``dvc.lock`` on every run).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from pcrl import cli, rewards
from pcrl.atomic import atomic_dir, write_json, write_tsv
from pcrl.config import EnvConfig, Params
from pcrl.cpc import load_cpc
from pcrl.envs import walker_for
from pcrl.errors import ConfigError, DataError
from pcrl.ppo import Clusters, RunResult, RunSpec, train_runs


def train(args: argparse.Namespace, params: Params) -> None:
    cfg = params.active
    rewards.check_schemes(params.env, cfg)
    if args.seed not in params.seeds:
        raise ConfigError(f"seeds: --seed {args.seed} is not one of {params.seeds}")
    clusters = read_clusters(args.clusters) if {"cluster", "cluster_bonus"} & set(cfg.ppo.schemes) else None
    cpc = Path(args.cpc) if rewards.NEEDS_CPC & set(cfg.ppo.schemes) else None
    if cpc is not None:
        load_cpc(cpc)  # a missing or damaged encoder fails here, before any training
    walker = Path(args.walker) if walker_for(cfg, args.walker) is not None else None  # fails early too
    start = time.perf_counter()
    with atomic_dir(args.models) as models, atomic_dir(args.metrics) as metrics:
        specs = [
            RunSpec(cfg, cfg.ppo, scheme, args.seed, models, clusters, cpc, walker, i, progress=not args.no_progress)
            for i, scheme in enumerate(cfg.ppo.schemes)
        ]
        results = train_runs(specs, cfg.ppo.workers)
        for r in results:
            write_run(metrics, params.env, cfg, r)
    runs = ", ".join(f"{r.scheme} {r.seconds / 60:.1f}" for r in results)
    print(f"train_ppo seed {args.seed}: {(time.perf_counter() - start) / 60:.1f} min ({runs} min per run)")


def write_run(metrics: Path, env: str, cfg: EnvConfig, r: RunResult) -> None:
    """A run's curve, diagnostics and final record, into the seed's metrics folder."""
    write_tsv(metrics / f"{r.scheme}_curve.tsv", r.curve)
    write_tsv(metrics / f"{r.scheme}_diagnostics.tsv", r.diagnostics)
    record = {
        "env": env,
        "scheme": r.scheme,
        "seed": r.seed,
        "final": r.final,
        "learner_steps": r.learner_steps,
        "config": {"task": cfg.task.model_dump(), "ppo": cfg.ppo.model_dump()},  # what it read
    }
    write_json(metrics / f"{r.scheme}.json", record)


def read_clusters(path: str) -> Clusters:
    try:
        return Clusters.from_json(json.loads(Path(path).read_text()))
    except FileNotFoundError:
        raise DataError(f"{path}: file not found (run the cluster stage)") from None
    except (ValueError, KeyError, TypeError) as err:
        raise DataError(f"{path}: not a cluster table ({err})") from None


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--seed", type=int, required=True, help="the PPO seed (one of params' seeds)")
    p.add_argument("--clusters", required=True, help="cell -> cluster table from the cluster stage")
    p.add_argument("--cpc", required=True, help="CPC weights from train_cpc (the embedding scheme)")
    p.add_argument("--walker", default=None, help="the train_walker stage's output folder (AntMaze only)")
    p.add_argument("--models", required=True, help="output folder: the trained policies")
    p.add_argument("--metrics", required=True, help="output folder: curves and final metrics")
    cli.run(train, p.parse_args())


if __name__ == "__main__":
    main()
