"""The committed metrics as the tables and verdicts read them: JSON files, the per-scheme results of
an env's ``summary.json``, each seed's curve and score, and the statistics settings they share."""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from pcrl.analysis.summary import area_under_curve
from pcrl.codebase import ROOT
from pcrl.config import StatisticsConfig
from pcrl.errors import DataError, first_line

Json = dict[str, Any]
Stat = dict[str, float]
"""An estimate with its interval: ``{"estimate", "low", "high"}``."""

KEYS = {"success_rate": "final success", "success_auc": "success AUC"}
"""The two scores of a run, by their summary.json key."""

REPORT_STATISTICS = StatisticsConfig.model_validate(yaml.safe_load((ROOT / "params.yaml").read_text())["statistics"])
"""The intervals of the tables computed here: ``params.yaml``'s ``statistics``, as the aggregate stage's."""


def read_json(path: Path) -> Json:
    """The contents of the JSON file ``path``.

    Raises:
        FileNotFoundError: there is none (the report prints "_Not run_" for its section).
        DataError: it is no JSON (truncated, or nested too deep), naming it.
    """
    try:
        return json.loads(path.read_text())
    except (ValueError, RecursionError) as err:
        raise DataError(f"{path}: not valid JSON ({first_line(err)})") from None


def read_schemes(folder: Path, env: str) -> Json:
    """The per-scheme results of ``env``'s ``summary.json`` under the metrics ``folder``."""
    return read_json(folder / env / "summary.json")["schemes"]


def present(folder: Path, envs: Iterable[str]) -> list[tuple[str, Json]]:
    """``(env, schemes)`` of every env in ``envs`` that has a ``summary.json``."""
    return [(env, read_schemes(folder, env)) for env in envs if (folder / env / "summary.json").exists()]


def _seeds(scheme: Json) -> list[str]:
    """A scheme's seeds as summary.json's keys, in seed order."""
    return sorted(scheme["curves"]["success_rate"], key=int)


def seed_curves(scheme: Json) -> np.ndarray:
    """``(seeds, evaluations)`` success rates of a scheme's runs."""
    return np.array([scheme["curves"]["success_rate"][seed] for seed in _seeds(scheme)])


def seed_scores(scheme: Json, key: str) -> list[float]:
    """Each seed's final success (``key`` ``success_rate``) or success AUC (``success_auc``).

    Args:
        scheme: one scheme of a summary.json.
        key: a key of :data:`KEYS`.

    Returns:
        One score per seed, in seed order; AUC as the aggregate stage computes it.
    """
    if key == "success_rate":
        return [scheme["per_seed_success"][seed] for seed in _seeds(scheme)]
    steps = np.asarray(scheme["curves"]["timesteps"], dtype=float)
    return [area_under_curve({"timesteps": steps, "success_rate": curve}) for curve in seed_curves(scheme)]
