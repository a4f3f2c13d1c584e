"""How the latent distance holds up across seeds: collect, train_cpc, distance and cluster for each
maze × seed (``envs.<maze>.seed``), under each of ``PRESETS`` (the default embedding, the paper's CPC
alone, CPC variants), each run in its own folder with the stages' own CLIs.

    python -m studies.latent_seeds --envs umaze four_rooms block_maze serpentine --seeds 0 1 2 3 4 \\
        --out metrics/latent_seeds.json

Writes, per env, preset and seed, the latent and Euclidean Spearman over all pairs and over the far
third, the order accuracy, and how many regions of the maze the goal's k-means cluster covers; and
prints the table of docs/latent-geometry.md (min / median / max over seeds). Runs ``--jobs`` seeds at once.

``--data antmaze=path/to/trajectories.parquet`` reuses one collection for every seed of that env
(an AntMaze collection takes half an hour): the seed then drives CPC, its head, k-means and the
sampled pairs, not the walks.

An ``--out`` file that exists keeps the envs this run does not make, with their records: the study
can be run an env at a time (``--envs antmaze --data antmaze=…`` alone, say) into one file.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import yaml

from pcrl.atomic import write_json
from pcrl.reporting.study_provenance import Part, record_study
from studies.runner import Stages

ROOT = Path(__file__).resolve().parents[1]
STAGES = Stages("collect", "train_cpc", "distance", "cluster")
PRESETS: dict[str, dict[str, object]] = {
    "default": {},
    "paper": {"cpc.geodesic": None},
    "paper_off_sphere": {"cpc.geodesic": None, "cpc.normalize_embedding": False},
    "paper_k20": {"cpc.geodesic": None, "cpc.predict_length": 20},
    "paper_5x_walks": {"cpc.geodesic": None, "collect.trajectories": 1000},
}
"""Overrides of an env block (dotted keys): the default embedding; the paper's, CPC alone; and CPC
variants that might make it global on their own: embeddings off the unit sphere, 20 predicted steps
instead of 10, five times Table A.2's walks."""


def run_one(env: str, seed: int, preset: str, work: Path, data: Path | None = None) -> dict:
    raw = yaml.safe_load((ROOT / "params.yaml").read_text())
    raw["env"] = env
    raw["envs"][env]["seed"] = seed
    for key, value in PRESETS[preset].items():
        *path, last = key.split(".")
        block = raw["envs"][env]
        for part in path:
            block = block[part]
        block[last] = value
    out = work / f"{env}-{preset}-{seed}"
    if not (out / "clusters.png").exists():  # the last output: not done (or cut short), start over
        shutil.rmtree(out, ignore_errors=True)
        out.mkdir(parents=True)
        _run_stages(raw, out, env, seed, preset, data)
    distance = json.loads((out / "distance.json").read_text())
    cluster = json.loads((out / "cluster.json").read_text())
    return {
        "spearman": {name: distance[name]["spearman"] for name in ("latent", "euclidean")},
        "far_spearman": {name: distance["bands"][name]["far"]["spearman"] for name in ("latent", "euclidean")},
        "order": {name: distance["order"][name]["fraction_right"] for name in ("latent", "euclidean")},
        "goal_cluster_regions": cluster["goal_cluster_regions"],
    }


def _run_stages(raw: dict, out: Path, env: str, seed: int, preset: str, data: Path | None) -> None:
    (out / "params.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    collect = [] if data else [["collect", "--out", str(out), "--metrics", str(out / "collect.json")]]
    data = data or out / "trajectories.parquet"
    steps = [
        *collect,
        ["train_cpc", "--data", str(data), "--model", str(out / "cpc.pt"), "--metrics", str(out / "cpc.json"),
         "--curve", str(out / "cpc_curve.tsv")],  # fmt: skip
        ["distance", "--data", str(data), "--cpc", str(out / "cpc.pt"), "--metrics", str(out / "distance.json"),
         "--figure", str(out / "distance.png"), "--heatmap", str(out / "latent_to_goal.png")],  # fmt: skip
        ["cluster", "--data", str(data), "--cpc", str(out / "cpc.pt"), "--clusters", str(out / "clusters.json"),
         "--metrics", str(out / "cluster.json"), "--figure", str(out / "clusters.png")],  # fmt: skip
    ]
    for stage, *args in steps:
        STAGES.run(stage, out / "params.yaml", *args, what=f"{env} seed {seed} ({preset})")


def spread(values: list[float]) -> str:
    return f"{min(values):.2f} / {float(np.median(values)):.2f} / {max(values):.2f}"


def table(results: dict) -> str:
    rows = [
        "| maze | embedding | Spearman latent (min / median / max) | Euclidean | far third latent | far third Euclidean"
        " | worst seed: latent − Euclidean (all / far) | order latent | goal cluster regions (max) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for env, presets in results.items():
        for preset, seeds in presets.items():
            runs = list(seeds.values())
            margin = min(r["spearman"]["latent"] - r["spearman"]["euclidean"] for r in runs)
            far_margin = min(r["far_spearman"]["latent"] - r["far_spearman"]["euclidean"] for r in runs)
            rows.append(
                f"| {env} | {preset} | {spread([r['spearman']['latent'] for r in runs])}"
                f" | {spread([r['spearman']['euclidean'] for r in runs])}"
                f" | {spread([r['far_spearman']['latent'] for r in runs])}"
                f" | {spread([r['far_spearman']['euclidean'] for r in runs])}"
                f" | {margin:+.2f} / {far_margin:+.2f}"
                f" | {spread([r['order']['latent'] for r in runs])}"
                f" | {max(r['goal_cluster_regions'] for r in runs)} |"
            )
    return "\n".join(rows)


def earlier(out: Path, envs: list[str]) -> dict:
    """The envs but ``envs`` of an existing ``out``, in its order (empty if there is none); a
    damaged file stops the study before it runs anything."""
    if not out.is_file():
        return {}
    fresh = "remove it to start the file afresh"
    try:
        held = json.loads(out.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise SystemExit(f"latent_seeds: error: {out}: unreadable ({err}); {fresh}") from None
    if not isinstance(held, dict):
        raise SystemExit(f"latent_seeds: error: {out}: not an object of envs; {fresh}")
    return {env: results for env, results in held.items() if env not in envs}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--envs", nargs="+", default=[], help="env blocks of params.yaml")
    p.add_argument("--data", nargs="+", default=[], metavar="ENV=PARQUET", help="one collection for every seed of ENV")
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    p.add_argument("--presets", nargs="+", choices=sorted(PRESETS), default=["default", "paper"])
    p.add_argument("--jobs", type=int, default=2, help="runs at once (each uses one core)")
    p.add_argument("--out", required=True, help="output JSON")
    p.add_argument("--work", help="keep each run's folder here and reuse finished ones (default: a temporary one)")
    p.add_argument("--print-only", action="store_true", help="print the table of an existing --out file, run nothing")
    args = p.parse_args()
    if args.print_only:
        print(table(json.loads(Path(args.out).read_text())))
        return
    collections = {env: Path(path).resolve() for env, path in (item.split("=", 1) for item in args.data)}
    results = earlier(Path(args.out), args.envs)
    jobs = [(env, preset, seed) for env in args.envs for preset in args.presets for seed in args.seeds]
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(args.jobs) as pool:
        work = Path(args.work or tmp)
        done = list(pool.map(lambda job: run_one(job[0], job[2], job[1], work, collections.get(job[0])), jobs))
    for (env, preset, seed), result in zip(jobs, done):
        results.setdefault(env, {}).setdefault(preset, {})[str(seed)] = result
    write_json(args.out, results)
    parts = {env: Part(keys=[f"envs.{env}"], env=env, stages=STAGES.names, reads=[env] if env in collections else [])
             for env in args.envs}  # fmt: skip
    record_study(args.out, __spec__.name, parts, params_file=ROOT / "params.yaml")
    print(table(results))


if __name__ == "__main__":
    main()
