"""The latent-geometry tables: the distance check over seeds and embedding presets
(``studies/latent_seeds.py``), on the GridWorld mazes and AntMaze, and what they say per preset."""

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


def _gaps(runs: Sequence[Json], key: str) -> list[float]:
    """Each seed's latent − Euclidean Spearman, ``key`` all pairs (``spearman``) or the far third."""
    return [r[key]["latent"] - r[key]["euclidean"] for r in runs]


def latent_reading(results: Json, envs: Iterable[str], reference: Json | None = None) -> str:
    """What :func:`latent_table` says, one bullet per preset: on how many seeds of each env the
    latent ranks distances below the straight line (all pairs / far third; by 0.01 or more, the
    tables' precision) and its worst gap, or,
    where it never does, its closest; on how many the goal's cluster came in pieces; and with
    ``reference`` (the study's ``paper`` preset), each env's median Spearman against its median.

    Args:
        results: as :func:`latent_table` reads it.
        envs: the envs to read, in order (those missing from ``results`` are left out).
        reference: ``{env: {seed: run}}`` to compare medians with, or None.

    Returns:
        A markdown list, one bullet per preset.
    """
    envs = [env for env in envs if env in results]
    bullets = []
    for preset in dict.fromkeys(preset for env in envs for preset in results[env]):
        below, closest, pieces, medians = [], [], [], []
        for env in (env for env in envs if preset in results[env]):
            runs = list(results[env][preset].values())
            gaps = {key: _gaps(runs, key) for key in ("spearman", "far_spearman")}
            counts = [sum(round(g, 2) < 0 for g in gaps[key]) for key in gaps]  # below at the tables' precision
            worst = f"{signed(min(gaps['spearman']))} / {signed(min(gaps['far_spearman']))}"
            if any(counts):
                below.append(f"{env} {counts[0]} / {counts[1]} of {len(runs)} (worst {worst})")
            else:
                closest.append(f"{env} {worst}")
            if split := sum(r["goal_cluster_regions"] > 1 for r in runs):
                pieces.append(f"{env} {split} of {len(runs)}")
            if reference is not None and env in reference:
                ours = np.median([r["spearman"]["latent"] for r in runs])
                theirs = np.median([r["spearman"]["latent"] for r in reference[env].values()])
                medians.append(f"{env} {signed(ours - theirs)}")
        said = []
        if below:
            said.append("latent below Euclidean (all pairs / far third) on " + ", ".join(below) + " seeds")
        if closest:
            said.append(("above it" if below else "latent above Euclidean") + " on every seed of "
                        + ", ".join(closest) + " (closest seed, all pairs / far third)")  # fmt: skip
        cluster = f"in pieces on {', '.join(pieces)}" if pieces else "one piece on every seed"
        said.append(f"the goal's cluster {cluster}")
        if medians:
            said.append("median Spearman against the paper's embedding: " + ", ".join(medians))
        bullets.append(f"- `{preset}`: " + "; ".join(said) + ".")
    return "\n".join(bullets)


def latent_mazes(folder: Path) -> str:
    """The GridWorld mazes over five seeds, our embedding (``default``) and the paper's."""
    return latent_table(read_json(folder / "latent_seeds.json"), PAPER_SUCCESS)


def latent_mazes_reading(folder: Path) -> str:
    """:func:`latent_mazes` read per preset (:func:`latent_reading`)."""
    return latent_reading(read_json(folder / "latent_seeds.json"), PAPER_SUCCESS)


def latent_variants(folder: Path) -> str:
    """The variants of the paper's embedding tried first (``latent_variants.json``)."""
    return latent_table(read_json(folder / "latent_variants.json"), PAPER_SUCCESS)


def latent_variants_reading(folder: Path) -> str:
    """:func:`latent_variants` read per preset, each maze's median against the paper's embedding."""
    seeds = read_json(folder / "latent_seeds.json")
    paper = {env: presets["paper"] for env, presets in seeds.items() if "paper" in presets}
    return latent_reading(read_json(folder / "latent_variants.json"), PAPER_SUCCESS, reference=paper)


def latent_antmaze(folder: Path) -> str:
    """AntMaze over five seeds of CPC and its head, ours (``default``) and the paper's."""
    return latent_table(read_json(folder / "latent_seeds.json"), ["antmaze"])
