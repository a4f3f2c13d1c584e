"""Does one PPO stage keep both cores busy? CPU time / wall time of `train_ppo` for one seed with the
default `workers`, and the wall-time gain over running the same runs one after another.

    python bench/ppo_utilization.py [--env umaze] [--seed 0]

Runs the real stage CLI twice (workers = params' value, then 1) on the env's default budget, into
temporary folders; needs the env's clusters (run `dvc repro cluster` first).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _run import ROOT, measure, params_file  # noqa: E402

from pcrl.config import load_params  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="umaze")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    cfg = load_params().envs[args.env]
    clusters = ROOT / "models" / args.env / "clusters.json"
    rows = []
    for workers in (cfg.ppo.workers, 1):
        params = params_file(args.env, ppo={"workers": workers})
        out = params.parent
        use = measure(["stages.train_ppo", "--params", str(params), "--seed", str(args.seed), "--clusters",
                       str(clusters), "--cpc", str(ROOT / "models" / args.env / "cpc.pt"),
                       "--models", str(out / "models"), "--metrics", str(out / "metrics"), "--no-progress"])
        rows.append((workers, use))
    print(f"cores: {os.cpu_count()}, env {args.env}, schemes {cfg.ppo.schemes}, {cfg.ppo.timesteps} steps each\n")
    print("| workers | wall s | CPU s | CPU / wall |\n|---|---|---|---|")
    for workers, use in rows:
        print(f"| {workers} | {use.wall:.1f} | {use.cpu:.1f} | {use.cpu / use.wall:.2f} |")
    print(f"\nwall-time gain of {rows[0][0]} workers over 1: {rows[1][1].wall / rows[0][1].wall:.2f}x")


if __name__ == "__main__":
    main()
