"""The AntMaze tables: every run (§5.2), the pipeline measured stage by stage, and the latent
distance to the goal by band of path distance."""

from __future__ import annotations

from pathlib import Path

from pcrl.reporting.formatting import correlation, table
from pcrl.reporting.summaries import Json, present, read_json
from pcrl.reporting.tables.runs import runs_table


def antmaze_runs(folder: Path) -> str:
    """AntMaze's schemes with their intervals, steps and seeds."""
    return runs_table(present(folder, ["antmaze"]))


def _walker_rows(walker: Json, settings: Json) -> list[list[str]]:
    """The walker's quality (walker.json) as measure rows."""
    directions, steps, every = len(walker["per_direction"]), settings["quality_steps"], settings["quality_switch_every"]
    falls = f"{walker['falls_per_1000']:.2f} / {walker['switching_falls_per_1000']:.2f}"
    return [
        [f"walker: speed along the command ({directions} directions × {steps:,} steps)", f"{walker['speed']:.2f} m/s"],
        ["walker: mean heading error", f"{walker['heading_error_deg']:.1f}°"],
        [f"walker: falls per 1,000 steps (command fixed / changed every {every} steps)", falls],
    ]


def _cpc_row(cpc: Json) -> list[str]:
    """CPC's accuracy (cpc.json) as a measure row: the mean over k, the first and last k, chance."""
    accuracy = list(cpc["accuracy_per_k"].values())
    k = len(accuracy)
    values = f"{accuracy[0]:.2f} / {accuracy[-1]:.2f}; {cpc['chance_accuracy']:.2f}"
    label = f"CPC top-1 accuracy, mean over k = 1..{k} (k = 1 / k = {k}; chance)"
    return [label, f"{cpc['accuracy_mean']:.2f} ({values})"]


def _distance_rows(distance: Json, paper: Json, seed: int) -> list[list[str]]:
    """The distance check (distance.json) as measure rows, the paper's embedding of ``seed`` beside ours."""
    far = {name: correlation(distance["bands"][name]["far"]["spearman"]) for name in ("latent", "euclidean")}
    goal = distance["goal"]
    return [
        [f"Spearman with the path distance: latent / straight line (paper's embedding, seed {seed})",
         f"{distance['latent']['spearman']:.2f} / {distance['euclidean']['spearman']:.2f} "
         f"({paper['spearman']['latent']:.2f})"],
        ["far third of pairs: latent / straight line (paper's embedding)",
         f"{far['latent']} / {far['euclidean']} ({paper['far_spearman']['latent']:.2f})"],
        ["Spearman with the path distance to the goal: ‖z − z_g‖ / ‖s − s_g‖",
         f"{goal['latent']['spearman']:.2f} / {goal['raw']['spearman']:.2f}"],
    ]


def antmaze_measures(folder: Path, env: str = "antmaze") -> str:
    """AntMaze's pipeline measured stage by stage: the walker, the collection, CPC, the distance
    check (with the paper's embedding, from ``latent_seeds.json``, beside ours) and the clusters."""
    base = folder / env
    collect, cluster = read_json(base / "collect.json"), read_json(base / "cluster.json")
    params = read_json(base / "summary.json")["params"]
    paper = read_json(folder / "latent_seeds.json")[env]["paper"][str(params["seed"])]
    collection = f"collection: {collect['trajectories']} walks, {collect['steps']:,} high-level steps"
    regions = f"{cluster['goal_cluster_regions']} ({' / '.join(map(str, cluster['regions']))})"
    rows = [
        *_walker_rows(read_json(base / "walker.json"), params["walker"]),
        [f"{collection}; steps in the goal square", f"{collect['goal_visits']:,}"],
        _cpc_row(read_json(base / "cpc.json")),
        *_distance_rows(read_json(base / "distance.json"), paper, params["seed"]),
        [f"goal's k-means cluster: connected pieces of the maze (k = {cluster['k']}; every cluster)", regions],
    ]
    return table(["measure", "ours"], rows)


def antmaze_profile(folder: Path, env: str = "antmaze") -> str:
    """The latent distance to the goal state by band of path distance to the goal (``goal.profile``
    of distance.json, the distance figure's third panel)."""
    rows = [
        [f"{b['from']:.1f}–{b['to']:.1f}", f"{b['states']:,}", f"{b['latent_mean']:.2f} ± {b['latent_std']:.2f}"]
        for b in read_json(folder / env / "distance.json")["goal"]["profile"]
    ]
    return table(["path distance to the goal (m)", "collected states", "‖z − z_g‖: mean ± std"], rows)
