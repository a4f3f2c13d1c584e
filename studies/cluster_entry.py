"""Where the GridWorld cluster schemes lose episodes: entering the goal's cluster, or going from
there to the goal.

    python -m studies.cluster_entry --models OUT --envs umaze four_rooms block_maze --seeds 0 1 2 3 4 \\
        --out metrics/gridworld_schemes/cluster_entry.json

Runs the trained policies of ``studies/gridworld_schemes.py`` (``--models``: the ``--out`` it ran
with, which holds ``<preset>/<maze>/models/seed<k>/`` and the clusters in
``shared/<maze>/clusters.json``; only the tables are committed) on the
evaluation's start states (deterministic actions, as evaluation does) and splits the episodes by
where they start: inside the goal's cluster, or outside it; for those outside, how many entered the
goal's cluster and how many reached the goal, for each arm of ``--presets`` (default: sb3 and
ppo2). ``cluster`` is the two-step policy (the first policy
until the cluster is entered, the second from then on), ``cluster_bonus`` the one policy. An
existing ``--out`` keeps the presets this run does not replay (a study re-run for one preset).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np
from stable_baselines3 import PPO

from pcrl.atomic import write_json
from pcrl.envs import make_env
from pcrl.params import load_params
from pcrl.reporting.study_provenance import Part, record_study
from pcrl.rl.ppo import EVAL_SEED
from pcrl.rl.rewards.cluster import GoalClusterReached

ROOT = Path(__file__).resolve().parents[1]

LEARNERS = {"cluster": ("cluster_to_cluster", "cluster_to_goal"), "cluster_bonus": ("cluster_bonus", "cluster_bonus")}
"""Scheme -> (the policy acting before the goal's cluster is entered, the one acting after)."""


def episodes(cfg, cell_cluster, goal_cluster: int, before: PPO, after: PPO) -> dict[str, int]:
    counts = {"inside_starts": 0, "inside_reached_goal": 0, "outside_starts": 0,
              "outside_entered_cluster": 0, "outside_reached_goal": 0}  # fmt: skip
    for i in range(cfg.ppo.eval_episodes):
        env = GoalClusterReached(make_env(cfg), cell_cluster, goal_cluster)
        obs, info = env.reset(seed=EVAL_SEED + i)
        where = "inside" if info["goal_cluster_reached"] else "outside"
        reached, done = False, False
        while not done:
            policy = after if info["goal_cluster_reached"] else before
            obs, _, terminated, truncated, info = env.step(policy.predict(obs[None], deterministic=True)[0][0])
            reached |= info["is_success"]
            done = terminated or truncated
        counts[f"{where}_starts"] += 1
        counts[f"{where}_reached_goal"] += reached
        if where == "outside":
            counts["outside_entered_cluster"] += info["goal_cluster_reached"]
    return counts


def policy_files(args: argparse.Namespace) -> list[Path]:
    """Every policy the replay loads: per arm, maze, seed and scheme, both of :data:`LEARNERS`."""
    return [Path(args.models, preset, env, "models", f"seed{seed}", f"{name}.zip")
            for preset in args.presets for env in args.envs for seed in args.seeds
            for name in dict.fromkeys(name for pair in LEARNERS.values() for name in pair)]  # fmt: skip


def study(args: argparse.Namespace) -> dict:
    params = load_params(Path(args.params))
    out: dict = {}
    if missing := [str(p) for p in policy_files(args) if not p.is_file()]:
        raise SystemExit(f"cluster_entry: error: {missing[0]}: missing ({len(missing)} policies in all); "
                         "run studies/gridworld_schemes.py for those --presets, --envs and --seeds first")  # fmt: skip
    for preset in args.presets:
        for env in args.envs:
            clusters = json.loads((Path(args.models) / "shared" / env / "clusters.json").read_text())
            cell_cluster = {(r, c): k for r, c, k in clusters["cells"]}
            models = Path(args.models) / preset / env / "models"
            for scheme, (first, second) in LEARNERS.items():
                per_seed = {}
                for seed in args.seeds:
                    folder = models / f"seed{seed}"
                    before, after = (PPO.load(folder / f"{name}.zip", device="cpu") for name in (first, second))
                    goal = clusters["goal_cluster"]
                    per_seed[str(seed)] = episodes(params.envs[env], cell_cluster, goal, before, after)
                total = {k: int(np.sum([s[k] for s in per_seed.values()])) for k in next(iter(per_seed.values()))}
                out.setdefault(preset, {}).setdefault(env, {})[scheme] = {"total": total, "per_seed": per_seed}
                print(preset, env, scheme, total, flush=True)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--params", default=str(ROOT / "params.yaml"))
    p.add_argument("--models", required=True, help="studies/gridworld_schemes.py's work folder")
    p.add_argument("--presets", nargs="+", default=["sb3", "ppo2"],
                   help="the arms of --models to replay (the study's others, e.g. centred, train no cluster_bonus)")
    p.add_argument("--envs", nargs="+", required=True)
    p.add_argument("--seeds", type=int, nargs="+", required=True)
    p.add_argument("--out", required=True, help="output JSON")
    args = p.parse_args()
    kept = json.loads(Path(args.out).read_text()) if Path(args.out).exists() else {}
    made = study(args)
    write_json(args.out, {**kept, **made})
    arms = os.path.relpath(Path(args.models).resolve(), ROOT)  # the gridworld_schemes output whose policies it replays
    parts = {f"{preset}/{env}": Part(keys=[f"envs.{env}"], env=env, reads=[Path(arms, preset).as_posix()])
             for preset, envs in made.items() for env in envs}  # fmt: skip
    record_study(args.out, __spec__.name, parts, params_file=args.params)


if __name__ == "__main__":
    main()
