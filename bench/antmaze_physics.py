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

Beside each, the bare rate: the part's first 300 simulator calls replayed with plain
``mj_step(nstep=5)`` on one ``MjData`` per ant, from the ants' own states and with their own
controls (the same physics, so the same contacts: a walking ant's steps cost more than a twitching
one's). A part's "mj_step share" is its time in ``AntSim.step`` over its wall time; "rate / bare"
is its Ant steps (``frame_skip`` ``mj_step`` calls each) per second of ``AntSim.step`` over the
bare rate (1 when the batched call costs what a loop does); for collection on two workers, the
wall rate over one process's bare rate. Last, the physics floor of the whole pipeline at these
bare rates. Without a trained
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

from bench.ppo_profile import ROOT, run_inputs
from pcrl.walker import FRAME_SKIP, AntSim


class SimClock:
    """Seconds and Ant steps inside ``AntSim.step`` (every ant of every call); also the first
    ``calls`` calls on the first simulator seen since :meth:`reset`, with its ants' states before
    them, for :meth:`replayed_rate`."""

    def __init__(self, calls: int = 300) -> None:
        self.calls = calls
        self.reset()
        inner, clock = AntSim.step, self

        @functools.wraps(inner)
        def timed(sim: AntSim, action: np.ndarray, ids=None) -> None:
            clock.record(sim, action, ids)
            t0 = time.perf_counter()
            inner(sim, action, ids)
            clock.seconds += time.perf_counter() - t0
            clock.ant_steps += sim.n if ids is None else len(ids)

        AntSim.step = timed

    def reset(self) -> None:
        self.seconds, self.ant_steps = 0.0, 0
        self.sim: AntSim | None = None
        self.starts: list[mujoco.MjData] = []
        self.recorded: list[tuple[list[int], np.ndarray]] = []

    def record(self, sim: AntSim, action: np.ndarray, ids) -> None:
        if self.sim is None:
            self.sim, self.starts = sim, [sim.data(i) for i in range(sim.n)]
        if sim is self.sim and len(self.recorded) < self.calls:
            self.recorded.append((list(range(sim.n)) if ids is None else list(ids), np.clip(action, -1, 1).copy()))

    def replayed_rate(self) -> float:
        """Ant steps/s of plain ``mj_step(nstep=FRAME_SKIP)``, one ``MjData`` per ant, replaying the
        recorded calls from the recorded states."""
        assert self.sim is not None, "nothing was simulated"
        model, datas = self.sim.model, self.starts
        steps = sum(len(ids) for ids, _ in self.recorded)
        t0 = time.perf_counter()
        for ids, actions in self.recorded:
            for i, a in zip(ids, actions, strict=True):
                datas[i].ctrl[:] = a
                mujoco.mj_step(model, datas[i], nstep=FRAME_SKIP)
        return steps / (time.perf_counter() - t0)


def row(part: str, wall: float, clock: SimClock) -> tuple[str, float]:
    """The part's table row, and its bare rate."""
    rate, bare = clock.ant_steps / clock.seconds, clock.replayed_rate()
    return (
        f"| {part} | {wall:,.1f} | {clock.seconds:,.1f} | {100 * clock.seconds / wall:.0f} % "
        f"| {clock.ant_steps / wall:,.0f} | {rate:,.0f} | {bare:,.0f} | {rate / bare:.2f} |"
    ), bare


def walker_part(cfg, steps: int, clock: SimClock) -> tuple[str, float]:
    from pcrl.config import WalkerSettings
    from pcrl.walker import train_walker

    rollout = cfg.walker.n_envs * cfg.walker.n_steps
    timesteps = max(rollout, steps // rollout * rollout)
    settings = WalkerSettings.model_validate({**cfg.walker.model_dump(), "timesteps": timesteps})
    clock.reset()
    t0 = time.perf_counter()
    train_walker(settings)
    return row(f"walker training ({settings.timesteps:,} steps)", time.perf_counter() - t0, clock)


def collect_parts(cfg, walker: Path, trajectories: int, clock: SimClock) -> tuple[list[str], float]:
    from pcrl.data.exploration import random_exploration
    from pcrl.data.trajectories import write_trajectories
    from pcrl.envs import ground_truth, step_schema
    from stages.collect import explorer, stepper

    make, step = functools.partial(explorer, cfg, str(walker)), functools.partial(stepper, cfg)
    rows, bare = [], 0.0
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
        if workers == 1:
            text, bare = row(f"collection, 1 process ({trajectories} walks)", wall, clock)
        else:  # the workers' calls are not timed here: their rate is the wall rate
            rate = n * cfg.task.low_level_steps / wall
            text = (
                f"| collection, 2 workers ({trajectories} walks) | {wall:,.1f} | – | – | {rate:,.0f} | – "
                f"| {bare:,.0f} (one process's) | **{rate / bare:.2f}** (wall rate / one core's bare rate) |"
            )
        rows.append(text)
    return rows, bare


def ppo_part(env: str, cfg, evals: int, clock: SimClock) -> str:
    from pcrl.rl.ppo import train_run
    from pcrl.rl.sweep import Inputs, run_spec

    workdir = Path(tempfile.mkdtemp(prefix="pcrl-bench-"))
    cpc, walker = run_inputs(env, cfg, workdir)
    spec = run_spec(cfg, "sparse", 0, Inputs(None, cpc, walker), progress=False)
    steps = evals * cfg.ppo.eval_every
    spec = dataclasses.replace(spec, ppo=cfg.ppo.model_copy(update={"timesteps": steps}))
    clock.reset()
    t0 = time.perf_counter()
    train_run(spec)
    return row(f"PPO run, `sparse` ({steps:,} steps, {evals + 1} evaluations)", time.perf_counter() - t0, clock)[0]


def floor(cfg, seeds: int, walker_bare: float, maze_bare: float) -> str:
    """The whole pipeline's physics at the bare rates, on 2 cores: the walker's training on one,
    collection and the PPO runs on both (evaluations from none to every episode at the horizon)."""
    t, ppo = cfg.task, cfg.ppo
    walker = cfg.walker.timesteps / walker_bare
    collect = cfg.collect.trajectories * cfg.collect.steps * t.low_level_steps / maze_bare
    runs = len(ppo.schemes) * seeds
    train = runs * ppo.timesteps * t.low_level_steps / maze_bare
    evals = runs * (len(ppo.eval_steps) + 1) * ppo.eval_episodes * t.max_steps * t.low_level_steps / maze_bare
    low, high = walker + (collect + train) / 2, walker + (collect + train + evals) / 2
    return (
        f"Physics floor of the whole pipeline (these bare rates, the walker on one core, the rest on two): "
        f"walker {walker / 60:.1f} min, collection {collect / 120:.1f} min, {runs} PPO runs' training "
        f"{train / 120:.1f} min, their evaluations 0 to {evals / 120:.1f} min: **{low / 60:.0f} to "
        f"{high / 60:.0f} min** before any CPC, PPO update, walker pass or Python."
    )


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

    params = load_params(ROOT / "params.yaml")
    cfg = params.envs[args.env]
    clock = SimClock()
    _, walker = run_inputs(args.env, cfg, Path(tempfile.mkdtemp(prefix="pcrl-bench-")))
    walker_row, walker_bare = walker_part(cfg, args.walker_steps, clock)
    collect_rows, maze_bare = collect_parts(cfg, walker, args.trajectories, clock)
    rows = [walker_row, *collect_rows, ppo_part(args.env, cfg, args.ppo_evals, clock)]
    print(f"env `{args.env}`, integrator {cfg.walker.integrator}, one core per part (collection: then two workers)\n")
    print("| part | wall s | in AntSim.step s | mj_step share | Ant steps/s (wall) | Ant steps/s in AntSim.step "
          "| bare mj_step Ant steps/s (replayed) | rate / bare |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    print("\n".join(rows))
    print("\n" + floor(cfg, len(params.seeds), walker_bare, maze_bare))


if __name__ == "__main__":
    main()
