"""The train_ppo stage on the local and the Ray backend, with 1 and 2 workers, side by side.

    python bench/ppo_backends.py [--env umaze] [--seeds 0 1 2 3 4] [--timesteps N] [--cases ray:1 ray:2 local:2]

Runs the real stage CLI once per case into fresh temporary folders (nothing kept from a receipt):
by default Ray with 1 worker, Ray with 2 and local with 2 (a Ray the stage starts itself: no
``RAY_ADDRESS``). Prints the wall times, the speed-up of 2 Ray workers over 1, Ray's overhead
against local at equal workers, and checks the sweep model of the README,

    wall(N) = runs × per-run / N + overhead,

taking the per-run time (the stage's log, mean over runs) and the overhead from the 1-worker Ray
stage and predicting the 2-worker one. Needs the env's clusters (``dvc repro cluster``), the Ray
extra (``make ray-extra``), and a quiet machine.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def stage(env: str, seeds: list[int], backend: str, workers: int, timesteps: int | None) -> tuple[float, list[float]]:
    """Wall seconds of one train_ppo stage, and the seconds of each run from its log."""
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    params["env"], params["seeds"] = env, seeds
    params["envs"][env]["ppo"] |= {"backend": backend, "workers": workers}
    if timesteps is not None:
        params["envs"][env]["ppo"]["timesteps"] = timesteps
    out = Path(tempfile.mkdtemp(prefix="pcrl-bench-"))
    (out / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    models = ROOT / "models" / env
    args = ["--params", str(out / "params.yaml"), "--clusters", str(models / "clusters.json"), "--cpc",
            str(models / "cpc.pt"), "--walker", str(models / "walker"), "--models", str(out / "models"),
            "--metrics", str(out / "metrics"), "--no-progress"]  # fmt: skip
    environ = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    t0 = time.perf_counter()
    result = subprocess.run([sys.executable, "-m", "stages.train_ppo", *args], cwd=ROOT, env=environ,
                            capture_output=True, text=True)  # fmt: skip
    wall = time.perf_counter() - t0
    if result.returncode != 0:
        raise SystemExit(f"train_ppo ({backend}, {workers} workers) failed: {result.stderr[-2000:]}")
    log = next(line for line in result.stdout.splitlines() if "seconds per run" in line)
    return wall, [float(s) for s in re.findall(r"@\d+ ([\d.]+)", log)]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="umaze")
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    p.add_argument("--timesteps", type=int, default=None, help="per run (default: the env's)")
    p.add_argument("--cases", nargs="+", default=["ray:1", "ray:2", "local:2"], help="backend:workers")
    args = p.parse_args()
    cases = [(c.split(":")[0], int(c.split(":")[1])) for c in args.cases]
    if not {("ray", 1), ("ray", 2), ("local", 2)} <= set(cases):
        raise SystemExit("--cases: needs ray:1, ray:2 and local:2 for the ratios")
    walls, runs = {}, {}
    for backend, workers in cases:
        walls[backend, workers], runs[backend, workers] = stage(args.env, args.seeds, backend, workers, args.timesteps)
    params = yaml.safe_load((ROOT / "params.yaml").read_text())["envs"][args.env]["ppo"]
    n = len(runs["ray", 1])
    print(f"env {args.env}, schemes {params['schemes']}, seeds {args.seeds}: {n} runs of "
          f"{args.timesteps or params['timesteps']} steps; {os.cpu_count()} cores\n")  # fmt: skip
    print("| backend | workers | wall s | mean s per run |\n|---|---|---|---|")
    for backend, workers in cases:
        per_run = sum(runs[backend, workers]) / n
        print(f"| {backend} | {workers} | {walls[backend, workers]:.1f} | {per_run:.1f} |")
    speedup = walls["ray", 1] / walls["ray", 2]
    print(f"\nRay, 2 workers over 1: {speedup:.2f}x")
    for workers in (1, 2):
        if ("local", workers) in walls:
            overhead = walls["ray", workers] / walls["local", workers] - 1
            print(f"Ray overhead against local at {workers} worker(s): {overhead:+.1%}")
    per_run = sum(runs["ray", 1]) / n
    overhead = walls["ray", 1] - n * per_run
    predicted = n * per_run / 2 + overhead
    print(f"\nsweep model from the 1-worker Ray stage: per run {per_run:.1f} s, overhead {overhead:.1f} s")
    print(f"predicted 2-worker wall {predicted:.1f} s, measured {walls['ray', 2]:.1f} s "
          f"({walls['ray', 2] / predicted - 1:+.1%})")  # fmt: skip


if __name__ == "__main__":
    main()
