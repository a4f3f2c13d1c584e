"""What gives the far-start boost: the same ``potential`` scheme with Φ from each of the distances
the pipeline can learn from the walks, beside ``sparse`` and ``oracle``.

    python -m studies.attribution --envs serpentine four_rooms_far umaze_far --seeds 0 1 2 3 4
    python -m studies.attribution --envs antmaze \
        --reuse antmaze:walker=models/antmaze/walker antmaze:walks=data/antmaze/trajectories.parquet

The arms of a maze (:data:`MAZE_ARMS`), each Φ = ``potential_scale · (1 − d / D)``:

- ``z``: the paper's CPC embedding itself (``cpc.geodesic: null``);
- ``temporal``: CPC + the head learnt by expectile TD over the walks (AntMaze's shipped block);
- ``qrl``: CPC + a head fitted by quasimetric RL's objective over the same walks (:data:`QRL`);
- ``graph``: CPC + the head fitted to shortest paths through the walks' graph (the maze's shipped
  block: what the pipeline's ``potential`` is on these mazes);
- ``oracle`` (the true path distance) and ``sparse`` (no shaping), the ceiling and the floor.

Where no state recurs (AntMaze, :data:`CONTINUOUS_ARMS`) the shipped temporal head against the walk
graph joined by latent nearest neighbours, with ``sparse`` and ``oracle``.

Per env the walks are collected once (the env's own seed; a walker trained first where the kind
steps with one), train_cpc runs for every arm that reads CPC with the arm's ``cpc.geodesic`` (two
at a time), then train_ppo for every seed, all with the pipeline's own stage CLIs and the env's
shipped budgets. Per arm it measures Φ against the true distance's Φ over every free cell (over
walk states where the env cannot list its states): Spearman, the largest |ΔΦ| as a share of
``potential_scale``, and the share of maze edges (walk steps) whose Φ does not rise towards the
goal (a step the shaping pays for going the wrong way); and per seed the final success and that of
the far third, with intervals and the probability of beating ``sparse`` and ``oracle`` (the
pipeline's bootstrap, ``statistics`` in params.yaml).

Writes ``--out`` (``metrics/attribution.json``). Each arm's CPC and policies go to
``models/attribution-<env>-<arm>/``, its run metrics to ``metrics/attribution-<env>-<arm>/ppo``
(both ignored by git), beside the pipeline's own folders: train_ppo keeps the runs whose receipts
still stand on a rerun, and copies those the pipeline already ran with the same key (``sparse``,
``oracle`` and the shipped head's ``potential`` when that env's pipeline ran in this workspace).
CPC is trained again on a rerun, to the same bytes.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy import stats

from pcrl.analysis.statistics import improvement, score_intervals
from pcrl.atomic import write_json
from pcrl.data.trajectories import read_parquet
from pcrl.envs import KINDS, kind_of, make_env
from pcrl.params import Params
from pcrl.representation.cpc import load_cpc
from pcrl.rl.rewards.potential import embedding_distance, env_potential

ROOT = Path(__file__).resolve().parents[1]

QRL = {"method": "qrl", "dimensions": 8, "fit_steps": 10000, "batch_size": 1024, "learning_rate": 3e-4, "margin": 0.05}
"""Quasimetric RL's settings (OGBench's: learning rate 3e-4, batch 1024, ε 0.05) with the graph
head's 8 coordinates; 10,000 steps."""
CONTINUOUS_GRAPH = {"method": "graph", "states": 8000, "neighbours": 8, "dimensions": 16, "fit_steps": 3000}
"""The walk-graph head where states never recur (AntMaze): 8,000 nodes (the graph's distances are
dense), joined also to their 8 nearest neighbours in the CPC latent (docs/latent-geometry.md), with
the temporal head's 16 coordinates."""
MAZE_ARMS: dict[str, dict[str, Any]] = {
    "sparse": {"scheme": "sparse"},
    "z": {"scheme": "potential", "geodesic": None},
    "temporal": {"scheme": "potential", "geodesic": "antmaze"},
    "qrl": {"scheme": "potential", "geodesic": QRL},
    "graph": {"scheme": "potential", "geodesic": "shipped"},
    "oracle": {"scheme": "oracle"},
}
"""Arm -> the scheme it trains and its ``cpc.geodesic``: a block, null, ``shipped`` (the env's
own) or the name of the env whose block it takes."""
CONTINUOUS_ARMS: dict[str, dict[str, Any]] = {
    "sparse": {"scheme": "sparse"},
    "temporal": {"scheme": "potential", "geodesic": "shipped"},
    "graph": {"scheme": "potential", "geodesic": CONTINUOUS_GRAPH},
    "oracle": {"scheme": "oracle"},
}
"""AntMaze, where no state recurs: its shipped temporal head against the graph joined by latent
nearest neighbours."""


def arms_for(cfg) -> dict[str, dict[str, Any]]:
    """The arms of an env: every one on a maze whose cells the walks cover, the continuous ones elsewhere."""
    return MAZE_ARMS if KINDS[cfg.kind].family == "maze" else CONTINUOUS_ARMS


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
    spec = arms_for(Params.model_validate(out).active)[arm]
    block["ppo"]["schemes"] = [spec["scheme"]]
    geodesic = spec.get("geodesic", "shipped")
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


def run_env(env: str, seeds: list[int], work: Path, params_file: Path, reuse: dict[str, Path]) -> dict[str, Any]:
    """Every arm of ``env`` (module doc); ``reuse``: a walker folder or walks file to take instead
    of training or collecting them (``walker``, ``walks``)."""
    raw = yaml.safe_load(params_file.read_text())
    arms = arms_for(Params.model_validate({**raw, "env": env}).active)
    params, cfgs = {}, {}
    for arm in arms:
        content = arm_params(raw, env, arm, seeds)
        params[arm] = _folder(work, env, arm) / "params.yaml"
        params[arm].write_text(yaml.safe_dump(content, sort_keys=False))
        cfgs[arm] = Params.model_validate(content).active
    first = params[next(iter(arms))]
    walker = reuse.get("walker", work / f"attribution-{env}" / "walker")
    if kind_of(cfgs[next(iter(arms))]).needs_walker and "walker" not in reuse:
        stage("train_walker", first, "--out", str(walker), "--metrics", str(walker.parent / "walker.json"))
    walks = reuse.get("walks", work / f"attribution-{env}" / "trajectories.parquet")
    if "walks" not in reuse:  # deterministic: the same bytes on a rerun
        stage("collect", first, "--walker", str(walker), "--out", str(walks.parent),
              "--metrics", str(walks.parent / "collect.json"))  # fmt: skip
    cpc_arms = [arm for arm in arms if arms[arm]["scheme"] == "potential"]
    with ThreadPoolExecutor(JOBS) as pool:  # each fit on one core; deterministic, so train_ppo keeps its runs
        list(pool.map(lambda arm: stage("train_cpc", params[arm], "--data", str(walks), "--model",
                                        str(_folder(work, env, arm) / "cpc.pt"), "--metrics",
                                        str(_folder(work, env, arm) / "cpc.json"), "--curve",
                                        str(_folder(work, env, arm) / "cpc_curve.tsv")), cpc_arms))  # fmt: skip
    results: dict[str, Any] = {}
    for arm, spec in arms.items():
        folder = _folder(work, env, arm)
        cpc = folder / "cpc.pt" if arm in cpc_arms else None
        print(f"{env} {arm}: seeds {seeds}", flush=True)
        stage("train_ppo", params[arm], "--clusters", str(folder / "none.json"), "--cpc", str(cpc or folder / "none.pt"),
              "--walker", str(walker), "--walks", str(walks), "--models", str(folder / "ppo"),
              "--metrics", str(_metrics(work, env, arm)))  # fmt: skip
        finals = [_final(_metrics(work, env, arm) / f"seed{s}" / f"{spec['scheme']}.json") for s in seeds]
        results[arm] = {
            "shaping": None if arm == "sparse" else shaping_measures(cfgs[arm], cpc, walks),
            "per_seed": {str(s): f for s, f in zip(seeds, finals)},
        }
    stats_cfg = Params.model_validate(raw).statistics
    for result in results.values():
        for column in [c for c in COLUMNS if None not in [f[c] for f in result["per_seed"].values()]]:
            own = [f[column] for f in result["per_seed"].values()]
            result[column] = score_intervals(own, stats_cfg)
            for other in ("sparse", "oracle"):
                theirs = [f[column] for f in results[other]["per_seed"].values()]
                result[f"{column}_beats_{other}"] = None if result is results[other] else improvement(own, theirs, stats_cfg)
    return results


COLUMNS = ("success_rate", "success_far")
JOBS = 2
"""CPC fits at once (one core each)."""


def _folder(work: Path, env: str, arm: str) -> Path:
    """An arm's CPC and policies: ``<work>/attribution-<env>-<arm>/``, beside the pipeline's
    ``models/<env>/``, so that train_ppo copies a run the pipeline already ran with the same key."""
    folder = work / f"attribution-{env}-{arm}"
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def _metrics(work: Path, env: str, arm: str) -> Path:
    """An arm's per-run metrics, ``metrics/attribution-<env>-<arm>/ppo`` beside the pipeline's
    ``metrics/<env>/ppo`` when ``work`` is ``models`` (train_ppo's copies look there)."""
    return work.parent / "metrics" / f"attribution-{env}-{arm}" / "ppo"


def _final(path: Path) -> dict[str, float | None]:
    final = json.loads(path.read_text())["final"]
    return {c: None if final.get(c) is None else float(final[c]) for c in COLUMNS}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--params", default=str(ROOT / "params.yaml"), help="the settings the arms start from")
    p.add_argument("--envs", nargs="+", default=["serpentine", "four_rooms_far", "umaze_far"])
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    p.add_argument("--out", default="metrics/attribution.json", help="output JSON (other envs in it are kept)")
    p.add_argument("--work", default="models", help="where each arm's folder goes (kept: reruns resume)")
    p.add_argument("--reuse", nargs="+", default=[], metavar="ENV:walker=PATH|ENV:walks=PATH",
                   help="take an env's walker folder or walks file instead of training or collecting them")  # fmt: skip
    args = p.parse_args()
    reuse: dict[str, dict[str, Path]] = {}
    for item in args.reuse:
        env, _, rest = item.partition(":")
        what, _, path = rest.partition("=")
        if what not in ("walker", "walks") or not path:
            raise SystemExit(f"--reuse {item}: expected ENV:walker=PATH or ENV:walks=PATH")
        reuse.setdefault(env, {})[what] = Path(path)
    out = Path(args.out)
    record = json.loads(out.read_text()) if out.exists() else {}
    for env in args.envs:
        record[env] = run_env(env, args.seeds, Path(args.work), Path(args.params), reuse.get(env, {}))
        write_json(out, dict(sorted(record.items())))


if __name__ == "__main__":
    main()
