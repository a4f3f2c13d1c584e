"""Where a PPO run's time goes, per env kind: one real ``train_run`` per kind, timed by part.

    python -m bench.ppo_profile [--envs umaze pendulum reacher halfcheetah antmaze] [--evals 2] [--scheme embedding]

Each env's run is the pipeline's own (:func:`pcrl.rl.ppo.train_run`, the env's PPO params from
``params.yaml``, one torch thread) for ``evals × eval_every`` steps, with timers wrapped around the
functions that do each part. A part's time is exclusive: the simulator's step is not counted again
in the env step that calls it. The parts:

- env step: SB3's vector env and the Gymnasium wrappers around the simulator (AntMaze: the
  high-level step's Python around the walker and the simulator); simulator: the innermost env's
  ``step`` (AntMaze: the ant's ``mj_step`` calls); walker: AntMaze's frozen walker;
- policy forward: the policy's forward pass during rollouts;
- update: ``PPO.train`` (minibatches, losses, the policy's forward on them), its ``backward`` and
  the Adam step counted apart;
- reward: the scheme's wrappers (the embedding reward, a potential, the cluster table);
  input: the policy input, reward normalisation and monitor wrappers;
- evaluation: the run's evaluations (their env steps and greedy actions included);
- rollout: the rest of SB3's rollout collection (the buffer, tensors, callbacks);
- setup: the rest of the run (building envs and models, saving the policy).

The per-step cost of each part and the per-evaluation cost are projected onto the env's full run
(its ``timesteps`` and evaluations; setup once): a part's share of that is the table's number.
Two cuts are then measured side by side on this machine: Adam's ``foreach`` implementation against
the per-tensor loop SB3 gets on the CPU (``optimizer.step`` on the env's policy, interleaved), and
what stepping the simulator without the Python around it would save (the env step share itself).
The scheme defaults to ``embedding`` (its reward costs in), with an untrained CPC of the env's
config when ``models/<env>/cpc.pt`` is absent, and on AntMaze an untrained walker when
``models/antmaze/walker`` is absent: the costs are the same, the physics of a falling ant is not.
Envs run two at a time, one per core.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import multiprocessing
import os
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
PARTS = ("env step", "simulator", "walker", "policy forward", "update", "backward", "adam", "reward",
         "input", "evaluation", "rollout", "setup")  # fmt: skip
ROLLOUT_PARTS = ("env step", "simulator", "walker", "policy forward", "reward", "input", "rollout")
UPDATE_PARTS = ("update", "backward", "adam")


class Clock:
    """Exclusive seconds per part: a timed call inside another is taken out of the caller's time;
    inside an opaque part (an evaluation) nothing is timed apart."""

    def __init__(self, opaque: frozenset[str]) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self.stack: list[str] = []
        self.opaque = opaque

    def wrap(self, owner: object, name: str, part: str) -> None:
        inner = getattr(owner, name)
        clock = self

        @functools.wraps(inner)
        def timed(*args, **kwargs):
            if clock.stack and clock.stack[-1] in clock.opaque:
                return inner(*args, **kwargs)
            clock.stack.append(part)
            t0 = time.perf_counter()
            try:
                return inner(*args, **kwargs)
            finally:
                dt = time.perf_counter() - t0
                clock.stack.pop()
                clock.seconds[part] += dt
                clock.calls[part] += 1
                if clock.stack:
                    clock.seconds[clock.stack[-1]] -= dt

        setattr(owner, name, timed)


def innermost(env):
    while hasattr(env, "env"):
        env = env.env
    return env


def run_inputs(env: str, cfg, workdir: Path) -> tuple[Path, Path | None]:
    """The run's CPC checkpoint and walker folder: the committed ones when present, untrained ones
    otherwise (the walker only for a kind that steps with one)."""
    from pcrl.envs import WALKER_FILE, make_env
    from pcrl.representation.cpc import CPC, save_cpc

    walker = ROOT / "models" / env / "walker" if cfg.walker is not None else None
    if walker is not None and not (walker / WALKER_FILE).exists():
        walker = make_walker(cfg, workdir)
    cpc = ROOT / "models" / env / "cpc.pt"
    if not cpc.exists():
        cpc = workdir / "cpc.pt"
        save_cpc(CPC(make_env(cfg, walker_object(walker)).observation_space.shape, cfg.cpc), cfg.cpc, cpc)
    return cpc, walker


def walker_object(folder: Path | None):
    from pcrl.envs import load_walker

    return load_walker(folder) if folder is not None else None


def make_walker(cfg, workdir: Path) -> Path:
    from pcrl.config import WalkerSettings
    from pcrl.envs import WALKER_FILE
    from pcrl.walker import save_walker, train_walker

    quick = {"timesteps": 64, "n_envs": 1, "n_steps": 64, "batch_size": 64, "n_epochs": 1}  # one rollout
    model, vecnorm = train_walker(WalkerSettings.model_validate({**cfg.walker.model_dump(), **quick}))
    folder = workdir / "walker"
    folder.mkdir(exist_ok=True)
    save_walker(folder / WALKER_FILE, model, vecnorm)
    return folder


def instrument(clock: Clock, make_one) -> None:
    """Wraps every timed function (module doc) in ``clock``."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor, VecNormalize

    import pcrl.envs.antmaze as antmaze
    import pcrl.rl.ppo as ppo
    from pcrl.rl.ppo2 import PPO2
    from pcrl.rl.rewards.cluster import GoalClusterReached, GoalClusterReward
    from pcrl.rl.rewards.features import ObservationMap
    from pcrl.rl.rewards.potential import PotentialShaping
    from pcrl.rl.rewards.shaped import ShapedReward
    from pcrl.walker import AntSim, FrozenWalker

    clock.wrap(ppo, "evaluate", "evaluation")
    clock.wrap(OnPolicyAlgorithm, "collect_rollouts", "rollout")
    clock.wrap(ActorCriticPolicy, "forward", "policy forward")
    for algorithm in (PPO, PPO2):
        clock.wrap(algorithm, "train", "update")
    clock.wrap(torch.Tensor, "backward", "backward")
    clock.wrap(torch.optim.Adam, "step", "adam")
    for wrapper in (ShapedReward, PotentialShaping, ObservationMap):
        clock.wrap(wrapper, "step_wait", "reward")
    for wrapper in (GoalClusterReward, GoalClusterReached):
        clock.wrap(wrapper, "step", "reward")
    for wrapper in (ppo.PolicyInput, VecNormalize, VecMonitor):
        clock.wrap(wrapper, "step_wait", "input")
    clock.wrap(DummyVecEnv, "step_wait", "env step")
    clock.wrap(antmaze, "step_batch", "env step")
    clock.wrap(AntSim, "step", "simulator")
    clock.wrap(FrozenWalker, "__call__", "walker")
    simulator = type(innermost(make_one()))
    if simulator is not antmaze.AntMaze:  # AntMaze's simulator is AntSim, its step_batch the env step
        clock.wrap(simulator, "step", "simulator")


def adam_ratio(cfg, make_one, steps: int = 3000) -> float:
    """``optimizer.step`` seconds per-tensor over foreach on the env's policy, interleaved in blocks."""
    from pcrl.rl.ppo import build_ppo

    model = build_ppo(make_one, cfg.ppo, seed=0)
    params = [p for p in model.policy.parameters() if p.requires_grad]
    for p in params:
        p.grad = torch.randn_like(p) * 1e-3
    optimisers = {f: torch.optim.Adam(params, lr=1e-4, foreach=f) for f in (False, True)}
    seconds = {False: 0.0, True: 0.0}
    for block in range(10):
        for f in (False, True) if block % 2 == 0 else (True, False):
            t0 = time.perf_counter()
            for _ in range(steps // 10):
                optimisers[f].step()
            seconds[f] += time.perf_counter() - t0
    return seconds[True] / seconds[False]


def profile_job(env: str, scheme: str, evals: int, core: int, results) -> None:
    """In its own process on ``core``: one timed run of ``env``; puts its parts and projections."""
    os.sched_setaffinity(0, {core})
    torch.set_num_threads(1)
    from pcrl.envs import make_env
    from pcrl.params import load_params
    from pcrl.rl.ppo import train_run
    from pcrl.rl.sweep import Inputs, run_spec

    cfg = load_params(ROOT / "params.yaml").envs[env]
    workdir = Path(tempfile.mkdtemp(prefix="pcrl-profile-"))
    cpc, walker = run_inputs(env, cfg, workdir)
    make_one = lambda: make_env(cfg, walker_object(walker))  # noqa: E731
    steps = evals * cfg.ppo.eval_every
    spec = run_spec(cfg, scheme, 0, Inputs(None, cpc, walker), progress=False)
    spec = dataclasses.replace(spec, ppo=cfg.ppo.model_copy(update={"timesteps": steps}))
    clock = Clock(frozenset({"evaluation"}))
    instrument(clock, make_one)
    t0 = time.perf_counter()
    result = train_run(spec)
    total = time.perf_counter() - t0
    seconds = dict(clock.seconds)
    seconds["setup"] = total - sum(seconds.values())
    trained = sum(result.learner_steps.values())
    full_evals = len(cfg.ppo.eval_steps) + 1
    projected = {part: seconds.get(part, 0.0) * cfg.ppo.timesteps / trained for part in (*ROLLOUT_PARTS, *UPDATE_PARTS)}
    projected["evaluation"] = seconds.get("evaluation", 0.0) / clock.calls["evaluation"] * full_evals
    projected["setup"] = seconds["setup"]
    results.put({
        "env": env, "kind": cfg.kind, "steps": trained, "total": total, "evals": clock.calls["evaluation"],
        "full_steps": cfg.ppo.timesteps, "full_evals": full_evals, "projected": projected,
        "adam_ratio": adam_ratio(cfg, make_one),
    })  # fmt: skip


def run_pairs(envs: list[str], scheme: str, evals: int) -> list[dict]:
    ctx = multiprocessing.get_context("spawn")
    out = []
    for i in range(0, len(envs), 2):
        results = ctx.Queue()
        jobs = [ctx.Process(target=profile_job, args=(env, scheme, evals, core, results))
                for core, env in enumerate(envs[i : i + 2])]  # fmt: skip
        for job in jobs:
            job.start()
        got = [results.get() for _ in jobs]
        for job in jobs:
            job.join()
            if job.exitcode != 0:
                raise SystemExit(f"ppo_profile: a job of {envs[i : i + 2]} failed (exit {job.exitcode})")
        out += got
    return sorted(out, key=lambda r: envs.index(r["env"]))


def share(r: dict, *parts: str) -> float:
    p = r["projected"]
    return sum(p.get(part, 0.0) for part in parts) / sum(p.values())


def percent(r: dict, *parts: str) -> str:
    return f"{100 * share(r, *parts):.0f} %"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--envs", nargs="+", default=["umaze", "pendulum", "reacher", "halfcheetah", "antmaze"])
    p.add_argument("--evals", type=int, default=2, help="the profiled run's length, in the env's eval_every")
    p.add_argument("--scheme", default="embedding")
    args = p.parse_args()
    if len(os.sched_getaffinity(0)) < 2:
        raise SystemExit("ppo_profile: needs 2 cores, one per env")
    rows = run_pairs(args.envs, args.scheme, args.evals)
    print(f"scheme `{args.scheme}`, each run {args.evals} × eval_every steps, projected onto the env's full run\n")
    print(
        "| kind (env) | profiled: steps, s | full run: steps, projected s | env step | simulator | walker "
        "| policy forward | update (backward, Adam) | reward | input | evaluation | rollout | setup | largest |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        parts = {"env step + simulator + walker": share(r, "env step", "simulator", "walker"),
                 "update": share(r, *UPDATE_PARTS), "policy forward": share(r, "policy forward"),
                 "evaluation": share(r, "evaluation"), "reward": share(r, "reward")}  # fmt: skip
        largest = max(parts, key=parts.get)
        pct = functools.partial(percent, r)
        print(f"| {r['kind']} ({r['env']}) | {r['steps']:,}, {r['total']:.0f} | {r['full_steps']:,}, "
              f"{sum(r['projected'].values()):.0f} | {pct('env step')} | {pct('simulator')} | {pct('walker')} | "
              f"{pct('policy forward')} | {pct(*UPDATE_PARTS)} ({pct('backward')}, {pct('adam')}) | {pct('reward')} | "
              f"{pct('input')} | {pct('evaluation')} | {pct('rollout')} | {pct('setup')} | "
              f"{largest} {100 * parts[largest]:.0f} % |")  # fmt: skip
    print(
        "\nMeasured cuts: Adam `foreach` (optimizer.step seconds, foreach / per-tensor, interleaved) and the"
        " run's projected saving from it; an env stepped without the Python around its simulator saves at"
        " most the env step share.\n"
    )
    print("| env | Adam foreach / per-tensor | saving from foreach Adam | saving at most from a bare simulator |")
    print("|---|---|---|---|")
    for r in rows:
        adam = share(r, "adam")
        print(
            f"| {r['env']} | {r['adam_ratio']:.2f} | {100 * adam * (1 - r['adam_ratio']):.1f} % | "
            f"{100 * share(r, 'env step'):.0f} % |"
        )


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
