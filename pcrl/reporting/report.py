"""The results tables of the README and docs/, from the committed metrics of every env.

    python -m pcrl.reporting.report [--metrics metrics] [--section NAME ...]   # print them
    python -m pcrl.reporting.report --write [FILE ...]    # fill the tables into the files
    python -m pcrl.reporting.report --check [FILE ...]    # exit 1 if a table there is stale

Every table is a named section (:data:`SECTIONS`). In a markdown file a section sits between the
markers ``<!-- report:NAME -->`` and ``<!-- /report:NAME -->``. ``--write`` puts there what the
report prints; ``--check`` prints one line per section whose text differs, naming the file and the
section, and exits 1. ``FILE`` defaults to README.md and docs/*.md. Without either the report
prints every section (``make paper`` keeps that as ``metrics/report.md``).

Mazes: our numbers (final success over seeds, area under the success curve, the probability that a
cluster run beats a sparse run, distance correlations) next to the paper's Table 'Success Rate in
GridWorld Environments'. Control envs: final success and success AUC per reward scheme next to the
paper's claims about its learning curves. Every score is a mean over seeds with its 95 % bootstrap
interval (``pcrl.analysis.statistics``); "above" and "below" mean that the interval of the
probability of improvement excludes 0.5, "on par" that it does not.

The ``verdicts`` section sets each claim of the paper (:data:`CLAIMS`) against the metrics. A
claim is a few checks, each a rule on the committed numbers: ``reproduced`` when every check
holds, ``partly`` when some do, ``not reproduced`` when none does.
"""

from __future__ import annotations

import argparse
import json
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from pcrl.analysis.statistics import improvement, interval, mean, verdict
from pcrl.analysis.summary import BASELINE, area_under_curve, ci
from pcrl.codebase import ROOT
from pcrl.config import StatisticsConfig
from pcrl.rl.rewards import in_table_order, schemes_for

Json = dict[str, Any]
Stat = dict[str, float]
"""An estimate with its interval: ``{"estimate", "low", "high"}``."""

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
``features``, which only ``reacher_features`` trains (its table is the ``features`` section)."""
CONTROL_ENVS = ("pendulum", "reacher", "halfcheetah")
"""The control envs of §5.2 and Appendix A.5–A.6 whose runs share one table (AntMaze has its own)."""
ENVS = (*PAPER_SUCCESS, *CONTROL_ENVS, "antmaze", "reacher_features")
"""Every env folder of the committed metrics, in the tables' order."""
GRIDWORLD_PRESETS = ("sb3", "ppo2")
"""The PPO arms of ``studies/gridworld_schemes.py`` (``metrics/gridworld_schemes/<arm>/``), the pipeline's first."""
TEXTURE_ENCODERS = {
    "cpc_batch": "`cpc_batch` (in-batch negatives: the paper's InfoNCE)",
    "cpc_walk": "`cpc_walk` (negatives from the window's own walk)",
    "autoencoder": "`autoencoder`",
}
"""The encoders of the texture study (§6.2) in table order, with their row labels."""
KEYS = {"success_rate": "final success", "success_auc": "success AUC"}
"""The two scores of a run, by their summary.json key."""

REPORT_STATISTICS = StatisticsConfig.model_validate(yaml.safe_load((ROOT / "params.yaml").read_text())["statistics"])
"""The intervals of the tables computed here: ``params.yaml``'s ``statistics``, as the aggregate stage's."""


# Reading the metrics ---------------------------------------------------------------------------
def _read(path: Path) -> Json:
    return json.loads(path.read_text())


def _schemes(folder: Path, env: str) -> Json:
    """The per-scheme results of ``env``'s ``summary.json``."""
    return _read(folder / env / "summary.json")["schemes"]


def _present(folder: Path, envs: Iterable[str]) -> list[tuple[str, Json]]:
    """``(env, schemes)`` of every env in ``envs`` that has a ``summary.json``."""
    return [(env, _schemes(folder, env)) for env in envs if (folder / env / "summary.json").exists()]


def _seeds(scheme: Json) -> list[str]:
    """A scheme's seeds as summary.json's keys, in seed order."""
    return sorted(scheme["curves"]["success_rate"], key=int)


def _seed_curves(scheme: Json) -> np.ndarray:
    """``(seeds, evaluations)`` success rates of a scheme's runs."""
    return np.array([scheme["curves"]["success_rate"][seed] for seed in _seeds(scheme)])


def seed_scores(scheme: Json, key: str) -> list[float]:
    """Each seed's final success (``key`` ``success_rate``) or success AUC (``success_auc``).

    Args:
        scheme: one scheme of a summary.json.
        key: a key of :data:`KEYS`.

    Returns:
        One score per seed, in seed order; AUC as the aggregate stage computes it.
    """
    if key == "success_rate":
        return [scheme["per_seed_success"][seed] for seed in _seeds(scheme)]
    steps = np.asarray(scheme["curves"]["timesteps"], dtype=float)
    return [area_under_curve({"timesteps": steps, "success_rate": curve}) for curve in _seed_curves(scheme)]


# Formatting ------------------------------------------------------------------------------------
def _mean(scheme: Json, key: str = "success_rate") -> str:
    """The mean over seeds with its interval: a percentage for success, two decimals for AUC."""
    return ci(scheme["intervals"][key]["mean"], percent=key == "success_rate")


def _fixed(value: float, digits: int = 2) -> str:
    """``value`` to ``digits`` decimals, never ``-0.00``."""
    return f"{round(value, digits) + 0.0:.{digits}f}"


def _signed(value: float) -> str:
    """``value`` to two decimals with its sign, never ``-0.00``."""
    return f"{round(value, 2) + 0.0:+.2f}"


def _corr(value: float | None) -> str:
    return "—" if value is None else f"{value:.2f}"


def _steps(to: Json | None) -> str:
    """Steps to a success level: ``estimate [low, high] (seeds reaching/seeds)``."""
    if to is None or to["steps"] is None:
        return "—" if to is None else f"never (0/{to['seeds']})"
    k = {end: f"{to['steps'][end] / 1000:.0f}k" for end in ("estimate", "low", "high")}
    return f"{k['estimate']} [{k['low']}, {k['high']}] ({to['reached']}/{to['seeds']})"


def _improvement(scheme: Json) -> str:
    """``P(beats sparse)`` on final success / on AUC, with intervals; ``—`` for ``sparse`` itself."""
    better = scheme.get("improvement")
    return "—" if better is None else f"{ci(better['success_rate'])} / {ci(better['success_auc'])}"


def _spread(values: Sequence[float]) -> str:
    """``min / median / max``."""
    return " / ".join(_fixed(v) for v in (min(values), float(np.median(values)), max(values)))


def _table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    """A markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join([*lines, *("| " + " | ".join(row) + " |" for row in rows)])


# The GridWorld tables --------------------------------------------------------------------------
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


def matched_budget(schemes: Json, paper_sparse: float) -> tuple[int, bool]:
    """Where the paper's GridWorld table would have been taken.

    Args:
        schemes: a maze's summary.json ``schemes``.
        paper_sparse: the paper's success without clustering on that maze.

    Returns:
        The index of the first evaluation at which ``sparse``'s mean success over seeds reaches
        ``paper_sparse`` (the last evaluation if it never does), and whether it does.
    """
    sparse = _seed_curves(schemes[BASELINE])
    hit = np.flatnonzero(sparse.mean(axis=0) >= paper_sparse)
    return (int(hit[0]), True) if len(hit) else (sparse.shape[1] - 1, False)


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
        if paper is None or not path.exists():
            continue
        schemes = json.loads(path.read_text())["schemes"]
        at, reached = matched_budget(schemes, paper[0])
        sparse = _seed_curves(schemes[BASELINE])
        budget = f"{schemes[BASELINE]['curves']['timesteps'][at] // 1000}k" + ("" if reached else " (never)")
        for name in in_table_order(schemes):
            s = schemes[name]
            rates = _seed_curves(s)[:, at]
            better = "—" if name == BASELINE else ci(improvement(rates.tolist(), sparse[:, at].tolist(), cfg))
            steps = [_steps(s["steps_to"].get(f"{level:g}")) for level in cfg.success_levels]
            success = ci(interval((rates,), mean, cfg), percent=True)
            lines.append(f"| {env} | {paper[0]:.0%} | {budget} | {name} | {success} | {better} | {' | '.join(steps)} |")
    return "\n".join(lines)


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
            steps = [_steps(s["steps_to"].get(level)) for level in levels]
            per_seed = " / ".join(f"{100 * v:.0f}" for v in seed_scores(s, "success_rate"))
            rows.append([name, scheme, _mean(s), _mean(s, "success_auc"), _improvement(s), *steps, per_seed])
    return _table([*header, "final success per seed (%)"], rows)


def gridworld_runs(folder: Path) -> str:
    """Every maze's schemes with steps to each success level and per-seed final success."""
    return runs_table(_present(folder, PAPER_SUCCESS), "maze")


def gridworld_schemes(folder: Path) -> str:
    """The GridWorld schemes study (``studies/gridworld_schemes.py``): every scheme of every maze
    under each PPO arm, from ``metrics/gridworld_schemes/<arm>/<maze>/summary.json``."""
    base = folder / "gridworld_schemes"
    groups = [
        (f"{maze}, {arm}", schemes)
        for maze in PAPER_SUCCESS
        for arm in GRIDWORLD_PRESETS
        for _, schemes in _present(base / arm, [maze])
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
    data = _read(folder / "gridworld_schemes" / "cluster_entry.json")
    rows = []
    for arm in (a for a in GRIDWORLD_PRESETS if a in data):
        for maze in (m for m in PAPER_SUCCESS if m in data[arm]):
            for scheme in in_table_order(data[arm][maze]):
                total = data[arm][maze][scheme]["total"]
                counts = (f"{total[part]} / {total[whole]}" for part, whole in CLUSTER_ENTRY_COLUMNS.values())
                rows.append([arm, maze, scheme, *counts])
    return _table(["PPO", "maze", "scheme", *CLUSTER_ENTRY_COLUMNS], rows)


# The control tables ----------------------------------------------------------------------------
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


def control_runs(folder: Path) -> str:
    """Pendulum, Reacher and HalfCheetah: every scheme with its intervals, steps and seeds."""
    return runs_table(_present(folder, CONTROL_ENVS))


def _by_seed(values: Mapping[str, Any]) -> list[Any]:
    """The values of a ``{seed: value}`` mapping, in seed order."""
    return [values[seed] for seed in sorted(values, key=int)]


def episode_end_table(folder: Path, env: str = "halfcheetah") -> str:
    """Where the evaluation episodes of ``env`` end (its tracked truth fields, e.g. HalfCheetah's x):
    at the last evaluation (mean over seeds [interval], per seed), and the lowest and highest
    seed's value over the evaluations of the second half of training."""
    schemes = _schemes(folder, env)
    steps = np.asarray(next(iter(schemes.values()))["curves"]["timesteps"])
    late = steps >= steps[-1] / 2
    rows = []
    for name in in_table_order(schemes):
        for field, end in schemes[name].get("at_end", {}).items():
            values = np.array(_by_seed(end["curves"]))[:, late]
            per_seed = " / ".join(f"{v:.1f}" for v in _by_seed(end["per_seed"]))
            rows.append([name, field, ci(end["final"]), per_seed, f"{values.min():.1f} … {values.max():.1f}"])
    header = ["scheme", "truth at episode end", "last evaluation: mean [interval]", "per seed"]
    return _table([*header, "second half of training: lowest … highest"], rows)


RAW_REWARD_COLUMNS = {
    "return_squared_discounted": "γ = {gamma} return of −‖s − s_g‖²",
    "return_distance_discounted": "γ = {gamma} return of −‖s − s_g‖",
    "return_squared": "sum of −‖s − s_g‖²",
}
"""The returns ``studies/halfcheetah_raw.py`` scores a trajectory under, with their headers."""


def raw_reward_table(folder: Path, env: str = "halfcheetah") -> str:
    """``studies/halfcheetah_raw.py``: every trained policy's evaluation episodes scored under the
    raw reward, per scheme and seed (means over the episodes)."""
    data = _read(folder / env / "raw_reward.json")
    returns = [title.format(gamma=data["gamma"]) for title in RAW_REWARD_COLUMNS.values()]
    header = ["scheme", "seed", "reached the goal", "x at the end", "‖v‖² per step", *returns]
    rows = []
    for name in in_table_order(data["schemes"]):
        for seed, r in sorted(data["schemes"][name]["per_seed"].items(), key=lambda item: int(item[0])):
            scores = [f"{r[key]:,.0f}" for key in RAW_REWARD_COLUMNS]
            state = [f"{r['reached']:.0%}", f"{r['end_x']:.1f}", f"{r['mean_velocities']:,.1f}"]
            rows.append([name, seed, *state, *scores])
    return _table(header, rows)


# AntMaze ---------------------------------------------------------------------------------------
def antmaze_runs(folder: Path) -> str:
    """AntMaze's schemes with their intervals, steps and seeds."""
    return runs_table(_present(folder, ["antmaze"]))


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
    far = {name: _corr(distance["bands"][name]["far"]["spearman"]) for name in ("latent", "euclidean")}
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
    collect, cluster = _read(base / "collect.json"), _read(base / "cluster.json")
    params = _read(base / "summary.json")["params"]
    paper = _read(folder / "latent_seeds.json")[env]["paper"][str(params["seed"])]
    collection = f"collection: {collect['trajectories']} walks, {collect['steps']:,} high-level steps"
    regions = f"{cluster['goal_cluster_regions']} ({' / '.join(map(str, cluster['regions']))})"
    rows = [
        *_walker_rows(_read(base / "walker.json"), params["walker"]),
        [f"{collection}; steps in the goal square", f"{collect['goal_visits']:,}"],
        _cpc_row(_read(base / "cpc.json")),
        *_distance_rows(_read(base / "distance.json"), paper, params["seed"]),
        [f"goal's k-means cluster: connected pieces of the maze (k = {cluster['k']}; every cluster)", regions],
    ]
    return _table(["measure", "ours"], rows)


def antmaze_profile(folder: Path, env: str = "antmaze") -> str:
    """The latent distance to the goal state by band of path distance to the goal (``goal.profile``
    of distance.json, the distance figure's third panel)."""
    rows = [
        [f"{b['from']:.1f}–{b['to']:.1f}", f"{b['states']:,}", f"{b['latent_mean']:.2f} ± {b['latent_std']:.2f}"]
        for b in _read(folder / env / "distance.json")["goal"]["profile"]
    ]
    return _table(["path distance to the goal (m)", "collected states", "‖z − z_g‖: mean ± std"], rows)


# §6: features and textures ---------------------------------------------------------------------
def features_runs(folder: Path) -> str:
    """§6.1 on Reacher (``reacher_features``): ``sparse``, ``features``, ``embedding``."""
    return runs_table(_present(folder, ["reacher_features"]), "setup")


def features_inputs(folder: Path, env: str = "reacher_features") -> str:
    """§6.1's controls (``studies/reacher_inputs.py``, ``inputs.json``): the study's own arms, not
    the pipeline's schemes."""
    schemes = _read(folder / env / "inputs.json")["schemes"]
    controls = {name: s for name, s in schemes.items() if name not in _schemes(folder, env)}
    return runs_table([("control", controls)], "setup")


def _texture_row(label: str, e: Json, held: str, train: Sequence[str]) -> list[str]:
    """One encoder of texture.json as a row of :func:`texture_table`."""
    r2, ari, gap, training = e["probe_r2"], e["ari"], e["cross_texture_distance"], e["training"]
    probe = {part: f"{_fixed(r2[part]['cos_theta'])} / {_fixed(r2[part]['sin_theta'])}" for part in (held, "train")}
    families = ", ".join(f"{family} {_fixed(ari['per_family'][family])}" for family in train)
    accuracy = "—"
    if "accuracy_mean" in training:
        times = training["accuracy_mean"] / training["chance_accuracy"]
        accuracy = f"{training['accuracy_mean']:.0%} ({times:.0f}× chance)"
    return [
        label,
        f"{probe[held]} ({probe['train']})",
        _fixed(r2[held]["omega"]),
        f"{_fixed(ari[held])} ({families})",
        f"{_fixed(gap[held])} ({_fixed(gap['train'])})",
        accuracy,
    ]


def texture_table(folder: Path, env: str = "pendulum") -> str:
    """§6.2: per encoder, how well a linear probe reads the angle on the held-out background, how
    the k-means clusters of a training background and the held-out one agree (ARI), how far a
    state's embeddings over two backgrounds lie apart relative to two states', and CPC's accuracy."""
    data = _read(folder / env / "texture" / "texture.json")
    held = data["held_out"]
    header = [
        "encoder",
        f"R² cos θ / sin θ on {held} (training families)",
        f"R² ω on {held}",
        f"ARI training family ↔ {held}",
        f"cross-texture distance, {held} (training families)",
        "CPC top-1 accuracy",
    ]
    encoders = [(label, data[name]) for name, label in TEXTURE_ENCODERS.items() if name in data]
    rows = [_texture_row(label, encoder, held, data["train"]) for label, encoder in encoders]
    return _table(header, rows)


# Latent geometry -------------------------------------------------------------------------------
LATENT_HEADER = (
    "maze",
    "embedding",
    "Spearman latent (min / median / max)",
    "Euclidean",
    "far third latent",
    "far third Euclidean",
    "worst seed: latent − Euclidean (all / far)",
    "order latent",
    "goal cluster regions (max)",
)


def _latent_row(env: str, preset: str, runs: Sequence[Json]) -> list[str]:
    """One env and preset of the latent-seeds study: spreads over its seeds, the worst seed's gap."""
    sides = ("latent", "euclidean")
    pick = {key: {side: [r[key][side] for r in runs] for side in sides} for key in ("spearman", "far_spearman")}
    gap = {key: _signed(min(np.subtract(pick[key]["latent"], pick[key]["euclidean"]))) for key in pick}
    return [
        env,
        preset,
        *(_spread(pick[key][side]) for key in pick for side in sides),
        f"{gap['spearman']} / {gap['far_spearman']}",
        _spread([r["order"]["latent"] for r in runs]),
        str(max(r["goal_cluster_regions"] for r in runs)),
    ]


def latent_table(results: Json, envs: Iterable[str]) -> str:
    """The distance check over seeds (``studies/latent_seeds.py``): per env and embedding preset,
    min / median / max over seeds of latent and Euclidean Spearman, all pairs and the far third,
    the worst seed's gap, the order share, and the most pieces the goal's cluster came in.

    Args:
        results: ``{env: {preset: {seed: {"spearman", "far_spearman", "order", "goal_cluster_regions"}}}}``.
        envs: the envs to show, in order (those missing from ``results`` are left out).
    """
    rows = [
        _latent_row(env, preset, list(seeds.values()))
        for env in envs
        if env in results
        for preset, seeds in results[env].items()
    ]
    return _table(LATENT_HEADER, rows)


def latent_mazes(folder: Path) -> str:
    """The GridWorld mazes over five seeds, our embedding (``default``) and the paper's."""
    return latent_table(_read(folder / "latent_seeds.json"), PAPER_SUCCESS)


def latent_variants(folder: Path) -> str:
    """The variants of the paper's embedding tried first (``latent_variants.json``)."""
    return latent_table(_read(folder / "latent_variants.json"), PAPER_SUCCESS)


def latent_antmaze(folder: Path) -> str:
    """AntMaze over five seeds of CPC and its head, ours (``default``) and the paper's."""
    return latent_table(_read(folder / "latent_seeds.json"), ["antmaze"])


def cpc_table(folder: Path) -> str:
    """CPC per env: its gradient steps, its final top-1 accuracy against chance and the ``train_cpc``
    quality gate (``cpc.min_accuracy_ratio``)."""
    rows = []
    for env in (e for e in ENVS if (folder / e / "cpc.json").exists()):
        cpc, params = _read(folder / env / "cpc.json"), _read(folder / env / "summary.json")["params"]["cpc"]
        accuracy, chance = cpc["accuracy_mean"], cpc["chance_accuracy"]
        gate = f"{params['min_accuracy_ratio']:g}×"
        rows.append([env, f"{cpc['steps']:,}", f"{accuracy:.2f}", f"{chance:.3f}", f"{accuracy / chance:.1f}×", gate])
    header = ["env", "gradient steps", "top-1 accuracy (mean over k)", "chance", "accuracy / chance", "gate"]
    return _table(header, rows)


# Verdicts --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Check:
    """One part of a claim that the metrics can bear out.

    Attributes:
        says: what holds when the check passes, e.g. ``embedding above hand (success AUC)``.
        holds: whether it does, from the metrics folder.
    """

    says: str
    holds: Callable[[Path], bool]


@dataclass(frozen=True)
class Claim:
    """A claim of the paper set against our metrics.

    Attributes:
        where: the paper's section, e.g. ``§5.2``.
        says: the claim, in the paper's terms.
        env: the env (or envs) it is about.
        headline: our numbers behind it, with intervals, from the metrics folder.
        checks: the rules that decide the verdict (:func:`judge`).
    """

    where: str
    says: str
    env: str
    headline: Callable[[Path], str]
    checks: tuple[Check, ...]


def judge(held: Sequence[bool]) -> str:
    """``reproduced`` when every check holds, ``partly`` when some do, ``not reproduced`` when none."""
    return "reproduced" if all(held) else "partly" if any(held) else "not reproduced"


def _relation(p: Stat) -> str:
    """``better``, ``worse`` or ``within noise``: where the interval of ``p`` lies against 0.5."""
    return verdict(p["low"], p["high"])


def beats(folder: Path, env: str, a: str, b: str, key: str) -> Stat:
    """The probability that a run of scheme ``a`` scores above a run of ``b`` on ``key``.

    Against ``sparse`` it is the aggregate stage's own (summary.json); otherwise it is computed here
    from the seeds' scores, with :data:`REPORT_STATISTICS`.
    """
    schemes = _schemes(folder, env)
    if b == BASELINE and schemes[a].get("improvement"):
        return schemes[a]["improvement"][key]
    return improvement(seed_scores(schemes[a], key), seed_scores(schemes[b], key), REPORT_STATISTICS)


RELATION_WORDS = {"better": "above", "worse": "below", "within noise": "on par with"}


def compare(relation: str, env: str, a: str, b: str, key: str) -> Check:
    """A check that scheme ``a`` is ``relation`` (``better``, ``worse``, ``within noise``) to ``b``."""

    def holds(folder: Path) -> bool:
        return _relation(beats(folder, env, a, b, key)) == relation

    return Check(f"{a} {RELATION_WORDS[relation]} {b} ({KEYS[key]})", holds)


def matched_beats(folder: Path, maze: str, scheme: str = "cluster") -> Stat:
    """P(a run of ``scheme`` beats a sparse run) where sparse reaches the paper's sparse figure."""
    schemes = _schemes(folder, maze)
    paper = PAPER_SUCCESS[maze]
    if paper is None:
        raise ValueError(f"{maze} is not in the paper's table")
    at, _ = matched_budget(schemes, paper[0])
    rates = (_seed_curves(schemes[name])[:, at].tolist() for name in (scheme, BASELINE))
    return improvement(*rates, REPORT_STATISTICS)


def success_at(folder: Path, env: str, scheme: str, steps: int) -> Stat:
    """Mean success over seeds at the first evaluation at or after ``steps`` (the last one if
    training is shorter), with its interval."""
    s = _schemes(folder, env)[scheme]
    after = np.flatnonzero(np.asarray(s["curves"]["timesteps"]) >= steps)
    at = int(after[0]) if len(after) else -1
    return interval((_seed_curves(s)[:, at],), mean, REPORT_STATISTICS)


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
    late = _seed_curves(scheme)[:, steps >= steps[-1] / 2]
    return np.abs(np.diff(late, axis=1)).mean(axis=1).tolist()


def steadier(env: str, a: str, b: str) -> Check:
    """A check that ``a``'s runs change less between evaluations than ``b``'s (:func:`unsteadiness`),
    by the interval of the probability of improvement."""

    def holds(folder: Path) -> bool:
        schemes = _schemes(folder, env)
        calmer = [-v for v in unsteadiness(schemes[a])], [-v for v in unsteadiness(schemes[b])]
        return _relation(improvement(*calmer, REPORT_STATISTICS)) == "better"

    return Check(f"{a} steadier than {b} (late training)", holds)


def scores_line(folder: Path, env: str, schemes: Sequence[str], key: str) -> str:
    """``<score>: <scheme> <mean [interval]>, …`` for ``schemes`` of ``env``."""
    results = _schemes(folder, env)
    return f"{KEYS[key]}: " + ", ".join(f"{name} {_mean(results[name], key)}" for name in schemes)


def texture_number(folder: Path, encoder: str, measure: str) -> float:
    """A number of the texture study (Pendulum) on the held-out background: ``r2``, the probe's mean
    R² of cos θ and sin θ, or ``distance``, the cross-texture distance."""
    data = _read(folder / "pendulum" / "texture" / "texture.json")
    held, e = data["held_out"], data[encoder]
    if measure == "r2":
        return float(np.mean([e["probe_r2"][held][k] for k in ("cos_theta", "sin_theta")]))
    return float(e["cross_texture_distance"][held])


def latent_gap(folder: Path, maze: str, preset: str = "paper") -> float:
    """The smallest latent − Euclidean Spearman over the seeds of ``preset`` on ``maze``."""
    runs = _read(folder / "latent_seeds.json")[maze][preset].values()
    return min(r["spearman"]["latent"] - r["spearman"]["euclidean"] for r in runs)


def _gridworld_claim(maze: str, paper: tuple[float, float]) -> Claim:
    """§5.1's table on one maze: ``cluster`` above ``sparse``, at the end and at the matched budget."""

    def at_budget(folder: Path) -> bool:
        return _relation(matched_beats(folder, maze)) == "better"

    return Claim(
        "§5.1, Table 1",
        f"clustering lifts success {paper[0]:.0%} → {paper[1]:.0%}",
        maze,
        lambda folder: scores_line(folder, maze, ("cluster", BASELINE), "success_rate"),
        (
            compare("better", maze, "cluster", BASELINE, "success_rate"),
            Check("cluster above sparse where sparse reaches the paper's sparse figure", at_budget),
        ),
    )


def _latent_check(maze: str) -> Check:
    return Check(f"{maze}: latent above Euclidean on every seed", lambda folder: latent_gap(folder, maze) > 0)


def _latent_claim() -> Claim:
    """§5's global structure: the paper's embedding above Euclidean on every seed of every maze."""

    def headline(folder: Path) -> str:
        gaps = ", ".join(f"{maze} {_signed(latent_gap(folder, maze))}" for maze in PAPER_SUCCESS)
        return f"paper's CPC, worst seed, Spearman latent − Euclidean: {gaps}"

    claim = "predictive coding understands the global structure of any maze"
    return Claim("§5", claim, "GridWorld mazes", headline, tuple(_latent_check(maze) for maze in PAPER_SUCCESS))


def _control_claim(where: str, env: str, shown: Sequence[str], key: str, checks: tuple[Check, ...]) -> Claim:
    """A claim about ``env``'s learning curves, headlined by ``key`` of the schemes ``shown``."""
    return Claim(where, PAPER_CLAIMS[env], env, lambda folder: scores_line(folder, env, shown, key), checks)


def _reacher_claim() -> Claim:
    """Appendix A.6: near-perfect by 750k steps (the paper's number), steadier than ``hand``."""

    def headline(folder: Path) -> str:
        at = ci(success_at(folder, "reacher", "embedding", 750_000), percent=True)
        return f"embedding at 750k: {at}; " + scores_line(folder, "reacher", ("embedding", "hand"), "success_rate")

    checks = (near_perfect("reacher", "embedding", 750_000), steadier("reacher", "embedding", "hand"))
    return Claim("A.6", PAPER_CLAIMS["reacher"], "reacher", headline, checks)


def _antmaze_claim() -> Claim:
    """§5.2: ``embedding`` above ``sparse`` and on par with ``hand``, where the runs end and how fast."""

    def headline(folder: Path) -> str:
        return "; ".join(scores_line(folder, "antmaze", ("embedding", "hand"), key) for key in KEYS)

    checks = (
        compare("better", "antmaze", "embedding", BASELINE, "success_rate"),
        compare("within noise", "antmaze", "embedding", "hand", "success_rate"),
        compare("within noise", "antmaze", "embedding", "hand", "success_auc"),
    )
    return Claim("§5.2", PAPER_CLAIMS["antmaze"], "antmaze", headline, checks)


def _texture_claim() -> Claim:
    """§6.2, with the paper's in-batch negatives: CPC reads the angle on the unseen background better
    than the autoencoder, and its embeddings move less with the background."""

    def headline(folder: Path) -> str:
        r2 = {name: _fixed(texture_number(folder, name, "r2")) for name in TEXTURE_ENCODERS}
        return (
            f"probe R² on the unseen background: CPC {r2['cpc_batch']}, autoencoder {r2['autoencoder']}, "
            f"CPC with walk negatives {r2['cpc_walk']} (one run each)"
        )

    def reads_angle(folder: Path) -> bool:
        return texture_number(folder, "cpc_batch", "r2") > texture_number(folder, "autoencoder", "r2")

    def ignores_background(folder: Path) -> bool:
        return texture_number(folder, "cpc_batch", "distance") < texture_number(folder, "autoencoder", "distance")

    checks = (
        Check("CPC's probe R² above the autoencoder's", reads_angle),
        Check("CPC's cross-texture distance below the autoencoder's", ignores_background),
    )
    return Claim("§6.2", "CPC ignores the background, an autoencoder does not", "pendulum frames", headline, checks)


CLAIMS: tuple[Claim, ...] = (
    *(_gridworld_claim(maze, paper) for maze, paper in PAPER_SUCCESS.items() if paper is not None),
    _latent_claim(),
    _control_claim(
        "§5.2",
        "pendulum",
        ("embedding", "hand", BASELINE),
        "success_auc",
        (
            compare("better", "pendulum", "embedding", BASELINE, "success_auc"),
            compare("better", "pendulum", "embedding", "hand", "success_auc"),
            compare("worse", "pendulum", "raw", "embedding", "success_rate"),
        ),
    ),
    _reacher_claim(),
    _control_claim(
        "A.5",
        "halfcheetah",
        ("embedding", "hand", "raw"),
        "success_rate",
        (
            compare("within noise", "halfcheetah", "embedding", "hand", "success_rate"),
            compare("within noise", "halfcheetah", "embedding", "hand", "success_auc"),
            compare("within noise", "halfcheetah", "raw", "hand", "success_rate"),
        ),
    ),
    _antmaze_claim(),
    Claim(
        "§6.1",
        "CPC as features: insignificant gain; CPC as reward: the best",
        "reacher_features",
        lambda folder: scores_line(folder, "reacher_features", ("features", "embedding", BASELINE), "success_auc"),
        (
            compare("within noise", "reacher_features", "features", BASELINE, "success_auc"),
            compare("better", "reacher_features", "embedding", "features", "success_auc"),
        ),
    ),
    _texture_claim(),
)
"""The paper's claims, one verdict row each (the ``verdicts`` section)."""


def _claim_row(claim: Claim, folder: Path) -> list[str]:
    """A claim's row of the verdict table; ``not run`` when its metrics are missing."""
    try:
        held = [check.holds(folder) for check in claim.checks]
        headline = claim.headline(folder)
    except FileNotFoundError as err:
        return [claim.where, claim.says, claim.env, "not run", f"`{err.filename}` missing", ""]
    marks = " · ".join(f"{'✓' if ok else '✗'} {check.says}" for check, ok in zip(claim.checks, held))
    return [claim.where, claim.says, claim.env, f"**{judge(held)}**", headline, marks]


def verdict_table(folder: Path, claims: Sequence[Claim] = CLAIMS) -> str:
    """One row per claim of the paper: our verdict, the numbers behind it and the checks that decide it."""
    header = ["paper", "claim", "env", "verdict", "ours: headline [95 % interval]", "checks (✓ holds, ✗ does not)"]
    return _table(header, (_claim_row(claim, folder) for claim in claims))


# Sections and markers --------------------------------------------------------------------------
SECTIONS: dict[str, Callable[[Path], str]] = {
    "verdicts": verdict_table,
    "gridworld": results_table,
    "matched_budget": matched_budget_table,
    "gridworld_runs": gridworld_runs,
    "gridworld_schemes": gridworld_schemes,
    "cluster_entry": cluster_entry_table,
    "control": control_table,
    "control_runs": control_runs,
    "halfcheetah_end": episode_end_table,
    "halfcheetah_raw": raw_reward_table,
    "antmaze": antmaze_runs,
    "antmaze_measures": antmaze_measures,
    "antmaze_profile": antmaze_profile,
    "features": features_runs,
    "features_inputs": features_inputs,
    "textures": texture_table,
    "latent": latent_mazes,
    "latent_variants": latent_variants,
    "latent_antmaze": latent_antmaze,
    "cpc": cpc_table,
}
"""Every table the report prints, by the name its markers use."""

BLOCK = re.compile(r"^<!-- report:(?P<name>[\w-]+) -->\n(?P<body>.*?)^<!-- /report:(?P=name) -->$", re.S | re.M)
"""A section in a markdown file: each marker on a line of its own."""
OPENING = re.compile(r"^<!-- report:(?P<name>[\w-]+) -->$", re.M)
DOC_FILES = ("README.md", "docs/*.md")
"""The files ``--write`` and ``--check`` read when given none (globs, from the working directory)."""


def section(name: str, folder: Path) -> str:
    """Section ``name`` from the metrics in ``folder``; a note instead when a file it reads is missing."""
    try:
        return SECTIONS[name](folder)
    except FileNotFoundError as err:
        return f"_Not run: `{err.filename}` is missing._"


def render(folder: Path, names: Iterable[str] | None = None) -> dict[str, str]:
    """The sections ``names`` (every one by default) as the report prints them."""
    return {name: section(name, folder) for name in (SECTIONS if names is None else names)}


def block(name: str, body: str) -> str:
    """Section ``name`` between its markers, as a markdown file holds it."""
    return f"<!-- report:{name} -->\n{body}\n<!-- /report:{name} -->"


def fill(text: str, sections: Mapping[str, str]) -> str:
    """``text`` with every section between markers replaced by ``sections[name]`` (unknown ones kept)."""
    return BLOCK.sub(lambda m: block(m["name"], sections[m["name"]]) if m["name"] in sections else m[0], text)


def problems(path: Path, text: str, sections: Mapping[str, str]) -> list[str]:
    """One line per section of ``text`` (the contents of ``path``) that is not what the report
    prints: stale, not a section of the report, or without its closing marker."""
    lines, closed = [], set()
    for m in BLOCK.finditer(text):
        closed.add(m.start())
        if m["name"] not in sections:
            lines.append(f"{path}: section {m['name']}: not a report section (known: {', '.join(SECTIONS)})")
        elif m["body"] != sections[m["name"]] + "\n":
            lines.append(f"{path}: section {m['name']} is stale")
    lines += [
        f"{path}: section {m['name']}: no closing marker <!-- /report:{m['name']} -->"
        for m in OPENING.finditer(text)
        if m.start() not in closed
    ]
    return lines


def _wanted(texts: Iterable[str]) -> list[str]:
    """The report's sections that ``texts`` hold between markers."""
    return sorted({m["name"] for text in texts for m in BLOCK.finditer(text) if m["name"] in SECTIONS})


def check(paths: Sequence[Path], folder: Path) -> list[str]:
    """One line per stale, unknown or unclosed section in ``paths`` (empty when all are current).

    Args:
        paths: markdown files with sections between markers.
        folder: the metrics folder the report reads.
    """
    texts = {path: path.read_text() for path in paths}
    sections = render(folder, _wanted(texts.values()))
    return [line for path, text in texts.items() for line in problems(path, text, sections)]


def write(paths: Sequence[Path], folder: Path) -> list[Path]:
    """Fills every section between markers in ``paths``; returns the files that changed."""
    texts = {path: path.read_text() for path in paths}
    sections = render(folder, _wanted(texts.values()))
    changed = [path for path, text in texts.items() if fill(text, sections) != text]
    for path in changed:
        path.write_text(fill(texts[path], sections))
    return changed


def doc_files(names: Sequence[str], root: Path = Path()) -> list[Path]:
    """``names`` as paths, or README.md and docs/*.md under ``root`` when there are none."""
    if names:
        return [Path(name) for name in names]
    return [path for pattern in DOC_FILES for path in sorted(root.glob(pattern))]


def main(argv: Sequence[str] | None = None) -> None:
    """The command line (module docstring); exits 1 when ``--write`` or ``--check`` leaves a problem."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--metrics", default="metrics", help="folder with one subfolder per env")
    p.add_argument("--section", action="append", choices=list(SECTIONS), help="print only this section (repeatable)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--write", nargs="*", metavar="FILE", help="fill the sections between markers in FILE")
    mode.add_argument("--check", nargs="*", metavar="FILE", help="exit 1 if a section in FILE is stale")
    args = p.parse_args(argv)
    folder = Path(args.metrics)
    if args.write is not None:
        for path in write(doc_files(args.write), folder):
            print(f"wrote {path}")
    if args.write is not None or args.check is not None:
        lines = check(doc_files(args.write if args.write is not None else args.check), folder)
        if lines:
            print("\n".join(lines))
            raise SystemExit(1)
        return
    if args.section:
        print(*render(folder, args.section).values(), sep="\n\n")
        return
    print(*(f"## {name}\n\n{block(name, body)}\n" for name, body in render(folder).items()), sep="\n")


if __name__ == "__main__":
    main()
