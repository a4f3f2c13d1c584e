"""The table of every run of a group of schemes, shared by the results families."""

from __future__ import annotations

from collections.abc import Sequence

from pcrl.reporting.formatting import beats_sparse, scheme_mean, steps_to_level, table
from pcrl.reporting.summaries import Json, seed_scores
from pcrl.rl.rewards import in_table_order


def runs_table(groups: Sequence[tuple[str, Json]], label: str = "env") -> str:
    """One row per group and scheme: final success and AUC (mean [interval]), the probability of
    beating ``sparse`` on each, the steps to each success level, and every seed's final success.

    Args:
        groups: ``(label, schemes)`` pairs: the ``schemes`` of a summary.json, one per env or arm.
        label: the first column's header.

    Returns:
        The markdown table (a header only when ``groups`` is empty).
    """
    first = next((next(iter(schemes.values())) for _, schemes in groups if schemes), {"steps_to": {}})
    levels = sorted(first["steps_to"], key=float)
    header = [label, "scheme", "final success", "success AUC", "P(beats sparse): success / AUC"]
    header += [f"steps to {float(level):.0%} (seeds reaching)" for level in levels]
    rows = []
    for name, schemes in groups:
        for scheme in in_table_order(schemes):
            s = schemes[scheme]
            steps = [steps_to_level(s["steps_to"].get(level)) for level in levels]
            per_seed = " / ".join(f"{100 * v:.0f}" for v in seed_scores(s, "success_rate"))
            scores = [scheme_mean(s), scheme_mean(s, "success_auc"), beats_sparse(s)]
            rows.append([name, scheme, *scores, *steps, per_seed])
    return table([*header, "final success per seed (%)"], rows)
