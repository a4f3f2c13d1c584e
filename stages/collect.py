"""Collect random-exploration trajectories (paper §4.1, Table A.2).

    python -m stages.collect --params params.yaml --out data/umaze

Writes ``trajectories.parquet`` and ``trajectories.mcap`` into ``--out`` (both or neither) and the
counts to ``--metrics``. Trajectories are ``collect.steps`` long whatever the task's horizon (Table
A.2: Pendulum 300 against its task's 200, Reacher 500 against 50), and walk through the goal.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pcrl import cli
from pcrl.atomic import write_json
from pcrl.data.exploration import random_exploration
from pcrl.data.trajectories import write_trajectories
from pcrl.envs import ground_truth, kind_of, make_env, step_schema, walker_for
from pcrl.params import Params


def collect(args: argparse.Namespace, params: Params) -> None:
    cfg = params.active
    out = Path(args.out)
    explore = kind_of(cfg).explore_overrides(cfg)
    env = make_env(cfg, walker_for(cfg, args.walker), max_steps=cfg.collect.steps, goal_terminates=False, **explore)
    meta = {"env": params.env, "seed": cfg.seed, "collect": cfg.collect.model_dump()}
    with write_trajectories(out / "trajectories.parquet", out / "trajectories.mcap", step_schema(cfg), meta) as writer:
        random_exploration(
            env,
            writer,
            cfg.collect.trajectories,
            cfg.collect.steps,
            cfg.seed,
            ground_truth(cfg),
            progress=not args.no_progress,
            hold_steps=cfg.collect.hold_steps,
        )
        steps, goals = writer.n_rows, writer.n_rewarded
    write_json(args.metrics, {"steps": steps, "trajectories": cfg.collect.trajectories, "goal_visits": goals})


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--walker", default=None, help="the train_walker stage's output folder (AntMaze only)")
    p.add_argument("--out", required=True, help="folder for the trajectory files")
    p.add_argument("--metrics", required=True, help="JSON file for the collection counts")
    cli.run(collect, p.parse_args())


if __name__ == "__main__":
    main()
