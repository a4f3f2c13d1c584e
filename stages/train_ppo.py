"""Train PPO under every reward scheme of the environment, for every seed (paper §5, Table A.4).

    python -m stages.train_ppo --params params.yaml --clusters models/umaze/clusters.json \\
        --cpc models/umaze/cpc.pt --walker models/umaze/walker --walks data/umaze/trajectories.parquet \\
        --models models/umaze/ppo --metrics metrics/umaze/ppo

The sweep (``pcrl.rl.sweep``) keeps the runs whose receipts still stand, copies those another env
already ran with the same run key, and sends the rest at once to ``ppo.backend``
(``pcrl.rl.backends``: worker processes here, or Ray tasks on a cluster). Per seed it writes
``<models>/seed<N>/``: the policies (``<learner>.zip``) and ``runs.json`` (``pcrl.rl.receipts``);
and ``<metrics>/seed<N>/``: per scheme ``<scheme>.json`` (final evaluation on the sparse task and
the effective config),
``<scheme>_curve.tsv`` (the learning curve) and ``<scheme>_diagnostics.tsv`` (SB3's training
diagnostics, one row per PPO update of each learner; columns in ``pcrl.rl.diagnostics``). The bytes
are the same for the same params on either backend, on any machine with the same kind of CPU
(torch and BLAS pick their kernels by instruction set: docs/reproducibility.md, "Determinism"). A seed's two
folders appear whole once its runs are done; folders of seeds no longer in ``seeds`` go.

One stage serves every seed, and a new seed costs only its own runs: the two folders are
persistent DVC outputs, and a run whose receipt still stands (the same code it executes,
libraries, config and inputs, its files unchanged; ``pcrl.rl.receipts``) is kept instead of
trained again. Wall times go to the log only (a clock in an output would change ``dvc.lock`` on
every run).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pcrl import cli
from pcrl.data.trajectories import read_parquet
from pcrl.envs import KINDS, walker_for
from pcrl.errors import ConfigError
from pcrl.params import Params, load_params
from pcrl.representation.cpc import load_cpc
from pcrl.rl import rewards
from pcrl.rl.ppo import Clusters
from pcrl.rl.sweep import Inputs, sweep


def train(args: argparse.Namespace, params: Params) -> None:
    cfg = params.active
    rewards.check_schemes(params.env, cfg)
    schemes = set(cfg.ppo.schemes)
    clusters = None
    if rewards.NEEDS_CLUSTERS & schemes:
        maze = KINDS[cfg.kind].cells(cfg)
        if maze is None:
            names = ", ".join(sorted(rewards.NEEDS_CLUSTERS & schemes))
            raise ConfigError(f"ppo.schemes: {names} need a grid of cells; kind {cfg.kind!r} has none")
        clusters = Clusters.read(args.clusters, maze)
    cpc = Path(args.cpc) if rewards.NEEDS_CPC & schemes else None
    if cpc is not None:
        load_cpc(cpc)  # a missing or damaged encoder fails here, before any training
    walker = Path(args.walker) if walker_for(cfg, args.walker) is not None else None  # fails early too
    walks = Path(args.walks) if any(rewards.reads_walks(s, cfg.kind) for s in schemes) else None
    if walks is not None:
        read_parquet(walks)  # so does a missing or damaged walks file
    inputs = Inputs(clusters, cpc, walker, walks)
    sweep(params.env, cfg, params.seeds, inputs, Path(args.models), Path(args.metrics), progress=not args.no_progress)


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--clusters", required=True, help="cell -> cluster table from the cluster stage")
    p.add_argument("--cpc", required=True, help="CPC weights from train_cpc (the embedding scheme)")
    p.add_argument("--walker", default=None, help="the train_walker stage's output folder (AntMaze only)")
    p.add_argument("--walks", default=None, help="the collect stage's trajectories (potentials on a control env)")
    p.add_argument("--models", required=True, help="output folder: the trained policies, a folder per seed")
    p.add_argument("--metrics", required=True, help="output folder: curves and final metrics, a folder per seed")
    cli.run(train, p.parse_args(), load_params)


if __name__ == "__main__":
    main()
