"""The README's results table, from the committed metrics of every maze.

    python -m pcrl.report [--metrics metrics]

Our numbers (final success over seeds, area under the success curve, distance correlations) next
to the paper's Table 'Success Rate in GridWorld Environments'.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

PAPER_SUCCESS = {  # paper, Table "Success Rate in GridWorld Environments": (without, with) clustering
    "umaze": (0.61, 0.98),
    "four_rooms": (0.71, 0.98),
    "block_maze": (0.98, 1.00),
}


def _pm(stat: dict[str, float], percent: bool = True) -> str:
    return f"{stat['mean']:.0%} ± {stat['std']:.0%}" if percent else f"{stat['mean']:.2f} ± {stat['std']:.2f}"


def results_table(folder: Path) -> str:
    lines = [
        "| maze | paper: sparse → cluster | ours: sparse | ours: cluster | success AUC sparse / cluster "
        "| Spearman latent / Euclidean | Pearson latent / Euclidean |",
        "|---|---|---|---|---|---|---|",
    ]
    for env, (without, with_) in PAPER_SUCCESS.items():
        summary_path, distance_path = folder / env / "summary.json", folder / env / "distance.json"
        if not summary_path.exists() or not distance_path.exists():
            lines.append(f"| {env} | {without:.0%} → {with_:.0%} | not run | | | | |")
            continue
        schemes = json.loads(summary_path.read_text())["schemes"]
        d = json.loads(distance_path.read_text())
        sparse, cluster = schemes["sparse"], schemes["cluster"]
        lines.append(
            f"| {env} | {without:.0%} → {with_:.0%} | {_pm(sparse['success_rate'])} | {_pm(cluster['success_rate'])} "
            f"| {_pm(sparse['success_auc'], False)} / {_pm(cluster['success_auc'], False)} "
            f"| {d['latent']['spearman']:.2f} / {d['euclidean']['spearman']:.2f} "
            f"| {d['latent']['pearson']:.2f} / {d['euclidean']['pearson']:.2f} |"
        )
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--metrics", default="metrics", help="folder with one subfolder per env")
    print(results_table(Path(p.parse_args().metrics)))


if __name__ == "__main__":
    main()
