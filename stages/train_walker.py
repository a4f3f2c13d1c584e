"""Pre-train AntMaze's direction-conditioned walker, freeze it and measure it (paper Appendix A.1).

    python -m stages.train_walker --params params.yaml --out models/antmaze/walker \\
        --metrics metrics/antmaze/walker.json

PPO on an open floor (``envs.<env>.walker``; :mod:`pcrl.walker`), then the frozen policy walks 8
fixed directions for ``quality_steps`` steps each: ``walker.json`` holds its speed along the
command, heading error and falls per 1,000 steps (means and per direction); the training time
goes to the log and into the walker file's metadata (it is the one number that is not reproducible).
``<out>/walker.pt`` is the frozen policy the collect and train_ppo stages drive the ant with.

The stage reads only what it runs on: the env's ``kind`` and ``walker`` block
(:func:`load_walker_params`; the whole file was checked by the check_params stage before it), and it
imports no env kind, so that a change to another kind's code or params does not retrain the walker.

Only AntMaze has a walker. For every other env (``walker: null``) the stage trains nothing and
writes ``<out>/none.json`` and ``{"walker": null}``, in well under a second, so that one pipeline
serves every env (DVC stages cannot be conditional).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError

from pcrl import cli
from pcrl.atomic import atomic_dir, write_json
from pcrl.config import WalkerSettings
from pcrl.errors import ConfigError, first_line
from pcrl.walker import WALKER_FILE


class EnvWalker(BaseModel):
    """What this stage reads of an env block."""

    model_config = ConfigDict(extra="ignore", frozen=True)
    kind: str
    walker: WalkerSettings | None


class WalkerParams(BaseModel):
    """``params.yaml`` as far as this stage reads it: the env and each env's kind and walker."""

    model_config = ConfigDict(extra="ignore", frozen=True)
    env: str
    envs: dict[str, EnvWalker]

    @property
    def active(self) -> EnvWalker:
        return self.envs[self.env]


def load_walker_params(path: str | Path) -> WalkerParams:
    """Reads the walker blocks of ``path``.

    Raises:
        ConfigError: one line, ``<file>: <key>: <problem>``.
    """
    try:
        raw = yaml.safe_load(Path(path).read_text())
        params = WalkerParams.model_validate(raw)
    except (OSError, yaml.YAMLError) as err:
        raise ConfigError(f"{path}: cannot read params: {first_line(err)}") from None
    except ValidationError as err:
        problem = err.errors()[0]
        key = ".".join(str(part) for part in problem["loc"])
        raise ConfigError(f"{path}: {key}: {problem['msg'].removeprefix('Value error, ')}") from None
    if params.env not in params.envs:
        raise ConfigError(f"{path}: env: unknown environment {params.env!r}; known: {', '.join(params.envs)}")
    return params


def train(args: argparse.Namespace, params: WalkerParams) -> None:
    cfg = params.active
    if cfg.walker is None:
        with atomic_dir(args.out) as out:
            write_json(out / "none.json", {"walker": None, "kind": cfg.kind})
        write_json(args.metrics, {"walker": None})
        return
    import torch

    from pcrl.walker import FrozenWalker, save_walker, train_walker, walker_quality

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
            integrator=settings.integrator,
        )
    write_json(args.metrics, {**quality, "timesteps": settings.timesteps})
    print(f"train_walker: {settings.timesteps} steps in {seconds / 60:.1f} min, {quality['speed']:.2f} m/s")


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--out", required=True, help="output folder: the frozen walker")
    p.add_argument("--metrics", required=True, help="output: the walker's quality (JSON)")
    cli.run(train, p.parse_args(), load_walker_params)


if __name__ == "__main__":
    main()
