"""A compiled PPO update against SB3's own, side by side: the same env, scheme, seeds and settings.

    python -m bench.ppo_compile [--env umaze] [--scheme sparse] [--seeds 0 1 2 3 4]

Each (seed, arm) run is the pipeline's own (:func:`pcrl.rl.ppo.train_run`, the env's PPO params
and full budget) in a process of its own with one torch thread; the two arms of a seed run at once,
one per core, so that both see the same machine. ``compiled`` wraps the policy's
``evaluate_actions`` in ``torch.compile`` (the update's forward pass on every minibatch: the losses,
their backward pass and Adam's step follow from it; the rollout's forward pass and the evaluations
stay eager); ``sb3`` is the pipeline as it ships. Prints per arm the mean wall time of a run, its
final success with a 95 % bootstrap interval over seeds, the wall-time ratio, and P(a compiled run
beats an SB3 run) on final success, with its interval: *within noise* when it contains 0.5. A
compiled run does not reproduce the SB3 run's bytes (other kernels, other rounding), so "the same
results" can only mean within noise.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from bench._run import ROOT, child_result

ARMS = ("sb3", "compiled")


def child(env: str, scheme: str, seed: int, arm: str, out: Path, timesteps: int | None) -> None:
    """One run in this process; writes its wall time and final success to ``out``."""
    import torch

    import pcrl.rl.ppo as ppo
    from pcrl.params import load_params
    from pcrl.rl.sweep import Inputs, run_spec

    if arm == "compiled":
        build = ppo.build_ppo

        def compiled_build(*args, **kwargs):
            model = build(*args, **kwargs)
            model.policy.evaluate_actions = torch.compile(model.policy.evaluate_actions)
            return model

        ppo.build_ppo = compiled_build  # RunTrainer.learner looks it up at call time
    cfg = load_params(ROOT / "params.yaml").envs[env]
    if timesteps is not None:
        cfg = cfg.model_copy(update={"ppo": cfg.ppo.model_copy(update={"timesteps": timesteps})})
    result = ppo.train_run(run_spec(cfg, scheme, seed, Inputs(None, None, None), progress=False))
    out.write_text(json.dumps({"seconds": result.seconds, "success": result.curve[-1]["success_rate"]}))


def run(env: str, scheme: str, seed: int, arm: str, folder: Path, timesteps: int | None) -> dict[str, float]:
    out = folder / f"{arm}-{seed}.json"
    shorter = ["--timesteps", str(timesteps)] if timesteps else []
    return child_result("bench.ppo_compile", f"{arm} seed {seed}", out, "--child", arm, "--env", env, "--scheme",
                        scheme, "--seeds", str(seed), "--out", str(out), *shorter)  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="umaze")
    p.add_argument("--scheme", default="sparse", help="a scheme that reads no CPC, clusters or walker")
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    p.add_argument("--timesteps", type=int, default=None, help="a shorter run than the env's budget (a smoke test)")
    p.add_argument("--child", choices=ARMS, help=argparse.SUPPRESS)
    p.add_argument("--out", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.child:
        return child(args.env, args.scheme, args.seeds[0], args.child, Path(args.out), args.timesteps)
    from pcrl.analysis.statistics import improvement, score_intervals
    from pcrl.params import load_params

    stats = load_params(ROOT / "params.yaml").statistics
    folder = Path(tempfile.mkdtemp(prefix="pcrl-compile-"))
    results: dict[str, list[dict[str, float]]] = {arm: [] for arm in ARMS}
    with ThreadPoolExecutor(len(ARMS)) as pool:
        for seed in args.seeds:  # the two arms of a seed side by side, one per core
            pair = [pool.submit(run, args.env, args.scheme, seed, arm, folder, args.timesteps) for arm in ARMS]
            for arm, future in zip(ARMS, pair, strict=True):
                results[arm].append(future.result())
    budget = f"{args.timesteps:,} steps" if args.timesteps else "the env's full budget"
    print(f"env `{args.env}`, scheme `{args.scheme}`, seeds {' '.join(map(str, args.seeds))}, {budget}\n")
    print("| arm | wall per run, s (mean) | final success [95 % CI] |")
    print("|---|---|---|")
    for arm in ARMS:
        ci = score_intervals([r["success"] for r in results[arm]], stats)["mean"]
        wall = np.mean([r["seconds"] for r in results[arm]])
        print(f"| {arm} | {wall:.1f} | {ci['estimate']:.0%} [{ci['low']:.0%}, {ci['high']:.0%}] |")
    ratio = np.mean([r["seconds"] for r in results["compiled"]]) / np.mean([r["seconds"] for r in results["sb3"]])
    beats = improvement([r["success"] for r in results["compiled"]], [r["success"] for r in results["sb3"]], stats)
    noise = "within noise" if beats["low"] <= 0.5 <= beats["high"] else "not within noise"
    print(f"\ncompiled / sb3 wall time: {ratio:.2f}; P(compiled beats sb3), final success: "
          f"{beats['estimate']:.2f} [{beats['low']:.2f}, {beats['high']:.2f}] ({noise})")  # fmt: skip


if __name__ == "__main__":
    main()
