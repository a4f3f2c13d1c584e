"""The attribution table (``studies/attribution.py``): what the far-start boost of ``potential`` is
made of. One ``potential`` scheme, Φ from the paper's CPC z, from CPC + a head learnt without a
graph (expectile TD, quasimetric RL's objective), from CPC + the walk graph's shortest paths, and
from the true distance, beside ``sparse``."""

from __future__ import annotations

from pathlib import Path

from pcrl.analysis.summary import ci
from pcrl.reporting.formatting import table
from pcrl.reporting.summaries import Json, read_json

ARM_LABELS = {
    "sparse": "`sparse` (no shaping)",
    "z": "CPC z (the paper's embedding)",
    "temporal": "CPC + temporal head (expectile TD, no graph)",
    "qrl": "CPC + QRL head (no graph, no TD)",
    "graph": "CPC + walk-graph head (shortest paths)",
    "oracle": "`oracle` (true path distance)",
}
"""The study's arms, in its order, as the table names them."""


def _shaping(arm: Json) -> list[str]:
    s = arm["shaping"]
    if s is None:
        return ["—", "—", "—"]
    return [f"{s['spearman']:.3f}", f"{s['largest_gap']:.2f}", f"{s['wrong_edges']:.1%}"]


def _beats(arm: Json, column: str, other: str) -> str:
    stat = arm[f"{column}_beats_{other}"]
    return "—" if stat is None else ci(stat)


def attribution_table(folder: Path) -> str:
    """Per maze and arm: Φ over the maze's cells against the true distance's (Spearman, the largest
    gap as a share of the scale, the share of edges whose Φ does not rise towards the goal), final
    success and that of the far third, and P(a run beats a ``sparse`` run) and P(beats an ``oracle``
    run) on the far third, each with its 95 % bootstrap interval over seeds."""
    data = read_json(folder / "attribution.json")
    rows = []
    for env, arms in data.items():
        seeds = len(next(iter(arms.values()))["per_seed"])
        for name in [a for a in ARM_LABELS if a in arms]:
            arm = arms[name]
            rows.append([
                f"{env} ({seeds} seeds)", ARM_LABELS[name], *_shaping(arm),
                ci(arm["success_rate"]["mean"], percent=True), ci(arm["success_far"]["mean"], percent=True),
                _beats(arm, "success_far", "sparse"), _beats(arm, "success_far", "oracle"),
            ])  # fmt: skip
    header = ["maze", "Φ from", "Spearman vs true Φ", "largest |ΔΦ| / scale", "edges Φ falls towards the goal",
              "final success", "far third", "P(beats sparse), far", "P(beats oracle), far"]  # fmt: skip
    return table(header, rows)
