"""The GridWorld schemes side by side, with interval statistics: ``--schemes`` (by default
``sparse``, ``cluster`` and ``cluster_bonus``) under each PPO arm (:data:`ARMS`: the block's own
settings, SB3's defaults with Table A.4, on the raw map; ``ppo2``, stable-baselines' PPO2 defaults;
``centred``, the block's settings on the map less its mean, ``ppo.input: centred``), over
``--seeds``, with the pipeline's own stage CLIs.

    python -m studies.gridworld_schemes --envs umaze four_rooms --seeds 0 1 2 3 4 --out metrics/gridworld_schemes \
        [--presets ppo2] [--schemes sparse cluster]

Per maze: collect, train_cpc and cluster once (the env's own seed), then per arm train_ppo for
every seed and aggregate, in ``--out/<arm>/<maze>/`` (summary.json, headline.json, curves); then
prints, per arm, the report's results table and its matched-budget table. Resumable: a seed or
arm whose outputs exist is not run again.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import yaml

from pcrl.params import dump_params
from pcrl.reporting.study_provenance import Part, record_study
from pcrl.reporting.tables.gridworld import matched_budget_table, results_table
from studies.runner import Stages

ROOT = Path(__file__).resolve().parents[1]

SCHEMES = ["sparse", "cluster", "cluster_bonus"]
ARMS = {
    "sb3": {"preset": None, "input": "observation"},
    "ppo2": {"preset": "ppo2", "input": "observation"},
    "centred": {"preset": None, "input": "centred"},
}
"""Arm name -> the ``ppo`` settings it sets over the env block's."""


STAGES = Stages("collect", "train_cpc", "distance", "cluster", "train_ppo", "aggregate")
COMMITTED = ("distance.json", "headline.json", "summary.json", "summary.md")
"""The files of ``--out/<arm>/<maze>/`` that are committed (the tables read them)."""


def run_env(env: str, seeds: list[int], out: Path, presets: list[str], schemes: list[str]) -> None:
    shared = out / "shared" / env
    shared.mkdir(parents=True, exist_ok=True)
    for preset_name in presets:
        raw = yaml.safe_load((ROOT / "params.yaml").read_text())
        raw["env"], raw["seeds"] = env, seeds
        raw["envs"][env]["ppo"] |= {"schemes": schemes, **ARMS[preset_name]}
        folder = out / preset_name / env
        folder.mkdir(parents=True, exist_ok=True)
        params = folder / "params.yaml"
        params.write_text(dump_params(raw))
        data, cpc, clusters = shared / "trajectories.parquet", shared / "cpc.pt", shared / "clusters.json"
        if not clusters.exists():  # the embedding does not depend on the PPO preset
            STAGES.run("collect", params, "--out", str(shared), "--metrics", str(shared / "collect.json"))
            STAGES.run("train_cpc", params, "--data", str(data), "--model", str(cpc), "--metrics",
                  str(shared / "cpc.json"), "--curve", str(shared / "cpc_curve.tsv"))  # fmt: skip
            STAGES.run("distance", params, "--data", str(data), "--cpc", str(cpc), "--metrics",
                  str(shared / "distance.json"), "--figure", str(shared / "distance.png"),
                  "--heatmap", str(shared / "latent_to_goal.png"))  # fmt: skip
            STAGES.run("cluster", params, "--data", str(data), "--cpc", str(cpc), "--clusters", str(clusters),
                  "--metrics", str(shared / "cluster.json"), "--figure", str(shared / "clusters.png"))  # fmt: skip
        print(f"{env} {preset_name} seeds {seeds}", flush=True)  # runs done before are kept (their receipts)
        STAGES.run("train_ppo", params, "--clusters", str(clusters), "--cpc", str(cpc),
                   "--models", str(folder / "models"), "--metrics", str(folder / "ppo"))  # fmt: skip
        (folder / "distance.json").write_bytes((shared / "distance.json").read_bytes())
        STAGES.run("aggregate", params, "--runs", str(folder / "ppo"), "--cpc-metrics", str(shared / "cpc.json"),
              "--distance-metrics", str(shared / "distance.json"), "--walker-metrics", str(walker_stub(out)),
              "--headline", str(folder / "headline.json"), "--summary", str(folder / "summary.json"),
              "--table", str(folder / "summary.md"), "--curves", str(folder / "curves"),
              "--diagnostics", str(folder / "diagnostics"))  # fmt: skip


def preset_keys(preset_name: str) -> list[str]:
    preset = ARMS[preset_name]["preset"]
    return [f"ppo_presets.{preset}"] if preset else []


def walker_stub(out: Path) -> Path:
    """A GridWorld has no walker: the train_walker stage's ``{"walker": null}``."""
    path = out / "shared" / "walker.json"
    path.write_text('{"walker": null}\n')
    return path


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--envs", nargs="+", required=True, help="GridWorld env blocks of params.yaml")
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    p.add_argument("--presets", nargs="+", choices=list(ARMS), default=["sb3", "ppo2"],
                   help="the arms (default: sb3 ppo2)")  # fmt: skip
    p.add_argument("--schemes", nargs="+", default=SCHEMES, help=f"default: {' '.join(SCHEMES)}")
    p.add_argument("--out", required=True, help="output folder (kept: reruns resume)")
    p.add_argument("--print-only", action="store_true", help="print the tables of an existing --out, run nothing")
    args = p.parse_args()
    out = Path(args.out)
    if not args.print_only:
        for env in args.envs:
            run_env(env, args.seeds, out, args.presets, args.schemes)
        for preset_name in args.presets:
            parts = {env: Part(keys=[f"envs.{env}", "statistics", *preset_keys(preset_name)], env=env,
                               schemes=args.schemes, stages=STAGES.names,
                               written=[out / preset_name / env / name for name in COMMITTED])
                     for env in args.envs}  # fmt: skip
            record_study(out / preset_name, __spec__.name, parts, params_file=ROOT / "params.yaml")
    for preset_name in args.presets:
        print(f"\n### PPO preset: {preset_name}\n")
        print(results_table(out / preset_name), matched_budget_table(out / preset_name), sep="\n\n")


if __name__ == "__main__":
    main()
