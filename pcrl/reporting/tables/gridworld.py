"""The GridWorld tables: §5.1's mazes next to the paper's Table 'Success Rate in GridWorld
Environments', at the end of training and where the paper's table would have been taken, and the
studies of the mazes (``studies/gridworld_schemes.py``, ``studies/cluster_entry.py``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pcrl.analysis.statistics import improvement, interval, mean
from pcrl.analysis.summary import BASELINE, ci
from pcrl.config import StatisticsConfig
from pcrl.reporting.formatting import beats_sparse, correlation, scheme_mean, steps_to_level, table
from pcrl.reporting.paper import PAPER_SUCCESS
from pcrl.reporting.summaries import REPORT_STATISTICS, Json, present, read_json, seed_curves
from pcrl.reporting.tables.runs import runs_table
from pcrl.rl.rewards import in_table_order

GRIDWORLD_PRESETS = ("sb3", "ppo2", "centred")
"""The PPO arms of ``studies/gridworld_schemes.py`` (``metrics/gridworld_schemes/<arm>/``), the pipeline's first:
SB3's PPO and stable-baselines' PPO2 on the raw map, and SB3's PPO on the map less its mean."""


def _distance_cells(distance: Json) -> str:
    """A maze's distance columns: Spearman latent / Euclidean, all pairs and the far third."""
    far = {name: distance["bands"][name]["far"]["spearman"] for name in ("latent", "euclidean")}
    return (
        f"{distance['latent']['spearman']:.2f} / {distance['euclidean']['spearman']:.2f} "
        f"| {correlation(far['latent'])} / {correlation(far['euclidean'])}"
    )


def results_table(folder: Path) -> str:
    """One row per maze and scheme: the policy's input (``ppo.input``; ``observation`` for runs that
    predate the setting), final success and AUC (mean over seeds [95 % interval]), the
    probability that a run of the scheme beats a ``sparse`` run, and (on the maze's first row) how
    well latent and Euclidean distance rank pairs of cells by their path distance."""
    lines = [
        "| maze | PPO's input | paper: sparse → cluster | scheme | final success | success AUC "
        "| P(beats sparse): success / AUC | Spearman latent / Euclidean | far third: latent / Euclidean |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for env, paper in PAPER_SUCCESS.items():
        claim = "—" if paper is None else f"{paper[0]:.0%} → {paper[1]:.0%}"
        summary_path, distance_path = folder / env / "summary.json", folder / env / "distance.json"
        if not summary_path.exists() or not distance_path.exists():
            lines.append(f"| {env} | | {claim} | not run | | | | | |")
            continue
        summary, distance = read_json(summary_path), _distance_cells(read_json(distance_path))
        schemes, used = summary["schemes"], summary.get("params", {}).get("ppo", {}).get("input", "observation")
        for name in in_table_order(schemes):
            s = schemes[name]
            scores = f"{scheme_mean(s)} | {scheme_mean(s, 'success_auc')} | {beats_sparse(s)}"
            lines.append(f"| {env} | {used} | {claim} | {name} | {scores} | {distance} |")
            env, used, claim, distance = "", "", "", " | "  # the maze's own columns on its first row only
    return "\n".join(lines)


def matched_budget(schemes: Json, paper_sparse: float) -> tuple[int, bool]:
    """Where the paper's GridWorld table would have been taken.

    Args:
        schemes: a maze's summary.json ``schemes``.
        paper_sparse: the paper's success without clustering on that maze.

    Returns:
        The index of the first evaluation at which ``sparse``'s mean success over seeds reaches
        ``paper_sparse`` (the last evaluation if it never does), and whether it does.
    """
    sparse = seed_curves(schemes[BASELINE])
    hit = np.flatnonzero(sparse.mean(axis=0) >= paper_sparse)
    return (int(hit[0]), True) if len(hit) else (sparse.shape[1] - 1, False)


def _matched_rows(env: str, paper_sparse: float, schemes: Json, cfg: StatisticsConfig) -> list[str]:
    """One maze's rows of :func:`matched_budget_table`."""
    at, reached = matched_budget(schemes, paper_sparse)
    sparse = seed_curves(schemes[BASELINE])
    budget = f"{schemes[BASELINE]['curves']['timesteps'][at] // 1000}k" + ("" if reached else " (never)")
    lines = []
    for name in in_table_order(schemes):
        s = schemes[name]
        rates = seed_curves(s)[:, at]
        better = "—" if name == BASELINE else ci(improvement(rates.tolist(), sparse[:, at].tolist(), cfg))
        steps = [steps_to_level(s["steps_to"].get(f"{level:g}")) for level in cfg.success_levels]
        success = ci(interval((rates,), mean, cfg), percent=True)
        lines.append(f"| {env} | {paper_sparse:.0%} | {budget} | {name} | {success} | {better} | {' | '.join(steps)} |")
    return lines


def matched_budget_table(folder: Path, cfg: StatisticsConfig = REPORT_STATISTICS) -> str:
    """The mazes compared where the paper's table would have been taken (:func:`matched_budget`):
    each scheme's success there (mean [interval]) and the probability that its run beats a sparse
    run; and the steps each scheme takes to first reach each of ``cfg.success_levels``."""
    levels = "".join(f"| steps to {level:.0%} (seeds reaching) " for level in cfg.success_levels)
    lines = [
        f"| maze | paper's sparse | budget | scheme | success at the budget | P(beats sparse) there {levels}|",
        "|---|---|---|---|---|---|" + "---|" * len(cfg.success_levels),
    ]
    for env, paper in PAPER_SUCCESS.items():
        path = folder / env / "summary.json"
        if paper is not None and path.exists():
            lines += _matched_rows(env, paper[0], read_json(path)["schemes"], cfg)
    return "\n".join(lines)


def gridworld_runs(folder: Path) -> str:
    """Every maze's schemes with steps to each success level and per-seed final success."""
    return runs_table(present(folder, PAPER_SUCCESS), "maze")


def gridworld_schemes(folder: Path) -> str:
    """The GridWorld schemes study (``studies/gridworld_schemes.py``): every scheme of every maze
    under each PPO arm, from ``metrics/gridworld_schemes/<arm>/<maze>/summary.json``."""
    base = folder / "gridworld_schemes"
    groups = [
        (f"{maze}, {arm}", schemes)
        for maze in PAPER_SUCCESS
        for arm in GRIDWORLD_PRESETS
        for _, schemes in present(base / arm, [maze])
    ]
    return runs_table(groups, "maze, PPO")


CLUSTER_ENTRY_COLUMNS = {
    "starts inside the goal's cluster: reach the goal": ("inside_reached_goal", "inside_starts"),
    "starts outside: enter the cluster": ("outside_entered_cluster", "outside_starts"),
    "then reach the goal": ("outside_reached_goal", "outside_entered_cluster"),
}
"""The columns of :func:`cluster_entry_table`: each a count of episodes out of another."""


def cluster_entry_table(folder: Path) -> str:
    """Where the trained GridWorld policies lose their episodes (``studies/cluster_entry.py``): over
    the evaluation starts of every seed, split by whether they lie inside the goal's cluster."""
    data = read_json(folder / "gridworld_schemes" / "cluster_entry.json")
    rows = []
    for arm in (a for a in GRIDWORLD_PRESETS if a in data):
        for maze in (m for m in PAPER_SUCCESS if m in data[arm]):
            for scheme in in_table_order(data[arm][maze]):
                total = data[arm][maze][scheme]["total"]
                counts = (f"{total[part]} / {total[whole]}" for part, whole in CLUSTER_ENTRY_COLUMNS.values())
                rows.append([arm, maze, scheme, *counts])
    return table(["PPO", "maze", "scheme", *CLUSTER_ENTRY_COLUMNS], rows)
