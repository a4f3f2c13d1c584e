"""PPO throughput with the cluster reward wrapper against plain PPO on the same maze.

    python -m bench.ppo_speed [--env umaze] [--timesteps 30000]

Both runs use the env's PPO params, one torch thread, the same seed and budget, in one process;
the ratio is what the ``GoalClusterReward`` wrapper costs.
"""

from __future__ import annotations

import argparse
import time

import torch

from pcrl.envs import kind_of, make_env
from pcrl.params import load_params
from pcrl.rl.ppo import build_ppo
from pcrl.rl.rewards.cluster import GoalClusterReward


def fps(make, cfg, timesteps: int) -> float:
    model = build_ppo(make, cfg, seed=0)
    t0 = time.perf_counter()
    model.learn(timesteps)
    return model.num_timesteps / (time.perf_counter() - t0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--env", default="umaze")
    p.add_argument("--timesteps", type=int, default=30_000)
    args = p.parse_args()
    torch.set_num_threads(1)
    env_cfg = load_params().envs[args.env]
    maze = kind_of(env_cfg).cells(env_cfg)
    # a fixed split into quadrants stands in for the learned clusters: the cost is the same
    cells = {
        (int(r), int(c)): int(r > maze.shape[0] // 2) * 2 + int(c > maze.shape[1] // 2)
        for r, c in maze.free_cells
    }
    goal_cluster = cells[maze.goal]
    outside = [c for c, k in cells.items() if k != goal_cluster]
    plain = fps(lambda: make_env(env_cfg), env_cfg.ppo, args.timesteps)
    wrapped = fps(
        lambda: GoalClusterReward(make_env(env_cfg, spawn_cells=outside), cells, goal_cluster),
        env_cfg.ppo,
        args.timesteps,
    )
    print("| env | timesteps | plain PPO fps | cluster-wrapper PPO fps | wrapper / plain |")
    print("|---|---|---|---|---|")
    print(f"| {args.env} | {args.timesteps} | {plain:,.0f} | {wrapped:,.0f} | {wrapped / plain:.3f} |")


if __name__ == "__main__":
    main()
