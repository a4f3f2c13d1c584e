"""The train_ppo stage on the local and the Ray backend, with 1 and 2 workers, side by side.

    python -m bench.ppo_backends [--env umaze] [--seeds 0 1 2 3 4] [--timesteps N] [--rounds 2]
    python -m bench.ppo_backends --side-by-side [--seeds 0] [--timesteps 30720] [--rounds 2]

Runs the real stage CLI into fresh temporary folders (nothing kept from a receipt), a Ray the stage
starts itself (no ``RAY_ADDRESS``): first Ray with 1 worker, then ``--rounds`` rounds of Ray and
local with 2 workers, back to back in alternating order (ray, local, local, ray, ...). This VM's
throughput drifts by ±10-20 % over minutes, more than the overhead measured, so each round's
Ray/local ratio compares two stages run next to each other, and the overhead is their median.
Prints the wall times, the speed-up of 2 Ray workers over 1 (against the 2-worker Ray stage that
follows it), the overhead of each round and their median, and checks the sweep model of docs/scale-out.md,

    wall(N) = runs × per-run / N + overhead,

taking the per-run time (the stage's log, mean over runs) and the overhead from the 1-worker Ray
stage and predicting the 2-worker one. ``--side-by-side`` instead runs Ray and local with 1 worker
each at the same time, each stage pinned with all its processes to one core, the cores swapped
each round: Ray's overhead at equal workers, the drift on both. Needs the env's clusters
(``dvc repro cluster``), the Ray extra (``make ray-extra``), and a quiet machine.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def stage(
    env: str, seeds: list[int], backend: str, workers: int, timesteps: int | None, core: int | None = None
) -> tuple[float, list[float]]:
    """Wall seconds of one train_ppo stage, and the seconds of each run from its log; ``core``: the
    stage and every process it starts (Ray's included) pinned to that core."""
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
    pin = None if core is None else lambda: os.sched_setaffinity(0, {core})
    result = subprocess.run([sys.executable, "-m", "stages.train_ppo", *args], cwd=ROOT, env=environ,
                            capture_output=True, text=True, preexec_fn=pin)  # fmt: skip
    wall = time.perf_counter() - t0
    shutil.rmtree(out)
    if result.returncode != 0:
        raise SystemExit(f"train_ppo ({backend}, {workers} workers) failed: {result.stderr[-2000:]}")
    log = next(line for line in result.stdout.splitlines() if "seconds per run" in line)
    return wall, [float(s) for s in re.findall(r"@\d+ ([\d.]+)", log)]


def side_by_side(env: str, seeds: list[int], timesteps: int | None, rounds: int) -> None:
    """Ray and local with 1 worker each, at the same time, each pinned to one of the two cores (Ray's
    own processes on the Ray stage's core), the cores swapped each round: the drift falls on both."""
    print("| round | Ray core | Ray wall s | local wall s | Ray / local | inside the runs s: Ray / local |\n"
          "|---|---|---|---|---|---|")  # fmt: skip
    ratios = []
    for r in range(rounds):
        ray_core = r % 2
        with ThreadPoolExecutor(2) as pool:
            ray = pool.submit(stage, env, seeds, "ray", 1, timesteps, ray_core)
            local = pool.submit(stage, env, seeds, "local", 1, timesteps, 1 - ray_core)
            (ray_wall, ray_runs), (local_wall, local_runs) = ray.result(), local.result()
        ratios.append(ray_wall / local_wall)
        print(f"| {r + 1} | {ray_core} | {ray_wall:.1f} | {local_wall:.1f} | {ratios[-1]:.3f} | "
              f"{sum(ray_runs):.1f} / {sum(local_runs):.1f} |", flush=True)  # fmt: skip
    mean = statistics.geometric_mean(ratios)
    print(f"\nRay overhead against local at 1 worker each, side by side (geometric mean of {rounds} rounds): "
          f"{mean - 1:+.1%}")  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="umaze")
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    p.add_argument("--timesteps", type=int, default=None, help="per run (default: the env's)")
    p.add_argument("--rounds", type=int, default=2, help="pairs of 2-worker stages, Ray and local")
    p.add_argument("--side-by-side", action="store_true", help="only Ray and local at 1 worker each, at once")
    args = p.parse_args()
    if args.side_by_side:
        return side_by_side(args.env, args.seeds, args.timesteps, args.rounds)
    pairs = [("ray", "local") if i % 2 == 0 else ("local", "ray") for i in range(args.rounds)]
    order = [("ray", 1)] + [(backend, 2) for pair in pairs for backend in pair]
    cases = [stage(args.env, args.seeds, backend, workers, args.timesteps) for backend, workers in order]
    params = yaml.safe_load((ROOT / "params.yaml").read_text())["envs"][args.env]["ppo"]
    n = len(cases[0][1])
    print(f"env {args.env}, schemes {params['schemes']}, seeds {args.seeds}: {n} runs of "
          f"{args.timesteps or params['timesteps']} steps; {os.cpu_count()} cores\n")  # fmt: skip
    print("| # | backend | workers | wall s | mean s per run |\n|---|---|---|---|---|")
    for i, ((backend, workers), (wall, runs)) in enumerate(zip(order, cases), 1):
        print(f"| {i} | {backend} | {workers} | {wall:.1f} | {sum(runs) / n:.1f} |")
    walls = [wall for wall, _ in cases]
    print(f"\nRay, 2 workers over 1 (stages 1 and 2): {walls[0] / walls[1]:.2f}x")
    overheads = []
    for r, pair in enumerate(pairs):
        by = dict(zip(pair, walls[1 + 2 * r : 3 + 2 * r]))
        overheads.append(by["ray"] / by["local"] - 1)
        print(f"round {r + 1} (stages {2 + 2 * r}, {3 + 2 * r}): Ray {by['ray']:.1f} s, local {by['local']:.1f} s, "
              f"overhead {overheads[-1]:+.1%} ({by['ray'] - by['local']:+.1f} s)")  # fmt: skip
    median = statistics.median(overheads)
    print(f"Ray overhead against local at 2 workers, median of {len(pairs)} rounds: {median:+.1%}")
    per_run = sum(cases[0][1]) / n
    overhead = walls[0] - n * per_run
    predicted = n * per_run / 2 + overhead
    print(f"\nsweep model from the 1-worker Ray stage: per run {per_run:.1f} s, overhead {overhead:.1f} s")
    print(f"predicted 2-worker wall {predicted:.1f} s, measured {walls[1]:.1f} s ({walls[1] / predicted - 1:+.1%})")


if __name__ == "__main__":
    main()
