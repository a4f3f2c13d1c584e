"""AntMaze against its physics floor: the share of each part's wall time spent in ``mj_step``.

    python -m bench.antmaze_physics [--env antmaze] [--walker-steps 16384] [--trajectories 50] [--ppo-evals 1]

Every AntMaze stage simulates through :meth:`pcrl.walker.AntSim.step` (one batched ``mj_step``
call per low-level step); this script times that call, inclusively and everywhere (evaluation
episodes too), in three parts of the pipeline, each run in this process on one core, one torch
thread:

- the walker's training (``train_walker``, ``--walker-steps`` of the shipped settings);
- collection (``random_exploration`` of ``--trajectories`` walks of the shipped ``collect.steps``,
  in groups of ``collect.lockstep``), in this process, then the same walks on two worker
  processes, whose rate is set against one core's bare rate;
- one PPO run (``train_run``, the ``sparse`` scheme, ``--ppo-evals × eval_every`` steps and their
  evaluations).

Beside each, the bare rate: ``mj_step`` on one ``MjData`` of the same model (the open floor for
the walker, the maze for the rest) with random controls, measured in the same process just before.
A part's "mj_step share" is its time in ``AntSim.step`` over its wall time; "rate / bare" is its
Ant steps (``frame_skip`` ``mj_step`` calls each) per second of ``AntSim.step`` over the bare rate,
below 1 when the batched call costs more per ant than a loop (it should not). Without a trained
walker in ``models/<env>/walker`` an untrained one stands in (the costs are those of a falling,
twitching ant).
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import os
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
import torch

from bench.ppo_profile import ROOT, run_inputs, walker_object
from pcrl.walker import FRAME_SKIP, AntSim


class SimClock:
    """Seconds and Ant steps inside ``AntSim.step`` (every ant of every call)."""

    def __init__(self) -> None:
        self.seconds, self.ant_steps = 0.0, 0
        inner, clock = AntSim.step, self

        @functools.wraps(inner)
        def timed(sim: AntSim, action: np.ndarray, ids=None) -> None:
            t0 = time.perf_counter()
            inner(sim, action, ids)
            clock.seconds += time.perf_counter() - t0
            clock.ant_steps += sim.n if ids is None else len(ids)

        AntSim.step = timed

    def reset(self) -> None:
        self.seconds, self.ant_steps = 0.0, 0


def bare_rate(model: mujoco.MjModel, ant_steps: int = 3000) -> float:
    """Ant steps/s of ``mj_step(nstep=FRAME_SKIP)`` on one MjData, random controls held 10 steps."""
    data = mujoco.MjData(model)
    controls = np.random.default_rng(0).uniform(-1, 1, (ant_steps // 10 + 1, model.nu))
    t0 = time.perf_counter()
    for i in range(ant_steps):
        if i % 10 == 0:
            data.ctrl[:] = controls[i // 10]
        mujoco.mj_step(model, data, nstep=FRAME_SKIP)
    return ant_steps / (time.perf_counter() - t0)


def row(part: str, wall: float, clock: SimClock, bare: float) -> str:
    rate = clock.ant_steps / clock.seconds
    return (
        f"| {part} | {wall:,.1f} | {clock.seconds:,.1f} | {100 * clock.seconds / wall:.0f} % "
        f"| {clock.ant_steps / wall:,.0f} | {rate:,.0f} | {bare:,.0f} | {rate / bare:.2f} |"
    )


def walker_part(cfg, steps: int, clock: SimClock, integrator: str | None) -> str:
    from pcrl.config import WalkerSettings
    from pcrl.walker import train_walker

    rollout = cfg.walker.n_envs * cfg.walker.n_steps
    timesteps = max(rollout, steps // rollout * rollout)
    settings = WalkerSettings.model_validate({**cfg.walker.model_dump(), "timesteps": timesteps})
    bare = bare_rate(AntSim(1, integrator=integrator).model)
    clock.reset()
    t0 = time.perf_counter()
    train_walker(settings)
    return row(f"walker training ({settings.timesteps:,} steps)", time.perf_counter() - t0, clock, bare)


def collect_parts(cfg, walker: Path, trajectories: int, clock: SimClock) -> tuple[str, str]:
    from pcrl.data.exploration import random_exploration
    from pcrl.data.trajectories import write_trajectories
    from pcrl.envs import ground_truth, step_schema
    from stages.collect import explorer, stepper

    make, step = functools.partial(explorer, cfg, str(walker)), functools.partial(stepper, cfg)
    bare = bare_rate(make().sim.model)
    out = []
    for workers in (1, 2):
        folder = Path(tempfile.mkdtemp(prefix="pcrl-bench-"))
        clock.reset()
        t0 = time.perf_counter()
        with write_trajectories(folder / "t.parquet", folder / "t.mcap", step_schema(cfg), {}) as writer:
            n = random_exploration(
                make, writer, trajectories, cfg.collect.steps, cfg.seed, ground_truth(cfg), progress=False,
                hold_steps=cfg.collect.hold_steps, lockstep=cfg.collect.lockstep, workers=workers, stepper=step,
            )  # fmt: skip
        wall = time.perf_counter() - t0
        ant_steps = n * cfg.task.low_level_steps
        if workers == 1:
            out.append(row(f"collection, 1 process ({trajectories} walks)", wall, clock, bare))
        else:  # the workers' AntSim calls are not timed here: their rate is the wall rate
            out.append(
                f"| collection, 2 workers ({trajectories} walks) | {wall:,.1f} | – | – | {ant_steps / wall:,.0f} "
                f"| – | {bare:,.0f} | {ant_steps / wall / bare:.2f} (wall rate / one core's bare rate) |"
            )
    return out[0], out[1]


def ppo_part(env: str, cfg, evals: int, clock: SimClock) -> str:
    from pcrl.rl.ppo import train_run
    from pcrl.rl.sweep import Inputs, run_spec

    workdir = Path(tempfile.mkdtemp(prefix="pcrl-bench-"))
    cpc, walker = run_inputs(env, cfg, workdir)
    spec = run_spec(cfg, "sparse", 0, Inputs(None, cpc, walker), progress=False)
    steps = evals * cfg.ppo.eval_every
    spec = dataclasses.replace(spec, ppo=cfg.ppo.model_copy(update={"timesteps": steps}))
    from pcrl.envs import make_env

    bare = bare_rate(make_env(cfg, walker_object(walker)).sim.model)
    clock.reset()
    t0 = time.perf_counter()
    train_run(spec)
    return row(f"PPO run, `sparse` ({steps:,} steps, {evals + 1} evaluations)", time.perf_counter() - t0, clock, bare)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="antmaze")
    p.add_argument("--walker-steps", type=int, default=16384)
    p.add_argument("--trajectories", type=int, default=50)
    p.add_argument("--ppo-evals", type=int, default=1)
    args = p.parse_args()
    if len(os.sched_getaffinity(0)) < 2:
        raise SystemExit("antmaze_physics: needs 2 cores (collection on two workers)")
    torch.set_num_threads(1)
    from pcrl.params import load_params

    cfg = load_params(ROOT / "params.yaml").envs[args.env]
    clock = SimClock()
    workdir = Path(tempfile.mkdtemp(prefix="pcrl-bench-"))
    _, walker = run_inputs(args.env, cfg, workdir)
    rows = [walker_part(cfg, args.walker_steps, clock, cfg.walker.integrator)]
    rows += collect_parts(cfg, walker, args.trajectories, clock)
    rows.append(ppo_part(args.env, cfg, args.ppo_evals, clock))
    print(f"env `{args.env}`, integrator {cfg.walker.integrator}, one core per part (collection: then two workers)\n")
    print("| part | wall s | in AntSim.step s | mj_step share | Ant steps/s (wall) | Ant steps/s in AntSim.step "
          "| bare mj_step Ant steps/s | rate / bare |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
