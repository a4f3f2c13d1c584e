"""The README's results tables, from the committed metrics of every env.

    python -m pcrl.report [--metrics metrics]

Mazes: our numbers (final success over seeds, area under the success curve, the probability that a
cluster run beats a sparse run, distance correlations) next to the paper's Table 'Success Rate in
GridWorld Environments'. Control envs: final success and success AUC per reward scheme next to the
paper's claims about its learning curves. Every score is a mean over seeds with its 95 % bootstrap
interval (``pcrl.statistics``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from pcrl.config import StatisticsConfig
from pcrl.rewards import in_table_order, schemes_for
from pcrl.statistics import improvement, interval, mean
from pcrl.summary import ci

PAPER_SUCCESS: dict[str, tuple[float, float] | None] = {  # paper, Table "Success Rate in GridWorld
    # Environments": (without, with) clustering; None: a maze of ours, not in the paper
    "umaze": (0.61, 0.98),
    "four_rooms": (0.71, 0.98),
    "block_maze": (0.98, 1.00),
    "serpentine": None,
}


PAPER_CLAIMS = {  # paper §5.2, Appendix A.5, A.6 (learning-curve figures; no numbers are given)
    "pendulum": "embedding converges fastest, faster than hand; raw sub-optimal",
    "reacher": "embedding near-perfect by 750k steps, steadier than hand",
    "halfcheetah": "embedding, raw and hand similar",
    "antmaze": "embedding on par with hand, similar variance",
}
CONTROL_SCHEMES = tuple(s for s in schemes_for("pendulum") if s != "features")
"""The control tables' columns: the schemes of a control env, from the registry; not §6.1's
``features``, which only ``reacher_features`` trains (its table is the README's §6.1)."""


def _mean(scheme: dict, key: str = "success_rate") -> str:
    """The mean over seeds with its interval: a percentage for success, two decimals for AUC."""
    return ci(scheme["intervals"][key]["mean"], percent=key == "success_rate")


def results_table(folder: Path) -> str:
    """One row per maze and scheme: final success and AUC (mean over seeds [95 % interval]), the
    probability that a run of the scheme beats a ``sparse`` run, and (on the maze's first row) how
    well latent and Euclidean distance rank pairs of cells by their path distance."""
    lines = [
        "| maze | paper: sparse → cluster | scheme | final success | success AUC | P(beats sparse): success / AUC "
        "| Spearman latent / Euclidean | far third: latent / Euclidean |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for env, paper in PAPER_SUCCESS.items():
        claim = "—" if paper is None else f"{paper[0]:.0%} → {paper[1]:.0%}"
        summary_path, distance_path = folder / env / "summary.json", folder / env / "distance.json"
        if not summary_path.exists() or not distance_path.exists():
            lines.append(f"| {env} | {claim} | not run | | | | | |")
            continue
        schemes = json.loads(summary_path.read_text())["schemes"]
        d = json.loads(distance_path.read_text())
        far = {name: d["bands"][name]["far"]["spearman"] for name in ("latent", "euclidean")}
        distance = (
            f"{d['latent']['spearman']:.2f} / {d['euclidean']['spearman']:.2f} "
            f"| {_corr(far['latent'])} / {_corr(far['euclidean'])}"
        )
        for name in in_table_order(schemes):
            s, better = schemes[name], schemes[name].get("improvement")
            p = "—" if better is None else f"{ci(better['success_rate'])} / {ci(better['success_auc'])}"
            lines.append(f"| {env} | {claim} | {name} | {_mean(s)} | {_mean(s, 'success_auc')} | {p} | {distance} |")
            env, claim, distance = "", "", " | "  # the maze's own columns on its first row only
    return "\n".join(lines)


def _corr(value: float | None) -> str:
    return "—" if value is None else f"{value:.2f}"


REPORT_STATISTICS = StatisticsConfig()
"""The intervals of the tables computed here (the aggregate stage's own come from params)."""


def matched_budget_table(folder: Path, cfg: StatisticsConfig = REPORT_STATISTICS) -> str:
    """The mazes compared where the paper's table would have been taken: at the first evaluation at
    which ``sparse`` (mean over seeds) reaches the paper's success without clustering, each
    scheme's success there (mean [interval]) and the probability that its run beats a sparse run;
    and the steps each scheme takes to first reach each of ``cfg.success_levels``."""
    levels = "".join(f"| steps to {level:.0%} (seeds reaching) " for level in cfg.success_levels)
    lines = [
        f"| maze | paper's sparse | budget | scheme | success at the budget | P(beats sparse) there {levels}|",
        "|---|---|---|---|---|---|" + "---|" * len(cfg.success_levels),
    ]
    for env, paper in PAPER_SUCCESS.items():
        path = folder / env / "summary.json"
        if paper is None or not path.exists():
            continue
        schemes = json.loads(path.read_text())["schemes"]
        sparse = _seed_curves(schemes["sparse"])
        hit = np.flatnonzero(sparse.mean(axis=0) >= paper[0])
        at = int(hit[0]) if len(hit) else sparse.shape[1] - 1  # never reached: the end of training
        budget = f"{schemes['sparse']['curves']['timesteps'][at] // 1000}k" + ("" if len(hit) else " (never)")
        for name in in_table_order(schemes):
            s = schemes[name]
            rates = _seed_curves(s)[:, at]
            better = "—" if name == "sparse" else ci(improvement(rates.tolist(), sparse[:, at].tolist(), cfg))
            steps = [_steps(s["steps_to"].get(f"{level:g}")) for level in cfg.success_levels]
            success = ci(interval((rates,), mean, cfg), percent=True)
            lines.append(f"| {env} | {paper[0]:.0%} | {budget} | {name} | {success} | {better} | {' | '.join(steps)} |")
    return "\n".join(lines)


def _seed_curves(scheme: dict) -> np.ndarray:
    """``(seeds, evaluations)`` success rates of a scheme's runs."""
    return np.array(list(scheme["curves"]["success_rate"].values()))


def _steps(to: dict | None) -> str:
    if to is None or to["steps"] is None:
        return "—" if to is None else f"never (0/{to['seeds']})"
    k = {end: f"{to['steps'][end] / 1000:.0f}k" for end in ("estimate", "low", "high")}
    return f"{k['estimate']} [{k['low']}, {k['high']}] ({to['reached']}/{to['seeds']})"


def control_table(folder: Path) -> str:
    """Final success [interval] (success AUC) per scheme, and how well ‖z - z_g‖ and ‖s - s_g‖ rank
    states by their true distance to the goal (Spearman)."""
    lines = [
        "| env | paper's claim | PPO steps | " + " | ".join(CONTROL_SCHEMES) + " | Spearman ‖z−z_g‖ / ‖s−s_g‖ |",
        "|---|---|---|" + "---|" * len(CONTROL_SCHEMES) + "---|",
    ]
    for env, claim in PAPER_CLAIMS.items():
        summary_path, distance_path = folder / env / "summary.json", folder / env / "distance.json"
        if not summary_path.exists() or not distance_path.exists():
            lines.append(f"| {env} | {claim} | not run |" + " |" * (len(CONTROL_SCHEMES) + 1))
            continue
        summary = json.loads(summary_path.read_text())
        d = json.loads(distance_path.read_text())
        cells = [
            f"{_mean(s)} ({s['success_auc']['mean']:.2f})" if (s := summary["schemes"].get(k)) else "—"
            for k in CONTROL_SCHEMES
        ]
        steps = summary["params"]["ppo"]["timesteps"]
        lines.append(
            f"| {env} | {claim} | {steps // 1000}k | " + " | ".join(cells)
            + f" | {d['latent']['spearman']:.2f} / {d['euclidean']['spearman']:.2f} |"
        )
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--metrics", default="metrics", help="folder with one subfolder per env")
    folder = Path(p.parse_args().metrics)
    print(results_table(folder), matched_budget_table(folder), control_table(folder), sep="\n\n")


if __name__ == "__main__":
    main()
