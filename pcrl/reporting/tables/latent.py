"""The latent-geometry tables: the distance check over seeds and embedding presets
(``studies/latent_seeds.py``), on the GridWorld mazes and AntMaze."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from pcrl.reporting.formatting import signed, spread, table
from pcrl.reporting.paper import PAPER_SUCCESS
from pcrl.reporting.summaries import Json, read_json

LATENT_HEADER = (
    "maze",
    "embedding",
    "Spearman latent (min / median / max)",
    "Euclidean",
    "far third latent",
    "far third Euclidean",
    "worst seed: latent − Euclidean (all / far)",
    "order latent",
    "goal cluster regions (max)",
)


def _latent_row(env: str, preset: str, runs: Sequence[Json]) -> list[str]:
    """One env and preset of the latent-seeds study: spreads over its seeds, the worst seed's gap."""
    sides = ("latent", "euclidean")
    pick = {key: {side: [r[key][side] for r in runs] for side in sides} for key in ("spearman", "far_spearman")}
    gap = {key: signed(min(np.subtract(pick[key]["latent"], pick[key]["euclidean"]))) for key in pick}
    return [
        env,
        preset,
        *(spread(pick[key][side]) for key in pick for side in sides),
        f"{gap['spearman']} / {gap['far_spearman']}",
        spread([r["order"]["latent"] for r in runs]),
        str(max(r["goal_cluster_regions"] for r in runs)),
    ]


def latent_table(results: Json, envs: Iterable[str]) -> str:
    """The distance check over seeds (``studies/latent_seeds.py``): per env and embedding preset,
    min / median / max over seeds of latent and Euclidean Spearman, all pairs and the far third,
    the worst seed's gap, the order share, and the most pieces the goal's cluster came in.

    Args:
        results: ``{env: {preset: {seed: {"spearman", "far_spearman", "order", "goal_cluster_regions"}}}}``.
        envs: the envs to show, in order (those missing from ``results`` are left out).

    Returns:
        The markdown table, one row per env and preset.
    """
    rows = [
        _latent_row(env, preset, list(seeds.values()))
        for env in envs
        if env in results
        for preset, seeds in results[env].items()
    ]
    return table(LATENT_HEADER, rows)


def latent_mazes(folder: Path) -> str:
    """The GridWorld mazes over five seeds, our embedding (``default``) and the paper's."""
    return latent_table(read_json(folder / "latent_seeds.json"), PAPER_SUCCESS)


def latent_variants(folder: Path) -> str:
    """The variants of the paper's embedding tried first (``latent_variants.json``)."""
    return latent_table(read_json(folder / "latent_variants.json"), PAPER_SUCCESS)


def latent_antmaze(folder: Path) -> str:
    """AntMaze over five seeds of CPC and its head, ours (``default``) and the paper's."""
    return latent_table(read_json(folder / "latent_seeds.json"), ["antmaze"])
