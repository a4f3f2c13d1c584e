"""What pinning the numeric kernels to the AVX2 path costs (pcrl/kernels.py): a CPC fit and a PPO
run, pinned and with every library's own choice (``PCRL_NATIVE_KERNELS=1``), side by side.

    python -m bench.kernel_pinning [--pairs 2]

Each pair runs the two variants at once, one per core (each child pinned to its core and to one
thread), then again with the cores swapped; a child times its work only (not its imports or its
data). The workloads are U-Maze's as params.yaml ships them: CPC on 200 walks of 100 steps (the
paper's encoder, without the geodesic head), and PPO's ``sparse`` run at a tenth of its budget.
Prints per workload the seconds of each variant and the ratio pinned / native per pair and their
geometric mean.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench._run import ROOT
from pcrl import kernels

WORKLOADS = ("cpc", "ppo")


def child(workload: str, cpu: int) -> float:
    """Runs ``workload`` on core ``cpu``; returns the seconds its work took."""
    os.sched_setaffinity(0, {cpu})
    import torch

    from pcrl.params import load_params

    torch.set_num_threads(1)
    cfg = load_params(ROOT / "params.yaml").envs["umaze"]
    if workload == "cpc":
        from pcrl.data.exploration import random_exploration
        from pcrl.data.trajectories import read_parquet, write_trajectories
        from pcrl.envs import ground_truth, make_env, step_schema
        from pcrl.representation.cpc import train_cpc

        folder = Path(tempfile.mkdtemp(prefix="pcrl-bench-"))
        env = make_env(cfg, max_steps=cfg.collect.steps, goal_terminates=False)
        with write_trajectories(folder / "t.parquet", folder / "t.mcap", step_schema(cfg), {"env": "umaze"}) as writer:
            random_exploration(env, writer, cfg.collect.trajectories, cfg.collect.steps, cfg.seed, ground_truth(cfg),
                               progress=False)  # fmt: skip
        data = read_parquet(folder / "t.parquet")
        start = time.perf_counter()
        train_cpc(data.obs, data.episode, cfg.cpc.model_copy(update={"geodesic": None}), cfg.seed, progress=False)
        return time.perf_counter() - start
    from pcrl.rl.ppo import RunSpec, train_run

    steps = cfg.ppo.timesteps // 10 // cfg.ppo.rollout * cfg.ppo.rollout
    ppo = cfg.ppo.model_copy(update={"timesteps": steps, "eval_every": steps // 2})
    start = time.perf_counter()
    train_run(RunSpec(cfg, ppo, "sparse", 0, progress=False))
    return time.perf_counter() - start


def start(workload: str, cpu: int, native: bool) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if k not in kernels.PINNED and k != kernels.NATIVE}
    if native:
        env[kernels.NATIVE] = "1"
    args = [sys.executable, "-m", "bench.kernel_pinning", "--child", workload, "--cpu", str(cpu)]
    return subprocess.Popen(args, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def seconds(proc: subprocess.Popen) -> float:
    out, err = proc.communicate()
    if proc.returncode != 0:
        raise SystemExit(f"a benchmark child failed: {err.strip()[-2000:]}")
    return json.loads(out)["seconds"]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--pairs", type=int, default=2, help="pairs per workload, each run on both core orders")
    p.add_argument("--child", choices=WORKLOADS, help=argparse.SUPPRESS)
    p.add_argument("--cpu", type=int, default=0, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.child:
        print(json.dumps({"seconds": child(args.child, args.cpu)}))
        return
    if len(os.sched_getaffinity(0)) < 2:
        raise SystemExit("needs two cores: the variants run side by side")
    print("| workload | pinned s | native s | pinned / native, per pair | geometric mean |")
    print("|---|---|---|---|---|")
    for workload in WORKLOADS:
        pinned, native, ratios = [], [], []
        for pair in range(2 * args.pairs):
            a, b = start(workload, pair % 2, native=False), start(workload, 1 - pair % 2, native=True)
            pinned.append(seconds(a))
            native.append(seconds(b))
            ratios.append(pinned[-1] / native[-1])
        mean = math.exp(sum(map(math.log, ratios)) / len(ratios))
        print(f"| {workload} | {' '.join(f'{s:.1f}' for s in pinned)} | {' '.join(f'{s:.1f}' for s in native)} | "
              f"{' '.join(f'{r:.3f}' for r in ratios)} | **{mean:.3f}** |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
