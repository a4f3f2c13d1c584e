"""The attribution table (``studies/attribution.py``): what the far-start boost of ``potential`` is
made of. One ``potential`` scheme, Φ from the paper's CPC z, from CPC + a head learnt without a
graph (expectile TD, quasimetric RL's objective), from CPC + the walk graph's shortest paths, and
from the true distance, beside ``sparse``."""

from __future__ import annotations

from pathlib import Path

import yaml

from pcrl.analysis.summary import ci
from pcrl.codebase import ROOT
from pcrl.reporting.formatting import table
from pcrl.reporting.summaries import Json, Stat, read_json

DISTANCE_SOURCES = {
    None: "CPC z",
    "temporal": "CPC + temporal head",
    "qrl": "CPC + QRL head",
    "graph": "CPC + walk-graph head",
}
"""What a learned distance is made from, by ``cpc.geodesic.method`` (None: no head)."""
ARM_LABELS = {
    "sparse": "`sparse` (no shaping)",
    "z": f"{DISTANCE_SOURCES[None]} (the paper's embedding)",
    "temporal": f"{DISTANCE_SOURCES['temporal']} (expectile TD, no graph)",
    "qrl": f"{DISTANCE_SOURCES['qrl']} (no graph, no TD)",
    "graph": f"{DISTANCE_SOURCES['graph']} (shortest paths)",
    "oracle": "`oracle` (true path distance)",
}
"""The study's arms, in its order, as the table names them."""
CONTINUOUS_LABELS = {**ARM_LABELS, "graph": f"{DISTANCE_SOURCES['graph']} (shortest paths, latent neighbours)"}
"""The same where no state recurs (AntMaze: the study's arms without ``z``), where the walks' graph
is joined by nearest neighbours in CPC's latent and Φ is measured over walk states and steps."""


def distance_source(env: str) -> str:
    """What ``env``'s learned distance (``potential``'s and ``embedding``'s) is made from, by the
    ``cpc.geodesic`` that ``params.yaml`` ships for it."""
    geodesic = yaml.safe_load((ROOT / "params.yaml").read_text())["envs"][env]["cpc"]["geodesic"]
    return DISTANCE_SOURCES[None if geodesic is None else geodesic["method"]]


def arm_beats(folder: Path, env: str, arm: str, other: str, column: str = "success_far") -> Stat | None:
    """P(a run of the study's ``arm`` beats a run of ``other``) on ``column``, None when the study
    has no such env or arm (``metrics/attribution.json``)."""
    path = folder / "attribution.json"
    arms = read_json(path).get(env, {}) if path.exists() else {}
    return arms[arm].get(f"{column}_beats_{other}") if arm in arms else None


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
        labels = ARM_LABELS if "z" in arms else CONTINUOUS_LABELS
        for name in [a for a in labels if a in arms]:
            arm = arms[name]
            rows.append([
                f"{env} ({seeds} seeds)", labels[name], *_shaping(arm),
                ci(arm["success_rate"]["mean"], percent=True), ci(arm["success_far"]["mean"], percent=True),
                _beats(arm, "success_far", "sparse"), _beats(arm, "success_far", "oracle"),
            ])  # fmt: skip
    header = ["maze", "Φ from", "Spearman vs true Φ", "largest |ΔΦ| / scale", "edges Φ falls towards the goal",
              "final success", "far third", "P(beats sparse), far", "P(beats oracle), far"]  # fmt: skip
    return table(header, rows)


SUMMARY_ARMS = ("z", "temporal", "qrl", "graph", "oracle")
"""The arms the one-line summary counts, from the paper's embedding to the true distance."""


def attribution_summary(folder: Path) -> str:
    """One sentence for the README: per arm, on how many of the study's GridWorld mazes its
    potential is above ``sparse`` on the far third of the starts (the interval of P(beats sparse)
    above 0.5)."""
    data = read_json(folder / "attribution.json")
    mazes = [env for env, arms in data.items() if "z" in arms]
    if not mazes:
        return "_Not run: `attribution.json` holds no GridWorld maze._"
    seeds = len(next(iter(data[mazes[0]].values()))["per_seed"])
    counts = []
    for arm in SUMMARY_ARMS:
        above = sum(
            1 for env in mazes if (p := data[env][arm].get("success_far_beats_sparse")) is not None and p["low"] > 0.5
        )
        counts.append(f"{ARM_LABELS[arm]} on {above} of {len(mazes)}")
    return (
        f"`potential` above `sparse` on the far third of the starts ({', '.join(mazes)}; {seeds} seeds, "
        f"the 95 % interval of P(beats sparse) above 0.5), by what Φ is made from: " + "; ".join(counts) + "."
    )
