"""Which PPO runs of train_ppo's last outputs still stand, so that one stage can serve every seed.

DVC reruns a stage whole. train_ppo trains every (scheme, seed) run of an env in one stage, so
that a cluster can take them all at once, and a new seed must not train the others again. So
beside each seed's policies, ``runs.json`` records for every scheme the run's **key**, a digest
of what the run executes, and the digest of every file it wrote:

- the code: the project modules the run executes, found from its imports
  (:func:`run_modules`, :mod:`pcrl.codebase`): the PPO runner, its scheme's module and its kind's
  module with all they import, not the other schemes or kinds, the stages or the reporting code;
- the versions of the libraries that compute (:data:`LIBRARIES`);
- the run: kind, scheme, seed, the task and PPO settings it reads (not the env's name, the list of
  schemes beside it, or where it executes);
- the input files it reads: the CPC checkpoint (schemes that read it), the cluster table (schemes
  that read it), the walker (kinds that step with one), the collected walks (potentials on a
  control env).

A run is kept when its key is the one the stage computes now and each of its files is still the
one it wrote. Anything else (a code change, new params, a damaged, missing or edited file) trains
it again. So a kept run has the bytes a new one would have. Two envs whose runs have the same key
run the same thing: the sweep (:mod:`pcrl.rl.sweep`) copies one's files instead of training again.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

from pcrl.codebase import PACKAGES, ROOT, digest, files_digest, transitive_files
from pcrl.envs import KINDS
from pcrl.rl.ppo import Clusters, RunSpec
from pcrl.rl.rewards import NEEDS_ONLINE, SCHEMES

RECEIPT = "runs.json"
"""In each ``models/<env>/ppo/seed<N>/`` folder."""
LIBRARIES = ("numpy", "scipy", "torch", "stable-baselines3", "gymnasium", "mujoco")
RUNNER = ("pcrl.rl.ppo", "pcrl.rl.sweep")
"""What every run executes besides its scheme and kind: the run itself and the code that writes it."""


def tree_digest(path: Path) -> str:
    """A file's digest, or a folder's over its files' relative paths and contents."""
    if path.is_file():
        return digest(path.read_bytes())
    files = sorted(f for f in path.rglob("*") if f.is_file())
    return digest(json.dumps([[str(f.relative_to(path)), digest(f.read_bytes())] for f in files]).encode())


def run_modules(spec: RunSpec) -> tuple[str, ...]:
    """The modules run ``spec`` starts from: :data:`RUNNER`, its scheme's and its kind's."""
    own = (SCHEMES[spec.scheme].build.__module__, type(KINDS[spec.env.kind]).__module__)
    return (*RUNNER, *(m for m in own if m.split(".")[0] in PACKAGES))  # a study's scheme: its own file


@functools.lru_cache(maxsize=64)
def code_digest(modules: tuple[str, ...], root: Path = ROOT) -> str:
    """Over the files ``modules`` execute (:func:`pcrl.codebase.transitive_files`, without the
    modules a registry discovers but the run does not use)."""
    return files_digest(transitive_files(modules, root, discover=False), root)


def libraries() -> dict[str, str]:
    return {name: metadata.version(name) for name in LIBRARIES}


def clusters_digest(clusters: Clusters) -> str:
    cells = sorted([r, c, k] for (r, c), k in clusters.cell_cluster.items())
    return digest(json.dumps({"goal_cluster": clusters.goal_cluster, "cells": cells}).encode())


def run_key(spec: RunSpec) -> str:
    """The digest of what run ``spec`` executes (module doc)."""
    inputs = {
        "cpc": tree_digest(spec.cpc) if spec.cpc is not None else None,
        "walker": tree_digest(spec.walker) if spec.walker is not None else None,
        "clusters": clusters_digest(spec.clusters) if spec.clusters is not None else None,
        "walks": tree_digest(spec.walks) if spec.walks is not None else None,
    }
    run = {
        "code": code_digest(run_modules(spec)),
        "libraries": libraries(),
        "kind": spec.env.kind,
        "scheme": spec.scheme,
        "seed": spec.seed,
        "task": spec.env.task.model_dump(),
        "ppo": {k: v for k, v in spec.ppo.recorded().items() if k != "schemes"},
        "inputs": inputs,
    }
    if spec.scheme in NEEDS_ONLINE:  # it learns CPC itself, from the env's cpc and online blocks
        run["online"] = {"cpc": spec.env.cpc.model_dump(), "online": spec.env.online.model_dump()}
    return digest(json.dumps(run, sort_keys=True, default=str).encode())


@dataclass(frozen=True)
class Entry:
    """One run in a receipt: its key and the digest of each file it wrote, by ``models/<name>``
    or ``metrics/<name>`` (the seed's two folders)."""

    key: str
    files: dict[str, str]

    def as_json(self) -> dict[str, Any]:
        return {"key": self.key, "files": self.files}


def read_receipt(models: Path) -> dict[str, Entry]:
    """The runs ``models/…/seed<N>/runs.json`` lists, by scheme; none if it is missing or unreadable
    (the runs are then trained again, which is always safe)."""
    try:
        data = json.loads((models / RECEIPT).read_text())
        return {s: Entry(str(e["key"]), {str(k): str(v) for k, v in e["files"].items()}) for s, e in data.items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError, RecursionError):  # Recursion: nested too deep
        return {}


def still_stands(entry: Entry | None, key: str, folders: dict[str, Path]) -> bool:
    """Whether the run ``entry`` records has key ``key`` and all its files as it wrote them
    (``folders``: ``{"models": …, "metrics": …}``, the seed's two folders; a name of any other
    file, e.g. ``models/../x``, does not stand)."""
    if entry is None or entry.key != key or not entry.files:
        return False
    for name, expected in entry.files.items():
        folder, _, file = name.partition("/")
        if folder not in folders or file in ("", ".", "..") or Path(file).name != file:
            return False
        path = folders[folder] / file
        try:
            if not path.is_file() or digest(path.read_bytes()) != expected:
                return False
        except OSError:  # e.g. a name too long for the file system
            return False
    return True
