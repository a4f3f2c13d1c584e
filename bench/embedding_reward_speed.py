"""PPO throughput with the batched embedding reward against plain PPO on the same control env.

    python bench/embedding_reward_speed.py [--envs pendulum reacher halfcheetah] [--timesteps 20480]

Both variants use the env's PPO params, one torch thread, the same seed and budget, in one process,
alternating ``--repeats`` times (the best of each is kept, against noise from the other core). The
encoder is the trained ``models/<env>/cpc.pt`` when present, otherwise an untrained CPC of the env's
config: the cost is the same. The ratio is what the ``embedding`` scheme costs (target >= 0.9).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch

from pcrl.config import load_params
from pcrl.cpc import CPC, load_cpc
from pcrl.distance_rewards import ShapedReward, embedding_distance_reward
from pcrl.envs import make_env
from pcrl.ppo import build_ppo

ROOT = Path(__file__).resolve().parents[1]


def fps(make, cfg, timesteps: int, wrap=None) -> float:
    model = build_ppo(make, cfg, seed=0, wrap=wrap)
    t0 = time.perf_counter()
    model.learn(timesteps)
    return model.num_timesteps / (time.perf_counter() - t0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--envs", nargs="+", default=["pendulum", "reacher", "halfcheetah"])
    p.add_argument("--timesteps", type=int, default=20_480)
    p.add_argument("--repeats", type=int, default=2)
    args = p.parse_args()
    torch.set_num_threads(1)
    params = load_params(ROOT / "params.yaml")
    print("| env | encoder | timesteps | plain PPO fps | embedding-reward PPO fps | embedding / plain |")
    print("|---|---|---|---|---|---|")
    for env in args.envs:
        cfg = params.envs[env]
        make = lambda cfg=cfg: make_env(cfg)  # noqa: E731
        checkpoint = ROOT / "models" / env / "cpc.pt"
        cpc = load_cpc(checkpoint) if checkpoint.exists() else CPC(make().observation_space.shape, cfg.cpc)
        reward = embedding_distance_reward(make(), cpc)
        plain, shaped = 0.0, 0.0
        for _ in range(args.repeats):
            plain = max(plain, fps(make, cfg.ppo, args.timesteps))
            shaped = max(shaped, fps(make, cfg.ppo, args.timesteps, wrap=lambda v, r=reward: ShapedReward(v, r)))
        encoder = "trained" if checkpoint.exists() else "untrained"
        print(f"| {env} | {encoder} | {args.timesteps} | {plain:,.0f} | {shaped:,.0f} | {shaped / plain:.3f} |")


if __name__ == "__main__":
    main()
