"""Which PPO runs of train_ppo's last outputs still stand, so that one stage can serve every seed.

DVC reruns a stage whole. train_ppo trains every (scheme, seed) run of an env in one stage, so
that a cluster can take them all at once, and a new seed must not train the others again. So
beside each seed's policies, ``runs.json`` records for every scheme the run's **key**, a digest
of everything the run's bytes depend on, and the digest of every file it wrote:

- the code: every module of ``pcrl`` and ``stages`` (all of them, not only those the stage
  imports: a lazy import cannot slip past);
- the versions of the libraries that compute (:data:`LIBRARIES`);
- the run: env, kind, scheme, seed, the task and PPO settings as its record states them;
- the input files it reads: the CPC checkpoint, the cluster table, the walker.

A run is kept when its key is the one the stage computes now and each of its files is still the
one it wrote. Anything else (a code change, new params, a damaged, missing or edited file) trains
it again. So a kept run has the bytes a new one would have.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

from pcrl.ppo import Clusters, RunSpec

RECEIPT = "runs.json"
"""In each ``models/<env>/ppo/seed<N>/`` folder."""
LIBRARIES = ("numpy", "scipy", "torch", "stable-baselines3", "gymnasium", "mujoco")
PROJECT = Path(__file__).resolve().parents[1]
CODE = ("pcrl", "stages")
"""The packages whose every module counts as the runs' code."""


def digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def tree_digest(path: Path) -> str:
    """A file's digest, or a folder's over its files' relative paths and contents."""
    if path.is_file():
        return digest(path.read_bytes())
    files = sorted(f for f in path.rglob("*") if f.is_file())
    return digest(json.dumps([[str(f.relative_to(path)), digest(f.read_bytes())] for f in files]).encode())


def code_digest(root: Path = PROJECT) -> str:
    """Over every ``.py`` file of :data:`CODE` under ``root``."""
    files = sorted(f for package in CODE for f in (root / package).rglob("*.py"))
    return digest(json.dumps([[str(f.relative_to(root)), digest(f.read_bytes())] for f in files]).encode())


def libraries() -> dict[str, str]:
    return {name: metadata.version(name) for name in LIBRARIES}


def clusters_digest(clusters: Clusters) -> str:
    cells = sorted([r, c, k] for (r, c), k in clusters.cell_cluster.items())
    return digest(json.dumps({"goal_cluster": clusters.goal_cluster, "cells": cells}).encode())


def run_key(env: str, spec: RunSpec, code: str) -> str:
    """The digest of everything run ``spec``'s outputs depend on (``code``: :func:`code_digest`)."""
    inputs = {
        "cpc": tree_digest(spec.cpc) if spec.cpc is not None else None,
        "walker": tree_digest(spec.walker) if spec.walker is not None else None,
        "clusters": clusters_digest(spec.clusters) if spec.clusters is not None else None,
    }
    run = {
        "code": code,
        "libraries": libraries(),
        "env": env,
        "kind": spec.env.kind,
        "scheme": spec.scheme,
        "seed": spec.seed,
        "task": spec.env.task.model_dump(),
        "ppo": spec.ppo.recorded(),
        "inputs": inputs,
    }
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
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return {}


def still_stands(entry: Entry | None, key: str, folders: dict[str, Path]) -> bool:
    """Whether the run ``entry`` records has key ``key`` and all its files as it wrote them
    (``folders``: ``{"models": …, "metrics": …}``, the seed's two folders)."""
    if entry is None or entry.key != key or not entry.files:
        return False
    for name, expected in entry.files.items():
        folder, _, file = name.partition("/")
        path = folders.get(folder, Path("/nonexistent")) / file
        if not path.is_file() or digest(path.read_bytes()) != expected:
            return False
    return True
