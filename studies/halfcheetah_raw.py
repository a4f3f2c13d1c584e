"""Why HalfCheetah's ``raw`` cheetahs do not run to the goal: the raw reward scored on the trained
policies' own trajectories.

    python -m studies.halfcheetah_raw --models models/halfcheetah/ppo --seeds 0 1 2 3 4 \\
        --out metrics/halfcheetah/raw_reward.json

For every seed and scheme, the trained policy (``models/<env>/ppo/seed<k>/<scheme>.zip``, the
train_ppo stage's) runs the first ``--episodes`` evaluation episodes (the evaluation's start states
and deterministic actions). Along each trajectory the study splits the raw distance
‖s_{t+1} − s_g‖² into its parts — x (the goal is x = 10), the other 8 joint positions, the 9
velocities — and scores the trajectory under three returns: the discounted return PPO optimises
(γ of the env's PPO block) of −‖s − s_g‖² (the pipeline's ``raw``), the same of −‖s − s_g‖ (the
paper's "negative penalty on the distance", unsquared), and the undiscounted sum of the former.
If the running policies (``hand``, ``embedding``) score below ``raw``'s own under a return, that
return prefers not running: the reward, not the optimiser, keeps the cheetah from the goal.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from stable_baselines3 import PPO

from pcrl.atomic import write_json
from pcrl.envs import make_env
from pcrl.params import load_params
from pcrl.reporting.study_provenance import Part, record_study
from pcrl.rl.ppo import EVAL_SEED

ROOT = Path(__file__).resolve().parents[1]

SCHEMES = ["sparse", "hand", "raw", "embedding"]


def rollout(model: PPO, env, seed: int) -> dict[str, np.ndarray]:
    """One deterministic episode from ``reset(seed)``: the visited states s_1 … s_T and whether the
    goal ended it."""
    obs, _ = env.reset(seed=seed)
    states, reached = [], False
    while True:
        action = model.predict(obs, deterministic=True)[0]
        obs, _, terminated, truncated, info = env.step(action)
        states.append(obs)
        if terminated or truncated:
            reached = bool(info["is_success"])
            break
    return {"states": np.array(states), "reached": reached}


def score(states: np.ndarray, goal: np.ndarray, gamma: float) -> dict[str, float]:
    """The raw distance's parts along a trajectory and its returns."""
    diff = states - goal
    squared = np.square(diff)
    parts = {"x": squared[:, 0], "joints": squared[:, 1:9].sum(axis=1), "velocities": squared[:, 9:].sum(axis=1)}
    d2 = squared.sum(axis=1)
    discount = gamma ** np.arange(len(states))
    return {
        "steps": len(states),
        "end_x": float(states[-1, 0]),
        **{f"mean_{k}": float(v.mean()) for k, v in parts.items()},
        "return_squared_discounted": float(-(discount * d2).sum()),
        "return_distance_discounted": float(-(discount * np.sqrt(d2)).sum()),
        "return_squared": float(-d2.sum()),
    }


def study(args: argparse.Namespace) -> dict:
    params = load_params(Path(args.params))
    cfg = params.envs[args.env]
    env = make_env(cfg)
    goal = env.goal_state
    out: dict = {"env": args.env, "episodes": args.episodes, "gamma": cfg.ppo.gamma, "schemes": {}}
    for scheme in SCHEMES:
        per_seed = {}
        for seed in args.seeds:
            model = PPO.load(Path(args.models) / f"seed{seed}" / f"{scheme}.zip", device="cpu")
            runs = [rollout(model, env, EVAL_SEED + i) for i in range(args.episodes)]
            scores = [score(r["states"], goal, cfg.ppo.gamma) for r in runs]
            per_seed[str(seed)] = {
                "reached": float(np.mean([r["reached"] for r in runs])),
                **{k: float(np.mean([s[k] for s in scores])) for k in scores[0]},
            }
        keys = next(iter(per_seed.values()))
        out["schemes"][scheme] = {
            "mean": {k: float(np.mean([p[k] for p in per_seed.values()])) for k in keys},
            "per_seed": per_seed,
        }
        print(scheme, {k: round(v, 1) for k, v in out["schemes"][scheme]["mean"].items()}, flush=True)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--params", default=str(ROOT / "params.yaml"))
    p.add_argument("--env", default="halfcheetah")
    p.add_argument("--models", required=True, help="train_ppo's models folder of the env (seed*/<scheme>.zip)")
    p.add_argument("--seeds", type=int, nargs="+", required=True)
    p.add_argument("--episodes", type=int, default=10, help="evaluation start states per seed")
    p.add_argument("--out", required=True, help="output JSON")
    args = p.parse_args()
    write_json(args.out, study(args))
    part = Part(keys=[f"envs.{args.env}"], env=args.env, reads=[args.env])
    record_study(args.out, __spec__.name, {args.env: part}, params_file=args.params, keep_others=False)


if __name__ == "__main__":
    main()
