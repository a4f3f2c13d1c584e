"""Aggregating PPO runs over seeds: final success, area under the success curve, mean curves, each
with bootstrap confidence intervals (``pcrl.analysis.statistics``), and the env's headline metrics (the few
numbers ``dvc exp show`` and ``dvc metrics diff`` display)."""

from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from pcrl.analysis.statistics import improvement, interval, mean, score_intervals
from pcrl.config import StatisticsConfig
from pcrl.errors import DataError, first_line

CURVE_COLUMNS = ("timesteps", "success_rate")
RATES = ("success_rate", "success_near", "success_middle", "success_far")
"""The shares of evaluation episodes in a run's record and curve: each from 0 to 1 (a band's may be
null or empty: no evaluation episode started in it)."""
"""The columns of every learning curve (train_ppo's of a seed, the aggregate's mean)."""


def read_curve(path: Path) -> dict[str, np.ndarray]:
    """A learning-curve TSV as columns (empty cells become NaN).

    Raises:
        DataError: the file is missing, or not a whole table of numbers with :data:`CURVE_COLUMNS`.
    """
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f, delimiter="\t")
            rows, header = list(reader), reader.fieldnames or []
    except FileNotFoundError:
        raise DataError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise DataError(f"{path}: not a learning curve ({first_line(err)})") from None
    if not rows:
        raise DataError(f"{path}: empty learning curve")
    if missing := [c for c in CURVE_COLUMNS if c not in header]:
        raise DataError(f"{path}: not a learning curve (no {missing[0]} column)")
    if len(set(header)) != len(header) or any(None in r or None in r.values() for r in rows):
        raise DataError(f"{path}: malformed learning curve (a column named twice, or a row of more or fewer cells)")
    try:
        curve = {k: np.array([float(r[k]) if r[k] else np.nan for r in rows]) for k in rows[0]}
    except ValueError as err:
        raise DataError(f"{path}: malformed learning curve ({first_line(err)})") from None
    if not np.isfinite(curve["timesteps"]).all():
        raise DataError(f"{path}: malformed learning curve (a timesteps cell is empty or not finite)")
    for rate in (r for r in RATES if r in curve):  # a band's NaN: no evaluation episode started in it
        values = curve[rate] if rate != "success_rate" else np.nan_to_num(curve[rate], nan=-1.0)
        if ((values < 0) | (values > 1)).any():
            raise DataError(f"{path}: malformed learning curve (a {rate} cell is empty or not a share from 0 to 1)")
    return curve


def mean_std(values: list[float]) -> dict[str, float]:
    """Mean and sample standard deviation (ddof=1; 0 for a single seed)."""
    arr = np.asarray(values, dtype=float)
    return {"mean": float(arr.mean()), "std": float(arr.std(ddof=1)) if len(arr) > 1 else 0.0}


def area_under_curve(curve: dict[str, np.ndarray], key: str = "success_rate") -> float:
    """Mean of ``key`` over training: trapezoid area divided by the steps covered (0..1 for rates)."""
    x, y = curve["timesteps"], curve[key]
    return float(np.trapezoid(y, x) / (x[-1] - x[0])) if x[-1] > x[0] else float(y[-1])


FINAL = ("success_rate", "sparse_return", "mean_steps")
"""The numbers of a run's final evaluation that :func:`summarize` reads, besides ``steps_to_goal``
(a number, or None without a success)."""


def _is_number(value: Any, whole: bool = False) -> bool:
    return isinstance(value, int if whole else (int, float)) and not isinstance(value, bool)


def run_problem(run: Any, scheme: str) -> str | None:
    """What keeps ``run`` (the record ``<scheme>.json``) from being summarised; None if nothing."""
    if not isinstance(run, dict) or run.get("scheme") != scheme:
        return f"no scheme {scheme!r}"
    if not _is_number(run.get("seed"), whole=True):
        return "no whole-number seed"
    final = run.get("final")
    if not isinstance(final, dict) or not all(_is_number(final.get(k)) for k in FINAL):
        return f"no final {', '.join(FINAL)} numbers"
    if not all(math.isfinite(final[k]) for k in FINAL):
        return f"a final {', '.join(FINAL)} number that is not finite"
    for rate in RATES:
        if rate in final and final[rate] is not None and not (_is_number(final[rate]) and 0 <= final[rate] <= 1):
            return f"final {rate} {final[rate]} is not a share of episodes (0 to 1)"
    steps = final.get("steps_to_goal", "missing")
    if not (steps is None or (_is_number(steps) and math.isfinite(steps) and steps >= 0)):
        return "no final steps_to_goal (a number of steps, or null)"
    return None


def collect_runs(folder: Path) -> dict[str, list[tuple[Path, dict[str, Any], dict[str, np.ndarray]]]]:
    """Every ``seed*/<scheme>.json`` with its curve, grouped by scheme, sorted by seed.

    Raises:
        DataError: no runs, or a damaged record or curve (names it), or the curves of a scheme
            with different columns (names two).
    """
    runs: dict[str, list] = defaultdict(list)
    for path in sorted(folder.glob("seed*/*.json")):
        try:
            run = json.loads(path.read_text())
        except (OSError, ValueError, RecursionError) as err:  # RecursionError: nested too deep
            raise DataError(f"{path}: not a run metrics file ({first_line(err)})") from None
        if problem := run_problem(run, path.stem):
            raise DataError(f"{path}: not a run metrics file ({problem})")
        runs[path.stem].append((path, run, read_curve(path.with_name(f"{path.stem}_curve.tsv"))))
    if not runs:
        raise DataError(f"{folder}: no PPO runs found (run train_ppo)")
    out = {s: sorted(r, key=lambda item: item[1]["seed"]) for s, r in runs.items()}
    for scheme, items in out.items():  # summarised column by column over the seeds
        first, *others = (p.with_name(f"{scheme}_curve.tsv") for p, _, _ in items)
        for path, (_, _, curve) in zip(others, items[1:]):
            if set(curve) != set(items[0][2]):
                raise DataError(f"{path}: not the columns of {first} (re-run train_ppo)")
    return out


BASELINE = "sparse"
"""The scheme every other one is compared with (probability of improvement)."""
SCORES = ("success_rate", "success_auc")


def summarize(runs: dict[str, list], cfg: StatisticsConfig) -> dict[str, Any]:
    """Per scheme: final success, sparse return, episode length and steps to goal (mean, std over
    seeds; steps to goal over the seeds with a success, None without), AUC, sources; for final
    success and AUC the mean and IQM with confidence intervals (``intervals``), and for a scheme
    other than ``sparse`` the probability that its run beats a ``sparse`` run (``improvement``)."""
    out: dict[str, Any] = {}
    scores = {
        scheme: {
            "success_rate": [run["final"]["success_rate"] for _, run, _ in items],
            "success_auc": [area_under_curve(c) for _, _, c in items],
        }
        for scheme, items in runs.items()
    }
    for scheme, items in runs.items():
        finals = [run["final"] for _, run, _ in items]
        out[scheme] = {
            "seeds": [run["seed"] for _, run, _ in items],
            "success_rate": mean_std(scores[scheme]["success_rate"]),
            "success_auc": mean_std(scores[scheme]["success_auc"]),
            "intervals": {key: score_intervals(scores[scheme][key], cfg) for key in SCORES},
            "improvement": {key: improvement(scores[scheme][key], scores[BASELINE][key], cfg) for key in SCORES}
            if scheme != BASELINE and BASELINE in scores
            else None,
            "sparse_return": mean_std([f["sparse_return"] for f in finals]),
            "mean_steps": mean_std([f["mean_steps"] for f in finals]),
            "steps_to_goal": mean_std([f["steps_to_goal"] for f in finals if f["steps_to_goal"] is not None])
            if any(f["steps_to_goal"] is not None for f in finals)
            else None,
            "per_seed_success": {str(run["seed"]): run["final"]["success_rate"] for _, run, _ in items},
            "steps_to": {f"{level:g}": steps_to(items, level, cfg) for level in cfg.success_levels},
            "curves": {  # per seed, for comparisons at a matched budget (pcrl.reporting.tables)
                "timesteps": [int(t) for t in items[0][2]["timesteps"]],
                "success_rate": {str(run["seed"]): c["success_rate"].tolist() for _, run, c in items},
            },
            "runs": [str(p) for p, _, _ in items],
        }
        if bands := band_columns(items):  # success by the start's third of the distance to the goal
            out[scheme]["by_start"] = {
                column.removeprefix("success_"): band_summary(items, runs.get(BASELINE), column, scheme, cfg)
                for column in bands
            }
        if tracked := tracked_columns(items):  # where the episodes end, e.g. HalfCheetah's x
            out[scheme]["at_end"] = {
                column.removeprefix("end_"): {
                    "final": score_intervals([c[column][-1] for _, _, c in items], cfg)["mean"],
                    "per_seed": {str(run["seed"]): float(c[column][-1]) for _, run, c in items},
                    "curves": {str(run["seed"]): c[column].tolist() for _, run, c in items},
                }
                for column in tracked
            }
    return out


BANDS = ("success_near", "success_middle", "success_far")
"""The curve columns of success by the start's third of the distance to the goal (``pcrl.rl.evaluation``)."""


def band_columns(items: list) -> list[str]:
    """The start bands of a scheme's curves that some episode started in (a band no start falls in,
    e.g. the near third of a far-start task, is empty in every row)."""
    return [k for k in BANDS if k in items[0][2] and any(np.isfinite(c[k]).any() for _, _, c in items)]


def band_summary(items: list, baseline: list | None, column: str, scheme: str, cfg: StatisticsConfig) -> dict[str, Any]:
    """Final success and AUC of the episodes that started in one band, with intervals, and the
    probability of beating ``sparse`` on each."""

    def scores(runs: list) -> dict[str, list[float]]:
        return {
            "success_rate": [float(c[column][-1]) for _, _, c in runs],
            "success_auc": [area_under_curve(c, column) for _, _, c in runs],
        }

    own = scores(items)
    out: dict[str, Any] = {key: score_intervals(own[key], cfg) for key in SCORES}
    out["per_seed_success"] = {str(run["seed"]): v for (_, run, _), v in zip(items, own["success_rate"])}
    other = scores(baseline) if baseline is not None and scheme != BASELINE and column in baseline[0][2] else None
    out["improvement"] = None if other is None else {key: improvement(own[key], other[key], cfg) for key in SCORES}
    return out


def tracked_columns(items: list) -> list[str]:
    """The ``end_<field>`` columns of a scheme's curves (``pcrl.rl.evaluation``'s tracked fields)."""
    return [k for k in items[0][2] if k.startswith("end_")]


def first_reach(curve: dict[str, np.ndarray], level: float) -> float | None:
    """The first evaluation's timestep at which the success rate is at least ``level``; None if never."""
    hit = np.flatnonzero(curve["success_rate"] >= level)
    return float(curve["timesteps"][hit[0]]) if len(hit) else None


def steps_to(items: list, level: float, cfg: StatisticsConfig) -> dict[str, Any]:
    """How many seeds reach ``level`` success, and over those the steps it took with an interval."""
    steps = [s for _, _, c in items if (s := first_reach(c, level)) is not None]
    return {
        "reached": len(steps),
        "seeds": len(items),
        "steps": interval((np.asarray(steps),), mean, cfg) if steps else None,
    }


def read_json(path: Path) -> dict[str, Any]:
    """A stage's metrics JSON; a missing or damaged one is a :class:`DataError` naming it."""
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise DataError(f"{path}: file not found") from None
    except (OSError, ValueError, RecursionError) as err:  # RecursionError: nested too deep
        raise DataError(f"{path}: not valid JSON ({first_line(err)})") from None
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
    final success and success AUC (mean and std over seeds; for success also the mean's 95 %
    interval), the
    probability that a run of the scheme beats a ``sparse`` run, final success of the starts in the far
    third of the distance to the goal (mazes) with its interval, latent vs Euclidean Spearman of the
    distance check and their order accuracy, CPC's mean top-1 accuracy, and the walker's speed,
    heading error and falls for an env that has one. Rounded to 4 decimals so that tables stay
    narrow. No wall times: a clock in an output would make every re-run a change."""
    out: dict[str, Any] = {}
    for name, key in (("success", "success_rate"), ("auc", "success_auc")):
        out[name] = {scheme: _round(s[key]["mean"]) for scheme, s in summary.items()}
        out[f"{name}_std"] = {scheme: _round(s[key]["std"]) for scheme, s in summary.items()}
        if name == "success":  # AUC's interval is in summary.json: the headline stays narrow
            out["success_ci"] = {
                scheme: {end: _round(s["intervals"][key]["mean"][end]) for end in ("low", "high")}
                for scheme, s in summary.items()
            }
    out["improvement"] = {  # P(run of the scheme > run of sparse), on final success and on AUC
        scheme: {name: _round(s["improvement"][key]["estimate"]) for name, key in (("success", "success_rate"),
                                                                                 ("auc", "success_auc"))}
        for scheme, s in summary.items()
        if s["improvement"] is not None
    }
    far = {scheme: s["by_start"]["far"] for scheme, s in summary.items() if "far" in s.get("by_start", {})}
    if far:  # the starts a sparse reward reaches last: final success of the far third, with its interval
        out["success_far"] = {scheme: _round(f["success_rate"]["mean"]["estimate"]) for scheme, f in far.items()}
        out["success_far_ci"] = {
            scheme: {end: _round(f["success_rate"]["mean"][end]) for end in ("low", "high")}
            for scheme, f in far.items()
        }
    out["spearman"] = {
        "latent": _round(distance["latent"]["spearman"]),
        "euclidean": _round(distance["euclidean"]["spearman"]),
    }
    out["order"] = {  # pairs ordered right among those a quarter of the diameter apart
        name: _round(distance["order"][name]["fraction_right"]) for name in ("latent", "euclidean")
    }
    out["cpc_accuracy"] = _round(cpc["accuracy_mean"])
    if "held_out_accuracy_mean" in cpc:
        out["cpc_held_out_accuracy"] = _round(cpc["held_out_accuracy_mean"])
    if walker is not None:
        out["walker"] = {key: _round(walker[key]) for key in ("speed", "heading_error_deg", "falls_per_1000")}
    return out


def _round(value: float | None) -> float | None:
    """4 decimals; None stays None (a number that is undefined, e.g. the order share when no pair
    of pairs is far enough apart)."""
    return None if value is None else round(float(value), 4)


def mean_curve(items: list, cfg: StatisticsConfig, key: str = "success_rate") -> dict[str, np.ndarray]:
    """Mean, std and the mean's confidence interval of ``key`` over seeds at each evaluation (curves
    cut to the shortest)."""
    n = min(len(c["timesteps"]) for _, _, c in items)
    values = np.stack([c[key][:n] for _, _, c in items])
    steps = np.stack([c["timesteps"][:n] for _, _, c in items]).mean(axis=0)
    std = values.std(axis=0, ddof=1) if len(values) > 1 else np.zeros(n)
    bands = [interval((values[:, t],), mean, cfg) for t in range(n)]
    low, high = (np.array([b[end] for b in bands]) for end in ("low", "high"))
    return {"timesteps": steps, "mean": values.mean(axis=0), "std": std, "low": low, "high": high}


def ci(stat: dict[str, float], percent: bool = False) -> str:
    """``estimate [low, high]``."""
    f = "{:.0%}" if percent else "{:.2f}"
    return f"{f.format(stat['estimate'])} [{f.format(stat['low'])}, {f.format(stat['high'])}]"


def markdown_table(env: str, summary: dict[str, Any]) -> str:
    """Per scheme: final success and AUC (mean and IQM with 95 % bootstrap intervals over seeds),
    the probability of beating ``sparse`` on each, mean steps."""
    tracked = list(next(iter(summary.values())).get("at_end", {}))
    lines = [
        f"| {env} | final success: mean [95 % CI] | IQM | success AUC: mean [CI] | IQM "
        "| P(beats sparse): success | AUC | mean steps | seeds |" + "".join(f" {t} at episode end |" for t in tracked),
        "|---|---|---|---|---|---|---|---|---|" + "---|" * len(tracked),
    ]
    for scheme, s in summary.items():
        sr, auc, steps = s["intervals"]["success_rate"], s["intervals"]["success_auc"], s["mean_steps"]
        better = s["improvement"]
        p = ("—", "—") if better is None else (ci(better["success_rate"]), ci(better["success_auc"]))
        lines.append(
            f"| {scheme} | {ci(sr['mean'], True)} | {ci(sr['iqm'], True)} | {ci(auc['mean'])} | {ci(auc['iqm'])} "
            f"| {p[0]} | {p[1]} | {steps['mean']:.1f} ± {steps['std']:.1f} | {len(s['seeds'])} |"
            + "".join(f" {ci(s['at_end'][t]['final'])} |" for t in tracked)
        )
    return "\n".join(lines) + "\n"
