"""What gives the far-start boost: the same ``potential`` scheme with Φ from each of the distances
the pipeline can learn from the walks, beside ``sparse`` and ``oracle``, on the far-start mazes.

    python -m studies.attribution --envs serpentine four_rooms_far umaze_far --seeds 0 1 2 3 4 \\
        --out metrics/attribution.json

The arms (:data:`ARMS`), each Φ = ``potential_scale · (1 − d / D)`` over the maze's cells:

- ``z``: the paper's CPC embedding itself (``cpc.geodesic: null``);
- ``temporal``: CPC + the head learnt by expectile TD over the walks (AntMaze's shipped block);
- ``qrl``: CPC + a head fitted by quasimetric RL's objective over the same walks (:data:`QRL`);
- ``graph``: CPC + the head fitted to shortest paths through the walks' graph (the maze's shipped
  block: what the pipeline's ``potential`` is on these mazes);
- ``oracle`` (the true path distance) and ``sparse`` (no shaping), the ceiling and the floor.

Per maze the walks are collected once (the env's own seed); per arm train_cpc runs with the arm's
``cpc.geodesic`` (the env's own seed), then train_ppo for every seed, all with the pipeline's own
stage CLIs and the env's shipped budgets. Per arm it measures Φ over every free cell against the
true distance's Φ (``oracle``): Spearman, the largest |ΔΦ| (of ``potential_scale``), and the share
of maze edges whose Φ does not rise towards the goal (a step the shaping pays for going the wrong
way); and per seed the final success and that of the far third, with intervals and the probability
of beating ``sparse`` and ``oracle`` (the pipeline's bootstrap, ``statistics`` in params.yaml).

Writes ``--out`` (``metrics/attribution.json``); each arm's walks, CPC and runs stay in
``--work/<env>/<arm>/``, and a rerun keeps the runs whose receipts still stand (train_ppo's rule:
CPC is trained again, to the same bytes).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy import stats

from pcrl.analysis.statistics import improvement, score_intervals
from pcrl.atomic import write_json
from pcrl.data.trajectories import read_parquet
from pcrl.envs import make_env
from pcrl.params import Params
from pcrl.representation.cpc import load_cpc
from pcrl.rl.rewards.potential import embedding_distance, env_potential

ROOT = Path(__file__).resolve().parents[1]

QRL = {"method": "qrl", "dimensions": 8, "fit_steps": 10000, "batch_size": 1024, "learning_rate": 3e-4, "margin": 0.05}
"""Quasimetric RL's settings (OGBench's: learning rate 3e-4, batch 1024, ε 0.05) with the graph
head's 8 coordinates; 10,000 steps, as long as the temporal head's fit."""
ARMS: dict[str, dict[str, Any]] = {
    "sparse": {"scheme": "sparse"},
    "z": {"scheme": "potential", "geodesic": None},
    "temporal": {"scheme": "potential", "geodesic": "antmaze"},
    "qrl": {"scheme": "potential", "geodesic": QRL},
    "graph": {"scheme": "potential", "geodesic": "shipped"},
    "oracle": {"scheme": "oracle"},
}
"""Arm -> the scheme it trains and its ``cpc.geodesic``: a block, null, ``shipped`` (the env's
own) or the name of the env whose block it takes."""


def stage(name: str, params: Path, *args: str) -> None:
    cmd = [sys.executable, "-m", f"stages.{name}", "--params", str(params), "--no-progress", *args]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{params}: {name} failed: {(done.stderr.strip().splitlines() or ['?'])[-1]}")


def arm_params(raw: dict[str, Any], env: str, arm: str, seeds: list[int]) -> dict[str, Any]:
    """params.yaml's content for one arm: the env active, its seeds, its scheme and its geodesic."""
    out = json.loads(json.dumps(raw))
    out["env"], out["seeds"] = env, seeds
    block = out["envs"][env]
    block["ppo"]["schemes"] = [ARMS[arm]["scheme"]]
    geodesic = ARMS[arm].get("geodesic", "shipped")
    if geodesic != "shipped":
        block["cpc"]["geodesic"] = out["envs"][geodesic]["cpc"]["geodesic"] if isinstance(geodesic, str) else geodesic
    return out


MEASURED_STATES = 20_000
"""At most this many walk states (every m-th) measure Φ on an env that cannot list its states."""


def shaping_measures(cfg, cpc: Path | None, walks: Path) -> dict[str, float]:
    """Φ of the arm against the true distance's Φ, over every free cell and the maze's edges, or,
    on an env that cannot list its states, over the walks' states and steps."""
    task = make_env(cfg)
    scale = cfg.ppo.potential_scale
    if hasattr(task, "every_state"):
        states = task.every_state()
        adjacency = task.maze.adjacency.tocoo()
        a, b = adjacency.row, adjacency.col
    else:
        data = read_parquet(walks)
        rows = np.arange(0, len(data) - 1, -(-len(data) // MEASURED_STATES))
        rows = rows[data.episode[rows + 1] == data.episode[rows]]  # a state and the next of its walk
        states = np.concatenate([data.obs[rows], data.obs[rows + 1]])
        a, b = np.arange(len(rows)), len(rows) + np.arange(len(rows))
    truth = env_potential(task.goal_distance, task, walks, scale)(states)
    distance = task.goal_distance if cpc is None else embedding_distance(task, load_cpc(cpc))
    phi = env_potential(distance, task, walks, scale)(states)
    towards = truth[b] > truth[a]  # b is the nearer state of the pair
    wrong = phi[b[towards]] <= phi[a[towards]]
    return {
        "spearman": float(stats.spearmanr(phi, truth).statistic),
        "largest_gap": float(np.max(np.abs(phi - truth)) / scale),
        "wrong_edges": float(wrong.mean()),
        "edges": int(towards.sum()),
    }


def run_env(env: str, seeds: list[int], work: Path, params_file: Path) -> dict[str, Any]:
    raw = yaml.safe_load(params_file.read_text())
    shared = work / env / "walks"
    shared.mkdir(parents=True, exist_ok=True)
    walks = shared / "trajectories.parquet"
    results: dict[str, Any] = {}
    for arm in ARMS:
        folder = work / env / arm
        folder.mkdir(parents=True, exist_ok=True)
        params = folder / "params.yaml"
        content = arm_params(raw, env, arm, seeds)
        params.write_text(yaml.safe_dump(content, sort_keys=False))
        cfg = Params.model_validate(content).active
        if arm == next(iter(ARMS)):  # once per env (deterministic: the same bytes on a rerun)
            stage("collect", params, "--out", str(shared), "--metrics", str(shared / "collect.json"))
        cpc = folder / "cpc.pt" if ARMS[arm]["scheme"] == "potential" else None
        if cpc is not None:  # deterministic: the same bytes again, so train_ppo keeps the runs it has
            stage("train_cpc", params, "--data", str(walks), "--model", str(cpc), "--metrics",
                  str(folder / "cpc.json"), "--curve", str(folder / "cpc_curve.tsv"))  # fmt: skip
        print(f"{env} {arm}: seeds {seeds}", flush=True)
        stage("train_ppo", params, "--clusters", str(folder / "none.json"), "--cpc", str(cpc or folder / "none.pt"),
              "--walks", str(walks), "--models", str(folder / "models"), "--metrics", str(folder / "ppo"))  # fmt: skip
        finals = [_final(folder / "ppo" / f"seed{s}" / f"{ARMS[arm]['scheme']}.json") for s in seeds]
        results[arm] = {
            "shaping": None if arm == "sparse" else shaping_measures(cfg, cpc, walks),
            "per_seed": {str(s): f for s, f in zip(seeds, finals)},
        }
    stats_cfg = Params.model_validate(raw).statistics
    for arm, result in results.items():
        for column in ("success_rate", "success_far"):
            own = [f[column] for f in result["per_seed"].values()]
            result[column] = score_intervals(own, stats_cfg)
            for other in ("sparse", "oracle"):
                theirs = [f[column] for f in results[other]["per_seed"].values()]
                result[f"{column}_beats_{other}"] = None if arm == other else improvement(own, theirs, stats_cfg)
    return results


def _final(path: Path) -> dict[str, float]:
    final = json.loads(path.read_text())["final"]
    return {"success_rate": float(final["success_rate"]), "success_far": float(final["success_far"])}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--params", default=str(ROOT / "params.yaml"), help="the settings the arms start from")
    p.add_argument("--envs", nargs="+", default=["serpentine", "four_rooms_far", "umaze_far"])
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    p.add_argument("--out", default="metrics/attribution.json", help="output JSON (other envs in it are kept)")
    p.add_argument("--work", default="models/attribution", help="each arm's walks, CPC and runs (kept: reruns resume)")
    args = p.parse_args()
    out = Path(args.out)
    record = json.loads(out.read_text()) if out.exists() else {}
    for env in args.envs:
        record[env] = run_env(env, args.seeds, Path(args.work), Path(args.params))
        write_json(out, dict(sorted(record.items())))


if __name__ == "__main__":
    main()
