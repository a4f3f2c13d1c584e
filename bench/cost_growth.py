"""How cost grows with work: collection, CPC training, PPO throughput, a no-op `dvc repro`.

    python -m bench.cost_growth [--env umaze] [--skip-ppo]

Prints markdown tables (the numbers in bench/README.md come from this script):
1. collect: wall time and peak RSS at 1x, 4x, 16x the trajectory count (time should grow linearly,
   memory stay flat: steps are streamed to disk);
2. train_cpc: time per epoch against data set size, and the share spent reading the Parquet file;
3. PPO env-steps/s against the number of parallel envs with DummyVecEnv and SubprocVecEnv;
4. `dvc repro` when everything is up to date.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
import time
from pathlib import Path

import torch

from bench._run import ROOT, measure, params_file
from pcrl.data.trajectories import read_parquet
from pcrl.envs import make_env
from pcrl.params import load_params
from pcrl.representation.cpc import train_cpc


def collect_growth(env: str, base: int) -> list[tuple[int, Path]]:
    print("\n| trajectories | steps | wall s | s per 1k steps | peak RSS MB |\n|---|---|---|---|---|")
    outputs = []
    for factor in (1, 4, 16):
        n = base * factor
        params = params_file(env, collect={"trajectories": n})
        out = params.parent / "data"
        use = measure(["stages.collect", "--params", str(params), "--out", str(out), "--metrics",
                       str(out / "c.json"), "--no-progress"])
        # read the count, not the data: a large parent would inflate the children's peak RSS
        steps = json.loads((out / "c.json").read_text())["steps"]
        print(f"| {n} | {steps} | {use.wall:.1f} | {1000 * use.wall / steps:.3f} | {use.peak_rss_mb:.0f} |")
        outputs.append((n, out / "trajectories.parquet"))
    return outputs


def cpc_growth(env: str, datasets: list[tuple[int, Path]]) -> None:
    torch.set_num_threads(1)
    cfg = load_params().envs[env].cpc.model_copy(update={"epochs": 1})
    print("\n| trajectories | windows | read s | epoch s | read share |\n|---|---|---|---|---|")
    for n, path in datasets[:2]:
        t0 = time.perf_counter()
        data = read_parquet(path)
        read = time.perf_counter() - t0
        t0 = time.perf_counter()
        result = train_cpc(data.obs, data.episode, cfg, seed=0, progress=False)
        epoch = time.perf_counter() - t0
        print(f"| {n} | {result.windows} | {read:.2f} | {epoch:.1f} | {read / (read + epoch):.1%} |")


def ppo_growth(env: str, timesteps: int) -> None:
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from pcrl.rl.ppo import build_ppo

    torch.set_num_threads(1)
    env_cfg = load_params().envs[env]
    print("\n| n_envs | DummyVecEnv steps/s | SubprocVecEnv steps/s |\n|---|---|---|")
    for n_envs in (1, 2, 4, 8):
        cfg = env_cfg.ppo.model_copy(update={"n_envs": n_envs, "batch_size": min(128, 128 * n_envs)})
        row = []
        for vec in (DummyVecEnv, SubprocVecEnv):
            model = build_ppo(lambda: make_env(env_cfg), cfg, seed=0)
            model.set_env(make_vec_env(lambda: make_env(env_cfg), n_envs=n_envs, seed=0, vec_env_cls=vec))
            t0 = time.perf_counter()
            model.learn(timesteps)
            row.append(model.num_timesteps / (time.perf_counter() - t0))
            model.get_env().close()
        print(f"| {n_envs} | {row[0]:,.0f} | {row[1]:,.0f} |")


def dvc_noop() -> None:
    t0 = time.perf_counter()
    out = subprocess.run(["dvc", "repro"], cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if out.returncode != 0:
        raise SystemExit(f"dvc repro failed: {out.stderr.strip().splitlines()[-1:]}")
    state = "nothing to reproduce" if "Running stage" not in out.stdout else "RAN STAGES (not up to date)"
    print(f"\n`dvc repro` with everything up to date: {wall:.1f} s ({state})")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="umaze")
    p.add_argument("--base", type=int, default=200, help="trajectories at 1x")
    p.add_argument("--ppo-timesteps", type=int, default=16_384)
    p.add_argument("--skip-ppo", action="store_true")
    args = p.parse_args()
    tempfile.tempdir = tempfile.mkdtemp(prefix="pcrl-bench-")
    datasets = collect_growth(args.env, args.base)
    cpc_growth(args.env, datasets)
    if not args.skip_ppo:
        ppo_growth(args.env, args.ppo_timesteps)
    dvc_noop()


if __name__ == "__main__":
    main()
