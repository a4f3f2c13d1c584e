"""Train PPO under every reward scheme of the environment for one seed (paper §5, Table A.4).

    python -m stages.train_ppo --params params.yaml --seed 0 --clusters models/umaze/clusters.json \\
        --models models/umaze/ppo/seed0 --metrics metrics/umaze/ppo/seed0

The schemes run side by side in ``ppo.workers`` processes. Per scheme it writes the policies
(``<learner>.zip``), ``<scheme>.json`` (final evaluation on the sparse task and the effective config)
and ``<scheme>_curve.tsv`` (the learning curve). The metrics folder appears whole or not at all.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
from pathlib import Path

from pcrl import cli
from pcrl.atomic import write_json, write_tsv
from pcrl.config import Params
from pcrl.errors import ConfigError, DataError
from pcrl.ppo import Clusters, RunSpec, train_runs


def train(args: argparse.Namespace, params: Params) -> None:
    cfg = params.active
    if args.seed not in params.seeds:
        raise ConfigError(f"seeds: --seed {args.seed} is not one of {params.seeds}")
    clusters = read_clusters(args.clusters) if "cluster" in cfg.ppo.schemes else None
    models, metrics = Path(args.models), Path(args.metrics)
    shutil.rmtree(models, ignore_errors=True)
    specs = [
        RunSpec(
            cfg,
            cfg.ppo,
            scheme,
            args.seed,
            models,
            clusters,
            progress_position=i,
            progress=not args.no_progress,
        )
        for i, scheme in enumerate(cfg.ppo.schemes)
    ]
    results = train_runs(specs, cfg.ppo.workers)
    staging = Path(tempfile.mkdtemp(prefix=f".tmp-{metrics.name}.", dir=_parent(metrics)))
    try:
        for r in results:
            write_tsv(staging / f"{r.scheme}_curve.tsv", r.curve)
            write_json(
                staging / f"{r.scheme}.json",
                {
                    "env": params.env,
                    "scheme": r.scheme,
                    "seed": r.seed,
                    "final": r.final,
                    "config": {"env": cfg.model_dump(exclude={"ppo"}), "ppo": cfg.ppo.model_dump()},
                },
            )
        shutil.rmtree(metrics, ignore_errors=True)
        staging.rename(metrics)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def read_clusters(path: str) -> Clusters:
    try:
        return Clusters.from_json(json.loads(Path(path).read_text()))
    except FileNotFoundError:
        raise DataError(f"{path}: file not found (run the cluster stage)") from None
    except (ValueError, KeyError, TypeError) as err:
        raise DataError(f"{path}: not a cluster table ({err})") from None


def _parent(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    return path.parent


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--seed", type=int, required=True, help="the PPO seed (one of params' seeds)")
    p.add_argument("--clusters", required=True, help="cell -> cluster table from the cluster stage")
    p.add_argument("--models", required=True, help="output folder: the trained policies")
    p.add_argument("--metrics", required=True, help="output folder: curves and final metrics")
    cli.run(train, p.parse_args())


if __name__ == "__main__":
    main()
