"""Collect random-exploration trajectories (paper §4.1, Table A.2).

    python -m stages.collect --params params.yaml --out data/umaze

Writes ``trajectories.parquet`` and ``trajectories.mcap`` into ``--out`` (both or neither) and the
counts to ``--metrics``. Trajectories are ``collect.steps`` long whatever the task's horizon (Table
A.2: Pendulum 300 against its task's 200, Reacher 500 against 50), and walk through the goal. They
are walked in groups of ``collect.lockstep`` on ``collect.workers`` processes, each trajectory from
its own seed: the same bytes for any number of workers (:mod:`pcrl.data.exploration`).
"""

from __future__ import annotations

import argparse
import functools
from pathlib import Path

import gymnasium as gym

from pcrl import cli
from pcrl.atomic import write_json
from pcrl.data.exploration import random_exploration
from pcrl.data.trajectories import write_trajectories
from pcrl.envs import EnvConfig, ground_truth, kind_of, make_env, step_schema, walker_for
from pcrl.envs.kind import StepMany
from pcrl.params import Params, load_params


def explorer(cfg: EnvConfig, walker: str | None) -> gym.Env:
    """The exploration env (module doc); each collecting process builds its own."""
    explore = kind_of(cfg).explore_overrides(cfg)
    return make_env(cfg, walker_for(cfg, walker), max_steps=cfg.collect.steps, goal_terminates=False, **explore)


def stepper(cfg: EnvConfig, env: gym.Env) -> StepMany:
    """The kind's way of stepping a group of its envs together."""
    return kind_of(cfg).stepper(getattr(env, "walker", None))


def collect(args: argparse.Namespace, params: Params) -> None:
    cfg = params.active
    out = Path(args.out)
    c = cfg.collect
    meta = {"env": params.env, "seed": cfg.seed, "collect": c.model_dump(exclude={"workers"})}
    explorer(cfg, args.walker)  # a missing or damaged walker fails here, before any output
    with write_trajectories(out / "trajectories.parquet", out / "trajectories.mcap", step_schema(cfg), meta) as writer:
        random_exploration(
            functools.partial(explorer, cfg, args.walker),
            writer,
            c.trajectories,
            c.steps,
            cfg.seed,
            ground_truth(cfg),
            progress=not args.no_progress,
            hold_steps=c.hold_steps,
            lockstep=c.lockstep,
            workers=c.workers,
            stepper=functools.partial(stepper, cfg),
        )
        steps, goals = writer.n_rows, writer.n_rewarded
    write_json(args.metrics, {"steps": steps, "trajectories": c.trajectories, "goal_visits": goals})


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--walker", default=None, help="the train_walker stage's output folder (AntMaze only)")
    p.add_argument("--out", required=True, help="folder for the trajectory files")
    p.add_argument("--metrics", required=True, help="JSON file for the collection counts")
    cli.run(collect, p.parse_args(), load_params)


if __name__ == "__main__":
    main()
