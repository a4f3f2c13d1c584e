"""Aggregating PPO runs over seeds: final success, area under the success curve, mean curves, and
the env's headline metrics (the few numbers ``dvc exp show`` and ``dvc metrics diff`` display)."""

from __future__ import annotations

import csv
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from pcrl.errors import DataError


def read_curve(path: Path) -> dict[str, np.ndarray]:
    """A learning-curve TSV as columns (empty cells become NaN)."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f, delimiter="\t"))
    except FileNotFoundError:
        raise DataError(f"{path}: file not found") from None
    if not rows:
        raise DataError(f"{path}: empty learning curve")
    try:
        return {k: np.array([float(r[k]) if r[k] else np.nan for r in rows]) for k in rows[0]}
    except (TypeError, ValueError) as err:
        raise DataError(f"{path}: malformed learning curve ({err})") from None


def mean_std(values: list[float]) -> dict[str, float]:
    """Mean and sample standard deviation (ddof=1; 0 for a single seed)."""
    arr = np.asarray(values, dtype=float)
    return {"mean": float(arr.mean()), "std": float(arr.std(ddof=1)) if len(arr) > 1 else 0.0}


def area_under_curve(curve: dict[str, np.ndarray], key: str = "success_rate") -> float:
    """Mean of ``key`` over training: trapezoid area divided by the steps covered (0..1 for rates)."""
    x, y = curve["timesteps"], curve[key]
    return float(np.trapezoid(y, x) / (x[-1] - x[0])) if x[-1] > x[0] else float(y[-1])


def collect_runs(folder: Path) -> dict[str, list[tuple[Path, dict[str, Any], dict[str, np.ndarray]]]]:
    """Every ``seed*/<scheme>.json`` with its curve, grouped by scheme, sorted by seed."""
    runs: dict[str, list] = defaultdict(list)
    for path in sorted(folder.glob("seed*/*.json")):
        try:
            run = json.loads(path.read_text())
            scheme = run["scheme"]
        except (ValueError, KeyError) as err:
            raise DataError(f"{path}: not a run metrics file ({err})") from None
        runs[scheme].append((path, run, read_curve(path.with_name(f"{scheme}_curve.tsv"))))
    if not runs:
        raise DataError(f"{folder}: no PPO runs found (run train_ppo)")
    return {s: sorted(r, key=lambda item: item[1]["seed"]) for s, r in runs.items()}


def summarize(runs: dict[str, list]) -> dict[str, Any]:
    """Per scheme: final success, sparse return, episode length and steps to goal (mean, std over
    seeds; steps to goal over the seeds with a success, None without), AUC, sources."""
    out = {}
    for scheme, items in runs.items():
        finals = [run["final"] for _, run, _ in items]
        out[scheme] = {
            "seeds": [run["seed"] for _, run, _ in items],
            "success_rate": mean_std([f["success_rate"] for f in finals]),
            "success_auc": mean_std([area_under_curve(c) for _, _, c in items]),
            "sparse_return": mean_std([f["sparse_return"] for f in finals]),
            "mean_steps": mean_std([f["mean_steps"] for f in finals]),
            "steps_to_goal": mean_std([f["steps_to_goal"] for f in finals if f["steps_to_goal"] is not None])
            if any(f["steps_to_goal"] is not None for f in finals)
            else None,
            "per_seed_success": {str(run["seed"]): run["final"]["success_rate"] for _, run, _ in items},
            "runs": [str(p) for p, _, _ in items],
        }
    return out


def read_json(path: Path) -> dict[str, Any]:
    """A stage's metrics JSON; a missing or damaged one is a :class:`DataError` naming it."""
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise DataError(f"{path}: file not found") from None
    except (ValueError, UnicodeDecodeError) as err:
        raise DataError(f"{path}: not valid JSON ({err})") from None
    if not isinstance(data, dict):
        raise DataError(f"{path}: expected a JSON object")
    return data


def headline(
    summary: dict[str, Any],
    cpc: dict[str, Any],
    distance: dict[str, Any],
    walker: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The numbers a reader compares across schemes and experiments, and nothing else: per scheme
    final success and success AUC (mean and std over seeds), latent vs Euclidean Spearman of the
    distance check and their order accuracy, CPC's mean top-1 accuracy, and the walker's speed,
    heading error and falls for an env that has one. Rounded to 4 decimals so that tables stay
    narrow. No wall times: a clock in an output would make every re-run a change."""
    out: dict[str, Any] = {}
    for name, key in (("success", "success_rate"), ("auc", "success_auc")):
        out[name] = {scheme: _round(s[key]["mean"]) for scheme, s in summary.items()}
        out[f"{name}_std"] = {scheme: _round(s[key]["std"]) for scheme, s in summary.items()}
    out["spearman"] = {
        "latent": _round(distance["latent"]["spearman"]),
        "euclidean": _round(distance["euclidean"]["spearman"]),
    }
    out["order"] = {  # pairs ordered right among those a quarter of the diameter apart
        name: _round(distance["order"][name]["fraction_right"]) for name in ("latent", "euclidean")
    }
    out["cpc_accuracy"] = _round(cpc["accuracy_mean"])
    if walker is not None:
        out["walker"] = {key: _round(walker[key]) for key in ("speed", "heading_error_deg", "falls_per_1000")}
    return out


def _round(value: float) -> float:
    return round(float(value), 4)


def mean_curve(items: list, key: str = "success_rate") -> dict[str, np.ndarray]:
    """Mean and std of ``key`` over seeds at each evaluation (curves cut to the shortest)."""
    n = min(len(c["timesteps"]) for _, _, c in items)
    values = np.stack([c[key][:n] for _, _, c in items])
    steps = np.stack([c["timesteps"][:n] for _, _, c in items]).mean(axis=0)
    std = values.std(axis=0, ddof=1) if len(values) > 1 else np.zeros(n)
    return {"timesteps": steps, "mean": values.mean(axis=0), "std": std}


def markdown_table(env: str, summary: dict[str, Any]) -> str:
    lines = [
        f"| {env} | final success (mean ± std) | success AUC | mean steps | seeds |",
        "|---|---|---|---|---|",
    ]
    for scheme, s in summary.items():
        sr, auc, steps = s["success_rate"], s["success_auc"], s["mean_steps"]
        lines.append(
            f"| {scheme} | {sr['mean']:.1%} ± {sr['std']:.1%} | {auc['mean']:.2f} ± {auc['std']:.2f} "
            f"| {steps['mean']:.1f} ± {steps['std']:.1f} | {len(s['seeds'])} |"
        )
    return "\n".join(lines) + "\n"
