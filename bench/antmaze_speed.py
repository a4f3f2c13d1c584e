"""AntMaze speed: high-level steps/s with the walker in the loop against the bare simulator.

    python -m bench.antmaze_speed [--walker WALKER.pt] [--env antmaze] [--envs 8] [--k 10] [--steps 200]

Side by side in one run, one torch thread: the bare ``mujoco.mj_step`` rate of the maze model
(frame skip 5) divided by K — the ceiling for a high-level step of K Ant steps — against
:class:`pcrl.envs.antmaze.AntMaze` stepped one env at a time and ``envs`` envs with one batched
walker forward pass per low-level step (:func:`pcrl.envs.antmaze.step_batch`). The bare rate is
measured twice: with random controls, and replaying the batched run's own controls from its own
start states (the same physics, so the same contacts: a walking ant's steps cost more than a
twitching one's). Without ``--walker`` an untrained walker of the default architecture stands in
(the walker's cost is the same, the physics is not).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
import torch

from pcrl.config import WalkerSettings
from pcrl.envs import make_env
from pcrl.envs.antmaze import AntMaze, share_simulator, step_batch
from pcrl.params import load_params
from pcrl.walker import FRAME_SKIP, FrozenWalker, save_walker, train_walker


def untrained_walker(settings: WalkerSettings) -> FrozenWalker:
    quick = {"timesteps": 64, "n_envs": 1, "n_steps": 64, "batch_size": 64, "n_epochs": 1}  # one rollout
    model, vecnorm = train_walker(WalkerSettings.model_validate({**settings.model_dump(), **quick}))
    path = Path(tempfile.mkdtemp(prefix="pcrl-bench-")) / "walker.pt"
    save_walker(path, model, vecnorm)
    return FrozenWalker(path)


def bare_rate(model: mujoco.MjModel, low_steps: int, seed: int) -> float:
    """Ant steps/s (``FRAME_SKIP`` mj_steps each) of one MjData with random controls."""
    data = mujoco.MjData(model)
    ctrl = np.random.default_rng(seed).uniform(-1, 1, (low_steps, model.nu))
    t0 = time.perf_counter()
    for a in ctrl:
        data.ctrl[:] = a
        mujoco.mj_step(model, data, nstep=FRAME_SKIP)
    return low_steps / (time.perf_counter() - t0)


def env_rate(
    envs: list[AntMaze], walker: FrozenWalker, steps: int, seed: int, batched: bool
) -> tuple[float, list[mujoco.MjData], list[np.ndarray]]:
    """High-level env-steps/s (summed over ``envs``), random direction actions; also the start
    states and every low-level control batch, for :func:`replay_rate`."""
    if batched:
        share_simulator(envs)
    for i, env in enumerate(envs):
        env.reset(seed=seed + i)
    starts = [env.sim.data(env.index) for env in envs]
    controls: list[np.ndarray] = []

    def recording(state: np.ndarray, command: np.ndarray) -> np.ndarray:
        out = walker(state, command)
        controls.append(out)
        return out

    actions = np.random.default_rng(seed).uniform(-1, 1, (steps, len(envs), 2))
    for env in envs:
        env.walker = recording
    t0 = time.perf_counter()
    for a in actions:
        if batched:
            step_batch(envs, a, recording)
        else:
            for env, ai in zip(envs, a, strict=True):
                env.step(ai)
    rate = steps * len(envs) / (time.perf_counter() - t0)
    for env in envs:
        env.walker = walker
    return rate, starts, controls


def replay_rate(model: mujoco.MjModel, starts: list[mujoco.MjData], controls: list[np.ndarray]) -> float:
    """Ant steps/s of bare ``mj_step`` replaying a batched run's controls from its start states."""
    t0 = time.perf_counter()
    for batch in controls:
        for d, a in zip(starts, batch, strict=True):
            d.ctrl[:] = np.clip(a, -1.0, 1.0)
            mujoco.mj_step(model, d, nstep=FRAME_SKIP)
    return len(controls) * len(starts) / (time.perf_counter() - t0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--walker", type=Path, default=None)
    p.add_argument("--params", default="params.yaml")
    p.add_argument("--env", default="antmaze", help="an antmaze env block of the params file")
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--k", type=int, default=10, help="Ant steps per high-level step")
    p.add_argument("--steps", type=int, default=200, help="high-level steps per env per measurement")
    args = p.parse_args()
    torch.set_num_threads(1)
    cfg = load_params(args.params).envs[args.env]  # the maze the pipeline runs
    walker = FrozenWalker(args.walker) if args.walker else untrained_walker(cfg.walker)
    envs = [make_env(cfg, walker, low_level_steps=args.k) for _ in range(args.envs)]
    bare = bare_rate(envs[0].sim.model, args.steps * args.k * args.envs, seed=0)
    single, _, _ = env_rate(envs, walker, args.steps, seed=0, batched=False)
    envs = [make_env(cfg, walker, low_level_steps=args.k) for _ in range(args.envs)]
    batched, starts, controls = env_rate(envs, walker, args.steps, seed=0, batched=True)
    replay = replay_rate(envs[0].sim.model, starts, controls)
    print(
        "| K | envs | bare mj_step Ant steps/s: random / replayed | bare / K: random / replayed "
        "| one env at a time steps/s | batched steps/s | batched / (replayed / K) |"
    )
    print("|---|---|---|---|---|---|---|")
    print(
        f"| {args.k} | {args.envs} | {bare:,.0f} / {replay:,.0f} | {bare / args.k:,.0f} / {replay / args.k:,.0f} "
        f"| {single:,.0f} | {batched:,.0f} | {batched / (replay / args.k):.3f} |"
    )


if __name__ == "__main__":
    main()
