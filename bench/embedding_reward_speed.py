"""PPO throughput with the batched embedding reward against plain PPO on the same control env.

    python bench/embedding_reward_speed.py [--envs pendulum reacher halfcheetah] [--timesteps 20480]

Both variants use the env's PPO params, one torch thread, the same seed and budget, in one process,
in ``--repeats`` pairs of alternating order (plain first, then embedding first, ...); the table shows
the median fps of each and the median of the pairs' ratios (this VM's throughput drifts by ±20 %
between runs). The embedding scheme also learns differently from plain PPO, so a third variant
computes the embedding reward at every step but hands PPO the sparse one: the same learning, bit for
bit, and the wrapper's cost alone. The last column needs no second run: the share of the embedding
scheme's own training time spent in the wrapper's step (reward included), timed inside the run; one
minus it is the throughput ratio free of drift. The
encoder is the trained ``models/<env>/cpc.pt`` when present, otherwise an untrained CPC of the env's
config: the cost is the same. The ratio is what the ``embedding`` scheme costs (target >= 0.95).
The call-time column times one batched reward call the way it was computed before the numpy
encoder (torch, every goal state on every call) and as it is now.
"""

from __future__ import annotations

import argparse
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


def fps(make, cfg, timesteps: int, wrap=None) -> float:
    model = build_ppo(make, cfg, seed=0, wrap=wrap)
    t0 = time.perf_counter()
    model.learn(timesteps)
    return model.num_timesteps / (time.perf_counter() - t0)


def wrapper_share(make, cfg, timesteps: int, reward) -> float:
    """Share of an embedding-scheme training run spent in the wrapper's own step."""
    TimedShapedReward.seconds = 0.0
    model = build_ppo(make, cfg, seed=0, wrap=lambda v: TimedShapedReward(v, reward))
    t0 = time.perf_counter()
    model.learn(timesteps)
    return TimedShapedReward.seconds / (time.perf_counter() - t0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--envs", nargs="+", default=["pendulum", "reacher", "halfcheetah"])
    p.add_argument("--timesteps", type=int, default=20_480)
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args()
    torch.set_num_threads(1)
    params = load_params(ROOT / "params.yaml")
    print("| env | encoder | timesteps | plain PPO fps | embedding scheme fps | embedding / plain | wrapper cost "
          "only: fps | cost only / plain | reward call µs: torch / numpy | 1 − in-run wrapper share |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|")
    for env in args.envs:
        cfg = params.envs[env]
        make = lambda cfg=cfg: make_env(cfg)  # noqa: E731
        checkpoint = ROOT / "models" / env / "cpc.pt"
        cpc = load_cpc(checkpoint) if checkpoint.exists() else CPC(make().observation_space.shape, cfg.cpc)
        reward = embedding_distance_reward(make(), cpc)
        plain, shaped, cost = [], [], []
        for i in range(args.repeats):
            runs = [
                (plain, None),
                (shaped, lambda v, r=reward: ShapedReward(v, r)),
                (cost, lambda v, r=reward: CostOnly(v, r)),
            ]
            for out, wrap in runs if i % 2 == 0 else runs[::-1]:
                out.append(fps(make, cfg.ppo, args.timesteps, wrap=wrap))
        ratio = statistics.median(s / p for p, s in zip(plain, shaped))
        cost_ratio = statistics.median(c / p for p, c in zip(plain, cost))
        share = wrapper_share(make, cfg.ppo, args.timesteps, reward)
        encoder = "trained" if checkpoint.exists() else "untrained"
        print(
            f"| {env} | {encoder} | {args.timesteps} | {statistics.median(plain):,.0f} | "
            f"{statistics.median(shaped):,.0f} | {ratio:.3f} | {statistics.median(cost):,.0f} | {cost_ratio:.3f} | "
            f"{reward_call_us(torch_reward(make(), cpc), make(), cfg.ppo.n_envs):.0f} / "
            f"{reward_call_us(reward, make(), cfg.ppo.n_envs):.0f} | {1 - share:.3f} |"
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
