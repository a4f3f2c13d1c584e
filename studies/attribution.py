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
steps with one), each arm runs on one core, two arms at a time: train_cpc with the arm's ``cpc.geodesic``
where it reads CPC, then train_ppo for every seed, all with the pipeline's own stage CLIs and the env's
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
A rerun keeps an arm's CPC when the code, the arm's params and the walks it was made from are the
ones it would be made from now (``cpc.inputs`` beside it).
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy import stats

from pcrl.analysis.statistics import improvement, score_intervals
from pcrl.atomic import write_json
from pcrl.codebase import digest, files_digest, transitive_files
from pcrl.data.trajectories import read_parquet
from pcrl.envs import KINDS, kind_of, make_env
from pcrl.params import Params, dump_params
from pcrl.reporting.study_provenance import Part, record_study
from pcrl.representation.cpc import load_cpc
from pcrl.rl.rewards.potential import embedding_distance, env_potential
from studies.runner import Stages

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


STAGES = Stages("train_walker", "collect", "train_cpc", "train_ppo")


def arm_params(raw: dict[str, Any], env: str, arm: str, seeds: list[int]) -> dict[str, Any]:
    """params.yaml's content for one arm: the env active, its seeds, its scheme and its geodesic."""
    out = json.loads(json.dumps(raw))
    out["env"], out["seeds"] = env, seeds
    block = out["envs"][env]
    spec = arms_for(Params.model_validate(out).active)[arm]
    block["ppo"]["schemes"] = [spec["scheme"]]
    block["ppo"]["workers"] = 1  # the study runs JOBS arms side by side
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


@dataclass(frozen=True, eq=False)
class Arm:
    """One arm of one env, ready to run: its params file, config and the env's walker and walks."""

    env: str
    name: str
    scheme: str
    params: Path
    cfg: Any
    walker: Path
    walks: Path
    folder: Path
    metrics: Path

    @property
    def reads_cpc(self) -> bool:
        return self.scheme == "potential"

    @property
    def cost(self) -> int:
        """Rough order of its wall time: CPC with the temporal head's long fit, then CPC, then PPO alone."""
        geodesic = self.cfg.cpc.geodesic
        if not self.reads_cpc:
            return 0
        return 2 if geodesic is not None and geodesic.method == "temporal" else 1


def prepare_env(env: str, seeds: list[int], work: Path, raw: dict[str, Any], reuse: dict[str, Path]) -> list[Arm]:
    """Writes every arm's params, trains the env's walker where its kind steps with one and
    collects its walks (or takes them from ``reuse``: ``walker``, ``walks``)."""
    names = arms_for(Params.model_validate({**raw, "env": env}).active)
    arms = []
    walker = reuse.get("walker", work / f"attribution-{env}" / "walker")
    walks = reuse.get("walks", work / f"attribution-{env}" / "trajectories.parquet")
    for name, spec in names.items():
        content = arm_params(raw, env, name, seeds)
        folder = _folder(work, env, name)
        (folder / "params.yaml").write_text(dump_params(content))
        cfg = Params.model_validate(content).active
        metrics = _metrics(work, env, name)
        arms.append(Arm(env, name, spec["scheme"], folder / "params.yaml", cfg, walker, walks, folder, metrics))
    if kind_of(arms[0].cfg).needs_walker and "walker" not in reuse:
        STAGES.run("train_walker", arms[0].params, "--out", str(walker),
                   "--metrics", str(walker.parent / "walker.json"))  # fmt: skip
    if "walks" not in reuse:  # deterministic: the same bytes on a rerun
        STAGES.run("collect", arms[0].params, "--walker", str(walker), "--out", str(walks.parent),
              "--metrics", str(walks.parent / "collect.json"))  # fmt: skip
    return arms


STAMP = "cpc.inputs"
"""Beside an arm's ``cpc.pt``: the digest of what train_cpc made it from, so that a rerun keeps it."""


def cpc_inputs(arm: Arm) -> str:
    """A digest of the code, the arm's params and the walks that train_cpc's output depends on."""
    modules = transitive_files(("stages.train_cpc",), ROOT, discover=False)
    parts = [files_digest(modules, ROOT), digest(arm.params.read_bytes()), digest(arm.walks.read_bytes())]
    return digest("\n".join(parts).encode())


def cpc_stands(arm: Arm) -> bool:
    """The arm's CPC outputs are there and were made from what it would be made from now."""
    made = [arm.folder / name for name in ("cpc.pt", "cpc.json", "cpc_curve.tsv", STAMP)]
    return all(p.is_file() for p in made) and (arm.folder / STAMP).read_text() == cpc_inputs(arm)


def run_arm(arm: Arm, seeds: list[int]) -> dict[str, Any]:
    """train_cpc where the arm reads CPC, then train_ppo for every seed; its shaping measures and finals."""
    cpc = arm.folder / "cpc.pt" if arm.reads_cpc else None
    if cpc is not None and not cpc_stands(arm):
        STAGES.run("train_cpc", arm.params, "--data", str(arm.walks), "--model", str(cpc), "--metrics",
              str(arm.folder / "cpc.json"), "--curve", str(arm.folder / "cpc_curve.tsv"))  # fmt: skip
        (arm.folder / STAMP).write_text(cpc_inputs(arm))
    print(f"{arm.env} {arm.name}: seeds {seeds}", flush=True)
    STAGES.run("train_ppo", arm.params, "--clusters", str(arm.folder / "none.json"),
          "--cpc", str(cpc or arm.folder / "none.pt"), "--walker", str(arm.walker), "--walks", str(arm.walks),
          "--models", str(arm.folder / "ppo"), "--metrics", str(arm.metrics))  # fmt: skip
    finals = [_final(arm.metrics / f"seed{s}" / f"{arm.scheme}.json") for s in seeds]
    print(f"{arm.env} {arm.name}: done", flush=True)
    return {
        "shaping": None if arm.name == "sparse" else shaping_measures(arm.cfg, cpc, arm.walks),
        "per_seed": {str(s): f for s, f in zip(seeds, finals)},
    }


def intervals(results: dict[str, Any], stats_cfg) -> dict[str, Any]:
    """Adds each arm's score intervals and its probability of beating ``sparse`` and ``oracle``."""
    for result in results.values():
        for column in [c for c in COLUMNS if None not in [f[c] for f in result["per_seed"].values()]]:
            own = [f[column] for f in result["per_seed"].values()]
            result[column] = score_intervals(own, stats_cfg)
            for other in ("sparse", "oracle"):
                theirs = [f[column] for f in results[other]["per_seed"].values()]
                beats = None if result is results[other] else improvement(own, theirs, stats_cfg)
                result[f"{column}_beats_{other}"] = beats
    return results


def run_study(envs: list[str], seeds: list[int], work: Path, params_file: Path,
              reuse: dict[str, dict[str, Path]]) -> dict[str, dict[str, Any]]:  # fmt: skip
    """Every arm of every env (module doc): the walks first, then the arms of all envs, :data:`JOBS`
    at once, the slowest first."""
    raw = yaml.safe_load(params_file.read_text())
    arms = [arm for env in envs for arm in prepare_env(env, seeds, work, raw, reuse.get(env, {}))]
    order = sorted(arms, key=lambda a: -a.cost)
    with ThreadPoolExecutor(JOBS) as pool:  # each arm on one core; every stage deterministic
        done = dict(zip(order, pool.map(lambda a: run_arm(a, seeds), order)))
    stats_cfg = Params.model_validate(raw).statistics
    return {env: intervals({a.name: done[a] for a in arms if a.env == env}, stats_cfg) for env in envs}


COLUMNS = ("success_rate", "success_far")
JOBS = 2
"""Arms trained at once (one core each)."""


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
    record.update(run_study(args.envs, args.seeds, Path(args.work), Path(args.params), reuse))
    write_json(out, dict(sorted(record.items())))
    record_study(out, __spec__.name, {env: study_part(env, reuse.get(env, {})) for env in args.envs},
                 params_file=args.params)  # fmt: skip


def study_part(env: str, reuse: dict[str, Path]) -> Part:
    """What an env's arms read: its block, the blocks whose geodesic an arm takes, the statistics;
    and the env's pipeline results when its walker or walks were reused."""
    taken = {g for arm in MAZE_ARMS.values() if isinstance(g := arm.get("geodesic"), str) and g != "shipped"}
    keys = [f"envs.{env}", "statistics", *(f"envs.{g}.cpc.geodesic" for g in sorted(taken - {env}))]
    schemes = sorted({arm["scheme"] for arms in (MAZE_ARMS, CONTINUOUS_ARMS) for arm in arms.values()})
    return Part(keys=keys, env=env, schemes=schemes, stages=STAGES.names, reads=[env] if reuse else [])


if __name__ == "__main__":
    main()
