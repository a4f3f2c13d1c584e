"""Every (scheme, seed) PPO run of an env: plan which still stand, train the others on a backend,
write each seed's folders whole.

For each run the sweep computes its key (:func:`pcrl.rl.receipts.run_key`) and then, in order:

1. **kept**: the seed's own receipt lists the key and the run's files are as written;
2. **copied**: another env's receipt (``<models>/../<other env>/<ppo>/seed<N>``) lists the same key
   and its files are intact, so it ran exactly this run (e.g. ``reacher_features``' ``sparse``
   runs are ``reacher``'s): its curve, diagnostics and policies are copied byte for byte and its
   record rewritten for this env;
3. **trained** on ``ppo.backend`` (:mod:`pcrl.rl.backends`).

A seed's two folders (``<models>/seed<N>/``: policies and ``runs.json``; ``<metrics>/seed<N>/``:
``<scheme>.json``, ``<scheme>_curve.tsv``, ``<scheme>_diagnostics.tsv``) are written atomically
once all its runs are done, the metrics first: a kill between the two leaves a receipt that no
longer matches, and the runs are trained again. Seed folders no longer in ``seeds`` are removed
(and the log says so).
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm.auto import tqdm

from pcrl.atomic import atomic_dir, write_json, write_tsv
from pcrl.envs import EnvConfig
from pcrl.rl import rewards
from pcrl.rl.backends import run_all
from pcrl.rl.ppo import Clusters, RunResult, RunSpec
from pcrl.rl.receipts import RECEIPT, Entry, digest, read_receipt, run_key, still_stands


@dataclass(frozen=True)
class Inputs:
    """The input files of the env's runs; each run gets only those its scheme and kind read."""

    clusters: Clusters | None
    cpc: Path | None
    walker: Path | None
    walks: Path | None = None


@dataclass(frozen=True)
class Copied:
    """A run another env already ran with the same key: its entry and its two seed folders."""

    entry: Entry
    folders: dict[str, Path]


Done = RunResult | Entry | Copied


@dataclass
class Plan:
    """What the sweep found for every run: its key, and whether it is kept, copied or to train."""

    keys: dict[tuple[str, int], str] = field(default_factory=dict)
    done: dict[tuple[str, int], Done] = field(default_factory=dict)
    to_train: list[RunSpec] = field(default_factory=list)

    def count(self, kind: type) -> int:
        return sum(isinstance(run, kind) for run in self.done.values())


def seed_folders(models: Path, metrics: Path, seed: int) -> dict[str, Path]:
    return {"models": models / f"seed{seed}", "metrics": metrics / f"seed{seed}"}


def run_spec(cfg: EnvConfig, scheme: str, seed: int, inputs: Inputs, progress: bool) -> RunSpec:
    """The spec of one run, with only the inputs it reads (so that its key names only those)."""
    return RunSpec(
        cfg,
        cfg.ppo,
        scheme,
        seed,
        clusters=inputs.clusters if scheme in rewards.NEEDS_CLUSTERS else None,
        cpc=inputs.cpc if scheme in rewards.NEEDS_CPC else None,
        walker=inputs.walker,
        walks=inputs.walks if rewards.reads_walks(scheme, cfg.kind) else None,
        progress=progress,
    )


def other_envs(models: Path, metrics: Path) -> Iterator[tuple[Path, Path]]:
    """The ``(models, metrics)`` PPO folders of the other envs beside ``models`` (``models/<env>/ppo``)."""
    root, name = models.parent.parent, models.name
    for folder in sorted(root.glob(f"*/{name}")):
        if folder.resolve() != models.resolve() and folder.is_dir():
            yield folder, metrics.parent.parent / folder.parent.name / metrics.name


def find_copy(key: str, seed: int, models: Path, metrics: Path) -> Copied | None:
    """A run with ``key`` that another env wrote for ``seed`` and whose files are intact, if any."""
    for other_models, other_metrics in other_envs(models, metrics):
        folders = seed_folders(other_models, other_metrics, seed)
        for entry in read_receipt(folders["models"]).values():
            if still_stands(entry, key, folders):
                return Copied(entry, folders)
    return None


def plan(cfg: EnvConfig, seeds: Iterable[int], inputs: Inputs, models: Path, metrics: Path, progress: bool) -> Plan:
    """Each run's key and what to do with it (module doc)."""
    out = Plan()
    for seed in seeds:
        own = seed_folders(models, metrics, seed)
        receipt = read_receipt(own["models"])
        for scheme in cfg.ppo.schemes:
            spec = run_spec(cfg, scheme, seed, inputs, progress)
            out.keys[scheme, seed] = key = run_key(spec)
            if still_stands(receipt.get(scheme), key, own):
                out.done[scheme, seed] = receipt[scheme]
            elif (copy := find_copy(key, seed, models, metrics)) is not None:
                out.done[scheme, seed] = copy
            else:
                position = len(out.to_train) % cfg.ppo.workers
                out.to_train.append(dataclasses.replace(spec, progress_position=position))
    return out


def sweep(
    env: str, cfg: EnvConfig, seeds: list[int], inputs: Inputs, models: Path, metrics: Path, progress: bool = True
) -> list[RunResult]:
    """Plans, trains and writes every run of ``env`` (module doc); the runs it trained."""
    start = time.perf_counter()
    todo = plan(cfg, seeds, inputs, models, metrics, progress)
    print(
        f"train_ppo: {len(todo.to_train)} runs to train on the {cfg.ppo.backend} backend, "
        f"{todo.count(Entry)} kept, {todo.count(Copied)} copied from another env with the same run key"
    )
    for seed in seeds:  # seeds with nothing to train are written as they stand
        write_seed_if_complete(env, cfg, seed, todo, models, metrics)
    bar = tqdm(total=len(todo.to_train), desc="runs", unit="run", disable=not progress or cfg.ppo.backend == "local")
    trained = []
    for result in run_all(todo.to_train, cfg.ppo.backend, cfg.ppo.workers, cfg.ppo.ray_cpus):
        todo.done[result.scheme, result.seed] = result
        trained.append(result)
        bar.update()
        write_seed_if_complete(env, cfg, result.seed, todo, models, metrics)
    bar.close()
    remove_other_seeds(seeds, models, metrics)
    runs = ", ".join(f"{r.scheme}@{r.seed} {r.seconds:.1f}" for r in trained) or "none"
    print(f"train_ppo: {time.perf_counter() - start:.1f} s (seconds per run trained: {runs})")
    return trained


def remove_other_seeds(seeds: list[int], models: Path, metrics: Path) -> None:
    wanted = {f"seed{s}" for s in seeds}
    for root in (models, metrics):
        for old in sorted(root.glob("seed*")):
            if old.is_dir() and old.name not in wanted:
                print(f"train_ppo: removing {old} (seed {old.name.removeprefix('seed')} is no longer in seeds)")
                shutil.rmtree(old)


def write_seed_if_complete(env: str, cfg: EnvConfig, seed: int, todo: Plan, models: Path, metrics: Path) -> None:
    """Once every scheme of ``seed`` is done, writes the seed's two folders whole (module doc)."""
    runs = {scheme: todo.done.get((scheme, seed)) for scheme in cfg.ppo.schemes}
    if any(run is None for run in runs.values()):
        return  # runs still training
    own = seed_folders(models, metrics, seed)
    if all(isinstance(run, Entry) for run in runs.values()) and stands_as_is(own, runs):
        return
    entries = {}
    with atomic_dir(own["models"]) as model_dir, atomic_dir(own["metrics"]) as metric_dir:
        target = {"models": model_dir, "metrics": metric_dir}
        for scheme, run in runs.items():
            if isinstance(run, Entry):
                copy_files(run, own, target)
                entries[scheme] = run.as_json()
                continue
            if isinstance(run, Copied):
                copy_files(run.entry, run.folders, target, skip=f"metrics/{scheme}.json")
                source = json.loads((run.folders["metrics"] / f"{scheme}.json").read_text())
                written = write_record(metric_dir, env, cfg, scheme, seed, source["final"], source["learner_steps"])
                inside = [name.partition("/") for name in run.entry.files]
                written += [file for folder, _, file in inside if folder == "metrics"]
                policies = {file.removesuffix(".zip"): (model_dir / file).read_bytes()
                            for folder, _, file in inside if folder == "models"}  # fmt: skip
            else:
                written = write_run(metric_dir, env, cfg, run)
                policies = run.policies
                for name, data in policies.items():
                    (model_dir / f"{name}.zip").write_bytes(data)
            files = {f"metrics/{f}": digest((metric_dir / f).read_bytes()) for f in set(written)}
            files |= {f"models/{name}.zip": digest(data) for name, data in policies.items()}
            entries[scheme] = {"key": todo.keys[scheme, seed], "files": dict(sorted(files.items()))}
        write_json(model_dir / RECEIPT, entries)


def copy_files(entry: Entry, source: dict[str, Path], target: dict[str, Path], skip: str = "") -> None:
    """Copies the files ``entry`` lists from the ``source`` folders into the ``target`` ones."""
    for name in entry.files:
        if name != skip:
            folder, _, file = name.partition("/")
            shutil.copyfile(source[folder] / file, target[folder] / file)


def stands_as_is(folders: dict[str, Path], runs: dict[str, Any]) -> bool:
    """Whether a seed whose runs are all kept is on disk as writing it would leave it: its receipt
    lists exactly these runs, and the folders hold their files and nothing else."""
    if read_receipt(folders["models"]) != runs:
        return False
    listed = {name for entry in runs.values() for name in entry.files} | {f"models/{RECEIPT}"}
    present = {f"{name}/{f.name}" for name, folder in folders.items() if folder.is_dir() for f in folder.iterdir()}
    return present == listed


def write_run(metrics: Path, env: str, cfg: EnvConfig, r: RunResult) -> list[str]:
    """A run's curve, diagnostics and final record into the seed's metrics folder; the file names."""
    names = [f"{r.scheme}_curve.tsv", f"{r.scheme}_diagnostics.tsv"]
    write_tsv(metrics / names[0], r.curve)
    write_tsv(metrics / names[1], r.diagnostics)
    return [*names, *write_record(metrics, env, cfg, r.scheme, r.seed, r.final, r.learner_steps)]


def write_record(
    metrics: Path,
    env: str,
    cfg: EnvConfig,
    scheme: str,
    seed: int,
    final: dict[str, Any],
    learner_steps: dict[str, int],
) -> list[str]:
    """``<scheme>.json``: the final evaluation on the sparse task and the settings the run read."""
    record = {
        "env": env,
        "scheme": scheme,
        "seed": seed,
        "final": final,
        "learner_steps": learner_steps,
        "config": {"task": cfg.task.model_dump(), "ppo": cfg.ppo.recorded()},  # what it read
    }
    write_json(metrics / f"{scheme}.json", record)
    return [f"{scheme}.json"]
