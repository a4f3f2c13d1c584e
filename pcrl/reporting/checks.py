"""The rules that decide a verdict: each a :class:`Check` on the committed metrics, e.g. that one
scheme beats another by the interval of the probability of improvement (``above`` and ``below``
when it excludes 0.5, ``on par`` when it does not), or that a scheme reaches a success level."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pcrl.analysis.statistics import improvement, interval, mean, verdict
from pcrl.analysis.summary import BASELINE
from pcrl.reporting.paper import PAPER_SUCCESS
from pcrl.reporting.summaries import KEYS, REPORT_STATISTICS, Json, Stat, read_schemes, seed_curves, seed_scores
from pcrl.reporting.tables.gridworld import matched_budget


@dataclass(frozen=True)
class Check:
    """One part of a claim that the metrics can bear out.

    Attributes:
        says: what holds when the check passes, e.g. ``embedding above hand (success AUC)``.
        holds: whether it does, from the metrics folder.
    """

    says: str
    holds: Callable[[Path], bool]


def relation_of(p: Stat) -> str:
    """``better``, ``worse`` or ``within noise``: where the interval of ``p`` lies against 0.5."""
    return verdict(p["low"], p["high"])


def beats(folder: Path, env: str, a: str, b: str, key: str) -> Stat:
    """The probability that a run of scheme ``a`` scores above a run of ``b`` on ``key``.

    Against ``sparse`` it is the aggregate stage's own (summary.json); otherwise it is computed here
    from the seeds' scores, with :data:`REPORT_STATISTICS`.
    """
    schemes = read_schemes(folder, env)
    if b == BASELINE and schemes[a].get("improvement"):
        return schemes[a]["improvement"][key]
    return improvement(seed_scores(schemes[a], key), seed_scores(schemes[b], key), REPORT_STATISTICS)


RELATION_WORDS = {"better": "above", "worse": "below", "within noise": "on par with"}
"""How a check names each relation between two schemes."""


def compare(relation: str, env: str, a: str, b: str, key: str) -> Check:
    """A check that scheme ``a`` is ``relation`` (``better``, ``worse``, ``within noise``) to ``b``."""

    def holds(folder: Path) -> bool:
        return relation_of(beats(folder, env, a, b, key)) == relation

    return Check(f"{a} {RELATION_WORDS[relation]} {b} ({KEYS[key]})", holds)


def matched_beats(folder: Path, maze: str, scheme: str = "cluster") -> Stat:
    """P(a run of ``scheme`` beats a sparse run) where sparse reaches the paper's sparse figure."""
    schemes = read_schemes(folder, maze)
    paper = PAPER_SUCCESS[maze]
    if paper is None:
        raise ValueError(f"{maze} is not in the paper's table")
    at, _ = matched_budget(schemes, paper[0])
    rates = (seed_curves(schemes[name])[:, at].tolist() for name in (scheme, BASELINE))
    return improvement(*rates, REPORT_STATISTICS)


def success_at(folder: Path, env: str, scheme: str, steps: int) -> Stat:
    """Mean success over seeds at the first evaluation at or after ``steps`` (the last one if
    training is shorter), with its interval."""
    s = read_schemes(folder, env)[scheme]
    after = np.flatnonzero(np.asarray(s["curves"]["timesteps"]) >= steps)
    at = int(after[0]) if len(after) else -1
    return interval((seed_curves(s)[:, at],), mean, REPORT_STATISTICS)


NEAR_PERFECT = max(REPORT_STATISTICS.success_levels)
"""Our reading of the paper's "near-perfect": the highest success level the aggregate stage reports."""


def near_perfect(env: str, scheme: str, steps: int) -> Check:
    """A check that ``scheme``'s mean success at ``steps`` is at least :data:`NEAR_PERFECT`."""

    def holds(folder: Path) -> bool:
        return success_at(folder, env, scheme, steps)["estimate"] >= NEAR_PERFECT

    return Check(f"{scheme} ≥ {NEAR_PERFECT:.0%} at {steps // 1000}k", holds)


def unsteadiness(scheme: Json) -> list[float]:
    """Per seed, the mean absolute change of success between consecutive evaluations over the
    second half of training."""
    steps = np.asarray(scheme["curves"]["timesteps"])
    late = seed_curves(scheme)[:, steps >= steps[-1] / 2]
    return np.abs(np.diff(late, axis=1)).mean(axis=1).tolist()


def steadier(env: str, a: str, b: str) -> Check:
    """A check that ``a``'s runs change less between evaluations than ``b``'s (:func:`unsteadiness`),
    by the interval of the probability of improvement."""

    def holds(folder: Path) -> bool:
        schemes = read_schemes(folder, env)
        calmer = [-v for v in unsteadiness(schemes[a])], [-v for v in unsteadiness(schemes[b])]
        return relation_of(improvement(*calmer, REPORT_STATISTICS)) == "better"

    return Check(f"{a} steadier than {b} (late training)", holds)
