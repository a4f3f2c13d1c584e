"""Train PPO under every reward scheme of the environment, for every seed (paper §5, Table A.4).

    python -m stages.train_ppo --params params.yaml --clusters models/umaze/clusters.json \\
        --cpc models/umaze/cpc.pt --walker models/umaze/walker --models models/umaze/ppo \\
        --metrics metrics/umaze/ppo

All (scheme, seed) runs of the env go out at once to ``ppo.backend`` (``pcrl.backends``: worker
processes here, or Ray tasks on a cluster). Per seed it writes ``<models>/seed<N>/``: the policies
(``<learner>.zip``) and ``runs.json`` (``pcrl.receipts``); and ``<metrics>/seed<N>/``: per scheme
``<scheme>.json`` (final evaluation on the sparse task and the effective config),
``<scheme>_curve.tsv`` (the learning curve) and ``<scheme>_diagnostics.tsv`` (SB3's training
diagnostics, one row per PPO update of each learner; columns in ``pcrl.diagnostics``). The bytes
are the same for the same params on either backend, on any machine with the same kind of CPU
(torch and BLAS pick their kernels by instruction set: the README's "Determinism"). A seed's two
folders appear whole once its runs are done; folders of seeds no longer in ``seeds`` go.

One stage serves every seed, and a new seed costs only its own runs: the two folders are
persistent DVC outputs, and a run whose receipt still stands (the same code, libraries, config
and inputs, its files unchanged) is kept instead of trained again. Wall times go to the log only
(a clock in an output would change ``dvc.lock`` on every run).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
import time
from pathlib import Path

from tqdm.auto import tqdm

from pcrl import cli, rewards
from pcrl.atomic import atomic_dir, write_json, write_tsv
from pcrl.backends import run_all
from pcrl.config import EnvConfig, Params
from pcrl.cpc import load_cpc
from pcrl.envs import walker_for
from pcrl.errors import DataError
from pcrl.ppo import Clusters, RunResult, RunSpec
from pcrl.receipts import RECEIPT, Entry, code_digest, digest, read_receipt, run_key, still_stands


def train(args: argparse.Namespace, params: Params) -> None:
    cfg = params.active
    rewards.check_schemes(params.env, cfg)
    clusters = read_clusters(args.clusters) if {"cluster", "cluster_bonus"} & set(cfg.ppo.schemes) else None
    cpc = Path(args.cpc) if rewards.NEEDS_CPC & set(cfg.ppo.schemes) else None
    if cpc is not None:
        load_cpc(cpc)  # a missing or damaged encoder fails here, before any training
    walker = Path(args.walker) if walker_for(cfg, args.walker) is not None else None  # fails early too
    start = time.perf_counter()
    models, metrics = Path(args.models), Path(args.metrics)
    code = code_digest()
    specs, keys, kept = [], {}, {}
    for seed in params.seeds:
        receipt = read_receipt(models / f"seed{seed}")
        for scheme in cfg.ppo.schemes:
            spec = RunSpec(cfg, cfg.ppo, scheme, seed, clusters, cpc, walker, progress=not args.no_progress)
            keys[scheme, seed] = key = run_key(params.env, spec, code)
            if still_stands(receipt.get(scheme), key, seed_folders(models, metrics, seed)):
                kept[scheme, seed] = receipt[scheme]
            else:
                specs.append(dataclasses.replace(spec, progress_position=len(specs) % cfg.ppo.workers))
    print(f"train_ppo: {len(specs)} runs to train on the {cfg.ppo.backend} backend, {len(kept)} kept")
    done: dict[tuple[str, int], RunResult | Entry] = dict(kept)
    for seed in params.seeds:  # seeds with nothing to train are rewritten as they stand
        write_seed_if_complete(seed, done, keys, cfg, params, models, metrics)
    bar = tqdm(total=len(specs), desc="runs", unit="run", disable=args.no_progress or cfg.ppo.backend == "local")
    trained = []
    for result in run_all(specs, cfg.ppo.backend, cfg.ppo.workers, cfg.ppo.ray_cpus):
        done[result.scheme, result.seed] = result
        trained.append(result)
        bar.update()
        write_seed_if_complete(result.seed, done, keys, cfg, params, models, metrics)
    bar.close()
    for root in (models, metrics):  # seeds no longer asked for
        for old in root.glob("seed*"):
            if old.is_dir() and old.name not in {f"seed{s}" for s in params.seeds}:
                shutil.rmtree(old)
    runs = ", ".join(f"{r.scheme}@{r.seed} {r.seconds:.1f}" for r in trained) or "none"
    print(f"train_ppo: {time.perf_counter() - start:.1f} s (seconds per run trained: {runs})")


def seed_folders(models: Path, metrics: Path, seed: int) -> dict[str, Path]:
    return {"models": models / f"seed{seed}", "metrics": metrics / f"seed{seed}"}


def write_seed_if_complete(
    seed: int,
    done: dict[tuple[str, int], RunResult | Entry],
    keys: dict[tuple[str, int], str],
    cfg: EnvConfig,
    params: Params,
    models: Path,
    metrics: Path,
) -> None:
    """Once every scheme of ``seed`` is trained or kept, writes the seed's two folders whole (the
    metrics first, then the policies with the receipt: a kill between the two leaves a receipt that
    no longer matches, and the runs are trained again)."""
    runs = {scheme: done.get((scheme, seed)) for scheme in cfg.ppo.schemes}
    if any(run is None for run in runs.values()):
        return  # runs still training
    old = seed_folders(models, metrics, seed)
    if all(isinstance(run, Entry) for run in runs.values()) and stands_as_is(old, runs):
        return
    entries = {}
    with atomic_dir(old["models"]) as model_dir, atomic_dir(old["metrics"]) as metric_dir:
        for scheme, run in runs.items():
            if isinstance(run, Entry):
                for name in run.files:
                    folder, _, file = name.partition("/")
                    target = model_dir if folder == "models" else metric_dir
                    shutil.copyfile(old[folder] / file, target / file)
                entries[scheme] = run.as_json()
            else:
                written = write_run(metric_dir, params.env, cfg, run)
                for name, data in run.policies.items():
                    (model_dir / f"{name}.zip").write_bytes(data)
                files = {f"metrics/{f}": digest((metric_dir / f).read_bytes()) for f in written}
                files |= {f"models/{name}.zip": digest(data) for name, data in run.policies.items()}
                entries[scheme] = {"key": keys[scheme, seed], "files": dict(sorted(files.items()))}
        write_json(model_dir / RECEIPT, entries)


def stands_as_is(folders: dict[str, Path], runs: dict[str, RunResult | Entry]) -> bool:
    """Whether a seed whose runs are all kept is on disk as writing it would leave it: its receipt
    lists exactly these runs, and the folders hold their files and nothing else."""
    if read_receipt(folders["models"]) != runs:
        return False
    listed = {name for entry in runs.values() for name in entry.files} | {f"models/{RECEIPT}"}
    present = {f"{name}/{f.name}" for name, folder in folders.items() if folder.is_dir() for f in folder.iterdir()}
    return present == listed


def write_run(metrics: Path, env: str, cfg: EnvConfig, r: RunResult) -> list[str]:
    """A run's curve, diagnostics and final record into the seed's metrics folder; the file names."""
    names = [f"{r.scheme}_curve.tsv", f"{r.scheme}_diagnostics.tsv", f"{r.scheme}.json"]
    write_tsv(metrics / names[0], r.curve)
    write_tsv(metrics / names[1], r.diagnostics)
    record = {
        "env": env,
        "scheme": r.scheme,
        "seed": r.seed,
        "final": r.final,
        "learner_steps": r.learner_steps,
        "config": {"task": cfg.task.model_dump(), "ppo": cfg.ppo.recorded()},  # what it read
    }
    write_json(metrics / names[2], record)
    return names


def read_clusters(path: str) -> Clusters:
    try:
        return Clusters.from_json(json.loads(Path(path).read_text()))
    except FileNotFoundError:
        raise DataError(f"{path}: file not found (run the cluster stage)") from None
    except (ValueError, KeyError, TypeError) as err:
        raise DataError(f"{path}: not a cluster table ({err})") from None


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--clusters", required=True, help="cell -> cluster table from the cluster stage")
    p.add_argument("--cpc", required=True, help="CPC weights from train_cpc (the embedding scheme)")
    p.add_argument("--walker", default=None, help="the train_walker stage's output folder (AntMaze only)")
    p.add_argument("--models", required=True, help="output folder: the trained policies, a folder per seed")
    p.add_argument("--metrics", required=True, help="output folder: curves and final metrics, a folder per seed")
    cli.run(train, p.parse_args())


if __name__ == "__main__":
    main()
