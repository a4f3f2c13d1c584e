"""The cells of the results tables (numbers with their intervals, steps to a success level,
spreads over seeds) and the markdown table that holds them."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from pcrl.analysis.summary import ci
from pcrl.reporting.summaries import Json


def scheme_mean(scheme: Json, key: str = "success_rate") -> str:
    """The mean over seeds with its interval: a percentage for success, two decimals for AUC."""
    return ci(scheme["intervals"][key]["mean"], percent=key == "success_rate")


def fixed(value: float, digits: int = 2) -> str:
    """``value`` to ``digits`` decimals, never ``-0.00``."""
    return f"{round(value, digits) + 0.0:.{digits}f}"


def signed(value: float) -> str:
    """``value`` to two decimals with its sign, never ``-0.00``."""
    return f"{round(value, 2) + 0.0:+.2f}"


def correlation(value: float | None) -> str:
    """A correlation to two decimals; ``—`` when there is none (too few pairs)."""
    return "—" if value is None else f"{value:.2f}"


def steps_to_level(to: Json | None) -> str:
    """Steps to a success level: ``estimate [low, high] (seeds reaching/seeds)``."""
    if to is None or to["steps"] is None:
        return "—" if to is None else f"never (0/{to['seeds']})"
    k = {end: f"{to['steps'][end] / 1000:.0f}k" for end in ("estimate", "low", "high")}
    return f"{k['estimate']} [{k['low']}, {k['high']}] ({to['reached']}/{to['seeds']})"


def beats_sparse(scheme: Json) -> str:
    """``P(beats sparse)`` on final success / on AUC, with intervals; ``—`` for ``sparse`` itself."""
    better = scheme.get("improvement")
    return "—" if better is None else f"{ci(better['success_rate'])} / {ci(better['success_auc'])}"


def spread(values: Sequence[float]) -> str:
    """``min / median / max``."""
    return " / ".join(fixed(v) for v in (min(values), float(np.median(values)), max(values)))


def table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    """A markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join([*lines, *("| " + " | ".join(row) + " |" for row in rows)])
