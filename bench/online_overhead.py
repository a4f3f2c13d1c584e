"""An online run against the offline one at the same PPO budget, side by side.

    python -m bench.online_overhead [--env serpentine] [--seeds 0 1 2] [--timesteps N] \\
        [--online every=16 head_every=2 ...]

First, untimed, the env's walks and CPC as the pipeline makes them (the collect and train_cpc
stages, into a temporary folder): what the offline ``potential`` run reads. Then, per seed, the
offline ``potential`` run and the ``potential_online`` run (CPC and the env's head learnt during
the run, no walks read) at once, one per core, each in a process of its own with one torch
thread, each timing its own run (:func:`pcrl.rl.ppo.train_run`: training and evaluations). Prints
per arm the mean wall time of a run and its final success, the wall-time ratio online / offline
(the issue's target: at most 1.5), and, per online run, the step at which its gate opened. The
collection and the offline CPC are not in the ratio: what it measures is what learning CPC and
its head during the run adds to a run. ``--online KEY=VALUE ...`` sets keys of the env's
``online`` block for the online arm (rounds less often, say) without editing params.yaml.
``--out bench/online_overhead.json`` keeps the env's measurement there (the other envs' stay):
the mean wall time per arm, the seeds, the PPO budget and the online block it ran with, which the
report's online table shows beside the runs of the same budget and block.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import yaml

from bench._run import ROOT, child_result

ARMS = ("potential", "potential_online")


def child(env: str, scheme: str, seed: int, folder: Path, out: Path, timesteps: int | None, online: list[str]) -> None:
    """One run in this process; writes its wall time, final success and gate step to ``out``."""
    from pcrl.params import load_params
    from pcrl.rl.ppo import train_run
    from pcrl.rl.sweep import Inputs, run_spec

    cfg = load_params(ROOT / "params.yaml").envs[env]
    if timesteps is not None:
        cfg = cfg.model_copy(update={"ppo": cfg.ppo.model_copy(update={"timesteps": timesteps})})
    if online and scheme.endswith("_online"):
        cfg = cfg.model_copy(update={"online": online_block(cfg, online)})
    inputs = Inputs(None, folder / "cpc.pt", None, folder / "trajectories.parquet")
    result = train_run(run_spec(cfg, scheme, seed, inputs, progress=False))
    opened = [row["timesteps"] for row in result.diagnostics if row.get("online_gate") == 1.0]
    out.write_text(json.dumps({"seconds": result.seconds, "success": result.curve[-1]["success_rate"],
                               "gate": opened[0] if opened else None}))  # fmt: skip


def online_block(cfg, online: list[str]):
    """The env's ``online`` block with ``online``'s ``KEY=VALUE`` settings, checked as params.yaml's is."""
    from pydantic import ValidationError

    settings = {key: yaml.safe_load(value) for key, _, value in (item.partition("=") for item in online)}
    if cfg.online is None:
        raise SystemExit("--online: the env has no online block in params.yaml")
    try:
        return type(cfg.online).model_validate({**cfg.online.model_dump(), **settings})
    except ValidationError as err:
        first = err.errors()[0]
        raise SystemExit(f"--online: {'.'.join(map(str, first['loc']))}: {first['msg']}") from None


def stage(name: str, env: str, *args: str) -> None:
    params = Path(tempfile.mkdtemp(prefix="pcrl-online-")) / "params.yaml"
    raw = yaml.safe_load((ROOT / "params.yaml").read_text())
    params.write_text(yaml.safe_dump({**raw, "env": env}, sort_keys=False))
    cmd = [sys.executable, "-m", f"stages.{name}", "--params", str(params), "--no-progress", *args]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{name} failed: {(done.stderr.strip().splitlines() or ['?'])[-1]}")


def run(env: str, scheme: str, seed: int, folder: Path, timesteps: int | None, online: list[str]) -> dict[str, float]:
    out = folder / f"{scheme}-{seed}.json"
    shorter = ["--timesteps", str(timesteps)] if timesteps else []
    settings = ["--online", *online] if online else []
    return child_result("bench.online_overhead", f"{scheme} seed {seed}", out, "--child", scheme, "--env", env,
                        "--seeds", str(seed), "--folder", str(folder), *shorter, *settings)  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="serpentine")
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    p.add_argument("--timesteps", type=int, default=None, help="a shorter run than the env's budget (a smoke test)")
    p.add_argument("--online", nargs="+", default=[], metavar="KEY=VALUE", help="the online arm's online block keys")
    p.add_argument("--out", type=Path, help="keep the measurement in this JSON (bench/online_overhead.json)")
    p.add_argument("--child", choices=ARMS, help=argparse.SUPPRESS)
    p.add_argument("--folder", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.child:
        folder = Path(args.folder)
        return child(args.env, args.child, args.seeds[0], folder, folder / f"{args.child}-{args.seeds[0]}.json",
                     args.timesteps, args.online)  # fmt: skip
    if args.online:  # a bad setting stops the bench before its first stage
        from pcrl.params import load_params

        online_block(load_params(ROOT / "params.yaml").envs[args.env], args.online)
    folder = Path(tempfile.mkdtemp(prefix="pcrl-online-"))
    stage("collect", args.env, "--out", str(folder), "--metrics", str(folder / "collect.json"),
          "--walker", str(folder / "walker"))  # fmt: skip
    stage("train_cpc", args.env, "--data", str(folder / "trajectories.parquet"), "--model", str(folder / "cpc.pt"),
          "--metrics", str(folder / "cpc.json"), "--curve", str(folder / "cpc_curve.tsv"))  # fmt: skip
    results: dict[str, list[dict[str, float]]] = {arm: [] for arm in ARMS}
    with ThreadPoolExecutor(len(ARMS)) as pool:
        for seed in args.seeds:  # the two arms of a seed side by side, one per core
            pair = [pool.submit(run, args.env, arm, seed, folder, args.timesteps, args.online) for arm in ARMS]
            for arm, future in zip(ARMS, pair, strict=True):
                results[arm].append(future.result())
    budget = f"{args.timesteps:,} steps" if args.timesteps else "the env's full budget"
    online = f", online block with {' '.join(args.online)}" if args.online else ""
    print(f"env `{args.env}`, seeds {' '.join(map(str, args.seeds))}, {budget}{online}, collection and offline CPC "
          "excluded\n")
    print("| arm | wall per run, s (mean) | final success (mean) | gate opened at step |")
    print("|---|---|---|---|")
    for arm in ARMS:
        wall = np.mean([r["seconds"] for r in results[arm]])
        success = np.mean([r["success"] for r in results[arm]])
        gates = " / ".join("—" if r.get("gate") is None else f"{r['gate']:,}" for r in results[arm])
        print(f"| `{arm}` | {wall:.1f} | {success:.0%} | {gates if arm.endswith('online') else '—'} |")
    ratio = np.mean([r["seconds"] for r in results[ARMS[1]]]) / np.mean([r["seconds"] for r in results[ARMS[0]]])
    print(f"\nonline / offline wall time: {ratio:.2f} (target ≤ 1.5)")
    if args.out is not None:
        keep(args, {arm: float(np.mean([r["seconds"] for r in results[arm]])) for arm in ARMS})


def keep(args: argparse.Namespace, seconds: dict[str, float]) -> None:
    """Merges this env's measurement into ``args.out``, written atomically."""
    from pcrl.atomic import write_json
    from pcrl.params import load_params
    from pcrl.reporting.machine import cpu

    cfg = load_params(ROOT / "params.yaml").envs[args.env]
    block = online_block(cfg, args.online) if args.online else cfg.online
    kept = json.loads(args.out.read_text()) if args.out.is_file() else {}
    kept[args.env] = {"seconds": seconds, "seeds": args.seeds, "timesteps": args.timesteps or cfg.ppo.timesteps,
                      "online": block.model_dump(), "cpu": cpu()}  # fmt: skip
    write_json(args.out, dict(sorted(kept.items())))


if __name__ == "__main__":
    main()
