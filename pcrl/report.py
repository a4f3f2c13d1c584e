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

from pcrl.rewards import schemes_for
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
CONTROL_SCHEMES = tuple(schemes_for("pendulum"))
"""The control tables' columns: the schemes of a control env, from the registry."""


def _mean(scheme: dict, key: str = "success_rate") -> str:
    """The mean over seeds with its interval: a percentage for success, two decimals for AUC."""
    return ci(scheme["intervals"][key]["mean"], percent=key == "success_rate")


def results_table(folder: Path) -> str:
    lines = [
        "| maze | paper: sparse → cluster | ours: sparse | ours: cluster | success AUC sparse / cluster "
        "| P(cluster beats sparse): success / AUC | Spearman latent / Euclidean | far third: latent / Euclidean |",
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
        sparse, cluster = schemes["sparse"], schemes["cluster"]
        far = {name: d["bands"][name]["far"]["spearman"] for name in ("latent", "euclidean")}
        lines.append(
            f"| {env} | {claim} | {_mean(sparse)} | {_mean(cluster)} "
            f"| {_mean(sparse, 'success_auc')} / {_mean(cluster, 'success_auc')} "
            f"| {ci(cluster['improvement']['success_rate'])} / {ci(cluster['improvement']['success_auc'])} "
            f"| {d['latent']['spearman']:.2f} / {d['euclidean']['spearman']:.2f} "
            f"| {_corr(far['latent'])} / {_corr(far['euclidean'])} |"
        )
    return "\n".join(lines)


def _corr(value: float | None) -> str:
    return "—" if value is None else f"{value:.2f}"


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
    print(results_table(folder), control_table(folder), sep="\n\n")


if __name__ == "__main__":
    main()
