"""Collection speed: the collect stage's steps/s against the bare environment's step loop.

    python -m bench.collect_speed [--env umaze] [--trajectories 200]

Both loops take the same random actions for the same number of steps in the same run; the ratio
is the cost of logging every step to MCAP and Parquet.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from pcrl.data.exploration import random_exploration
from pcrl.data.trajectories import write_trajectories
from pcrl.envs import ground_truth, make_env, step_schema
from pcrl.params import load_params


def bare_loop(env, trajectories: int, steps: int, seed: int) -> int:
    env.action_space.seed(seed)
    env.reset(seed=seed)
    n = 0
    for episode in range(trajectories):
        if episode:
            env.reset()
        for _ in range(steps):
            env.step(env.action_space.sample())
            n += 1
    return n


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--env", default="umaze")
    p.add_argument("--trajectories", type=int, default=200)
    args = p.parse_args()
    cfg = load_params().envs[args.env]
    steps = cfg.collect.steps
    make = lambda: make_env(cfg, max_steps=steps, goal_terminates=False)  # noqa: E731

    t0 = time.perf_counter()
    n_bare = bare_loop(make(), args.trajectories, steps, cfg.seed)
    bare = n_bare / (time.perf_counter() - t0)

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        with write_trajectories(
            Path(tmp) / "t.parquet", Path(tmp) / "t.mcap", step_schema(cfg), {"env": args.env}
        ) as w:
            n = random_exploration(
                make(), w, args.trajectories, steps, cfg.seed, ground_truth(cfg), progress=False
            )
        logged = n / (time.perf_counter() - t0)
    print("| env | steps | bare env steps/s | collect steps/s | collect / bare |")
    print("|---|---|---|---|---|")
    print(f"| {args.env} | {n} | {bare:,.0f} | {logged:,.0f} | {logged / bare:.3f} |")


if __name__ == "__main__":
    main()
