"""Pre-train AntMaze's direction-conditioned walker, freeze it and measure it (paper Appendix A.1).

    python -m stages.train_walker --params params.yaml --out models/antmaze/walker \\
        --metrics metrics/antmaze/walker.json

PPO on an open floor (``envs.<env>.walker``; :mod:`pcrl.envs.walker`), then the frozen policy walks 8
fixed directions for ``quality_steps`` steps each: ``walker.json`` holds its speed along the
command, heading error and falls per 1,000 steps (means and per direction); the training time
goes to the log and into the walker file's metadata (it is the one number that is not reproducible).
``<out>/walker.pt`` is the frozen policy the collect and train_ppo stages drive the ant with.

Only AntMaze has a walker. For every other env (``walker: null``) the stage trains nothing and
writes ``<out>/none.json`` and ``{"walker": null}``, in well under a second, so that one pipeline
serves every env (DVC stages cannot be conditional).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from pcrl import cli
from pcrl.atomic import atomic_dir, write_json
from pcrl.envs import WALKER_FILE
from pcrl.params import Params


def train(args: argparse.Namespace, params: Params) -> None:
    cfg = params.active
    if cfg.walker is None:
        with atomic_dir(args.out) as out:
            write_json(out / "none.json", {"walker": None, "kind": cfg.kind})
        write_json(args.metrics, {"walker": None})
        return
    import torch

    from pcrl.envs.walker import FrozenWalker, save_walker, train_walker, walker_quality

    torch.set_num_threads(1)
    settings = cfg.walker
    start = time.perf_counter()
    model, vecnormalize = train_walker(settings, progress_bar=not args.no_progress)
    seconds = time.perf_counter() - start
    with atomic_dir(args.out) as out:
        path = Path(out) / WALKER_FILE
        save_walker(path, model, vecnormalize, {"walker": settings.model_dump(), "train_seconds": round(seconds)})
        quality = walker_quality(
            FrozenWalker(path),
            steps=settings.quality_steps,
            seed=settings.seed + 1,
            switch_every=settings.quality_switch_every,
            min_up=settings.min_up,
        )
    write_json(args.metrics, {**quality, "timesteps": settings.timesteps})
    print(f"train_walker: {settings.timesteps} steps in {seconds / 60:.1f} min, {quality['speed']:.2f} m/s")


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--out", required=True, help="output folder: the frozen walker")
    p.add_argument("--metrics", required=True, help="output: the walker's quality (JSON)")
    cli.run(train, p.parse_args())


if __name__ == "__main__":
    main()
