"""PPO throughput with the batched embedding reward against plain PPO on the same control env.

    python bench/embedding_reward_speed.py [--envs pendulum reacher halfcheetah] [--timesteps 20480] [--rounds 4]

Side by side means at the same time: each round trains plain PPO and a variant with the embedding
reward together, one process pinned to each of the two cores, and swaps the cores the next round,
so that this VM's drift over minutes (±10-20 %) and any difference between its cores fall on both
(the cores also drift apart, so single rounds still scatter: see bench/README.md). Both use the
env's PPO params, one torch thread, the same seed and budget. The table shows median fps and the
median [min, max] over rounds of the ratio. Two variants:

- ``embedding``: the embedding scheme as it trains. It also learns differently from plain PPO, and
  what a policy does changes what the simulator costs (contacts, where episodes go);
- ``cost only``: the embedding reward computed at every step, PPO handed the sparse one: plain
  PPO's learning bit for bit, plus the wrapper's cost alone. This is what the scheme costs.

The last column needs no second run: one minus the share of the embedding scheme's own training
time spent in the wrapper's step (reward included), timed inside a run. The call-time column times
one batched reward call the way it was computed before the numpy encoder (torch, every goal state
on every call) and as it is now. The encoder is the trained ``models/<env>/cpc.pt`` when present,
otherwise an untrained CPC of the env's config: the cost is the same. Target: >= 0.95.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import statistics
import time
from pathlib import Path

import numpy as np
import torch

from pcrl.config import load_params
from pcrl.cpc import CPC, load_cpc
from pcrl.envs import make_env
from pcrl.frozen import torch_embedding
from pcrl.ppo import build_ppo
from pcrl.rewards.embedding import embedding_distance_reward
from pcrl.rewards.shaped import ShapedReward

ROOT = Path(__file__).resolve().parents[1]


class TimedShapedReward(ShapedReward):
    """Adds up the seconds spent in this wrapper's own part of each step (the batched reward)."""

    seconds = 0.0

    def shape(self, *step):
        t0 = time.perf_counter()
        out = super().shape(*step)
        TimedShapedReward.seconds += time.perf_counter() - t0
        return out


class CostOnly(ShapedReward):
    """Computes the shaped rewards (all the cost) but returns the sparse ones (plain PPO's learning)."""

    def step_wait(self):
        obs, _, dones, infos = super().step_wait()
        return obs, np.array([info["sparse_reward"] for info in infos], dtype=np.float32), dones, infos


def env_parts(env: str):
    """The env's config, its factory, the encoder (trained when committed) and its embedding reward."""
    cfg = load_params(ROOT / "params.yaml").envs[env]
    make = lambda: make_env(cfg)  # noqa: E731
    checkpoint = ROOT / "models" / env / "cpc.pt"
    cpc = load_cpc(checkpoint) if checkpoint.exists() else CPC(make().observation_space.shape, cfg.cpc)
    return cfg, make, cpc, embedding_distance_reward(make(), cpc)


WRAPPERS = {"plain": None, "embedding": ShapedReward, "cost only": CostOnly}
"""Each variant's wrapper of the env's VecEnv, given its embedding reward."""


def variant_model(env: str, wrapper: type[ShapedReward] | None):
    """A PPO model of ``env`` ready to learn, its VecEnv wrapped in ``wrapper`` with the embedding reward."""
    cfg, make, _, reward = env_parts(env)
    return build_ppo(make, cfg.ppo, seed=0, wrap=wrapper and (lambda v: wrapper(v, reward)))


def fps_job(env: str, variant: str, timesteps: int, core: int, start, results) -> None:
    """In its own process on ``core``: builds the model, waits for the other job, then learns."""
    os.sched_setaffinity(0, {core})
    torch.set_num_threads(1)
    model = variant_model(env, WRAPPERS[variant])
    start.wait()
    t0 = time.perf_counter()
    model.learn(timesteps)
    results.put((core, model.num_timesteps / (time.perf_counter() - t0)))


def side_by_side(env: str, variants: tuple[str, str], timesteps: int) -> tuple[float, float]:
    """fps of the two variants trained at the same time, ``variants[i]`` pinned to core ``i``."""
    ctx = multiprocessing.get_context("spawn")
    start, results = ctx.Barrier(2), ctx.Queue()
    jobs = [
        ctx.Process(target=fps_job, args=(env, variant, timesteps, core, start, results))
        for core, variant in enumerate(variants)
    ]
    for job in jobs:
        job.start()
    fps = dict(results.get() for _ in jobs)
    for job in jobs:
        job.join()
    return fps[0], fps[1]


def rounds_against_plain(env: str, variant: str, timesteps: int, rounds: int) -> tuple[list[float], list[float]]:
    """Plain PPO's and the variant's fps over ``rounds`` side-by-side rounds, the cores swapped each round."""
    plain, other = [], []
    for r in range(rounds):
        if r % 2 == 0:
            p, o = side_by_side(env, ("plain", variant), timesteps)
        else:
            o, p = side_by_side(env, (variant, "plain"), timesteps)
        plain.append(p)
        other.append(o)
    return plain, other


def wrapper_share(env: str, timesteps: int) -> float:
    """Share of an embedding-scheme training run spent in the wrapper's own step."""
    TimedShapedReward.seconds = 0.0
    model = variant_model(env, TimedShapedReward)
    t0 = time.perf_counter()
    model.learn(timesteps)
    return TimedShapedReward.seconds / (time.perf_counter() - t0)


def spread(ratios: list[float]) -> str:
    return f"{statistics.median(ratios):.3f} [{min(ratios):.3f}, {max(ratios):.3f}]"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--envs", nargs="+", default=["pendulum", "reacher", "halfcheetah"])
    p.add_argument("--timesteps", type=int, default=20_480)
    p.add_argument("--rounds", type=int, default=4, help="side-by-side rounds per variant, cores swapped each")
    args = p.parse_args()
    if len(os.sched_getaffinity(0)) < 2:
        raise SystemExit("embedding_reward_speed: needs 2 cores to run two variants side by side")
    torch.set_num_threads(1)
    print(f"{args.rounds} side-by-side rounds per variant, {args.timesteps} steps per run\n")
    print("| env | encoder | plain PPO fps | embedding scheme fps | embedding / plain | cost only fps | "
          "cost only / plain | reward call µs: torch / numpy | 1 − in-run wrapper share |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for env in args.envs:
        plain_e, shaped = rounds_against_plain(env, "embedding", args.timesteps, args.rounds)
        plain_c, cost = rounds_against_plain(env, "cost only", args.timesteps, args.rounds)
        share = wrapper_share(env, args.timesteps)
        cfg, make, cpc, reward = env_parts(env)
        encoder = "trained" if (ROOT / "models" / env / "cpc.pt").exists() else "untrained"
        print(
            f"| {env} | {encoder} | {statistics.median(plain_e + plain_c):,.0f} | {statistics.median(shaped):,.0f} | "
            f"{spread([s / q for q, s in zip(plain_e, shaped)])} | {statistics.median(cost):,.0f} | "
            f"{spread([c / q for q, c in zip(plain_c, cost)])} | "
            f"{reward_call_us(torch_reward(make(), cpc), make(), cfg.ppo.n_envs):.0f} / "
            f"{reward_call_us(reward, make(), cfg.ppo.n_envs):.0f} | {1 - share:.3f} |",
            flush=True,
        )


def torch_reward(task, cpc: CPC):
    """The embedding reward as it was computed before :mod:`pcrl.frozen`: states and every goal
    state of the batch through the torch encoder on each call (for the call-time column)."""
    embed = torch_embedding(cpc)

    def reward(obs, action, next_obs):
        goals = task.goal_states(next_obs)
        n, g = goals.shape[:2]
        z = embed(np.concatenate([next_obs, goals.reshape(n * g, -1)]))
        z_goal = z[n:].reshape(n, g, -1)
        return -np.square(z[:n, None] - z_goal).sum(axis=-1).min(axis=1) + task.action_penalty(action)

    return reward


def reward_call_us(reward, env, n_envs: int, calls: int = 2000) -> float:
    """Microseconds per batched embedding-reward call for ``n_envs`` transitions."""
    rng = np.random.default_rng(0)
    obs = np.stack([env.observation_space.sample() for _ in range(n_envs)]).clip(-5, 5).astype(np.float32)
    actions = rng.uniform(-1, 1, (n_envs, env.action_space.shape[0])).astype(np.float32)
    reward(obs, actions, obs)
    t0 = time.perf_counter()
    for _ in range(calls):
        reward(obs, actions, obs)
    return (time.perf_counter() - t0) / calls * 1e6


if __name__ == "__main__":
    main()
