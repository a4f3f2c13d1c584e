"""The control tables: Pendulum, Reacher and HalfCheetah next to the paper's claims about their
learning curves (§5.2, Appendix A.5–A.6), every run, and HalfCheetah's episode ends and raw reward
(``studies/halfcheetah_raw.py``)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from pcrl.analysis.summary import ci
from pcrl.reporting.formatting import scheme_mean, table
from pcrl.reporting.paper import PAPER_CLAIMS
from pcrl.reporting.summaries import Json, present, read_json, read_schemes
from pcrl.reporting.tables.runs import runs_table
from pcrl.rl.rewards import NEEDS_ONLINE, in_table_order, schemes_for

CONTROL_SCHEMES = tuple(s for s in schemes_for("pendulum") if s != "features" and s not in NEEDS_ONLINE)
"""The control tables' columns: the schemes of a control env, from the registry; not §6.1's
``features``, which only ``reacher_features`` trains (its table is the ``features`` section), nor
the online schemes, whose comparison with these must count the steps of the walks these learn
from (a table of their own)."""
CONTROL_ENVS = ("pendulum", "reacher", "halfcheetah")
"""The control envs of §5.2 and Appendix A.5–A.6 whose runs share one table (AntMaze has its own)."""


def _control_row(env: str, claim: str, summary: Json, distance: Json) -> str:
    """One env's row of :func:`control_table`."""
    cells = [
        f"{scheme_mean(s)} ({s['success_auc']['mean']:.2f})" if (s := summary["schemes"].get(k)) else "—"
        for k in CONTROL_SCHEMES
    ]
    steps = summary["params"]["ppo"]["timesteps"]
    return (
        f"| {env} | {claim} | {steps // 1000}k | " + " | ".join(cells)
        + f" | {distance['latent']['spearman']:.2f} / {distance['euclidean']['spearman']:.2f} |"
    )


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
        lines.append(_control_row(env, claim, read_json(summary_path), read_json(distance_path)))
    return "\n".join(lines)


def control_runs(folder: Path) -> str:
    """Pendulum, Reacher and HalfCheetah: every scheme with its intervals, steps and seeds."""
    return runs_table(present(folder, CONTROL_ENVS))


def _by_seed(values: Mapping[str, Any]) -> list[Any]:
    """The values of a ``{seed: value}`` mapping, in seed order."""
    return [values[seed] for seed in sorted(values, key=int)]


def episode_end_table(folder: Path, env: str = "halfcheetah") -> str:
    """Where the evaluation episodes of ``env`` end (its tracked truth fields, e.g. HalfCheetah's x):
    at the last evaluation (mean over seeds [interval], per seed), and the lowest and highest
    seed's value over the evaluations of the second half of training."""
    schemes = read_schemes(folder, env)
    steps = np.asarray(next(iter(schemes.values()))["curves"]["timesteps"])
    late = steps >= steps[-1] / 2
    rows = []
    for name in in_table_order(schemes):
        for field, end in schemes[name].get("at_end", {}).items():
            values = np.array(_by_seed(end["curves"]))[:, late]
            per_seed = " / ".join(f"{v:.1f}" for v in _by_seed(end["per_seed"]))
            rows.append([name, field, ci(end["final"]), per_seed, f"{values.min():.1f} … {values.max():.1f}"])
    header = ["scheme", "truth at episode end", "last evaluation: mean [interval]", "per seed"]
    return table([*header, "second half of training: lowest … highest"], rows)


RAW_REWARD_COLUMNS = {
    "return_squared_discounted": "γ = {gamma} return of −‖s − s_g‖²",
    "return_distance_discounted": "γ = {gamma} return of −‖s − s_g‖",
    "return_squared": "sum of −‖s − s_g‖²",
}
"""The returns ``studies/halfcheetah_raw.py`` scores a trajectory under, with their headers."""


def raw_reward_table(folder: Path, env: str = "halfcheetah") -> str:
    """``studies/halfcheetah_raw.py``: every trained policy's evaluation episodes scored under the
    raw reward, per scheme and seed (means over the episodes)."""
    data = read_json(folder / env / "raw_reward.json")
    returns = [title.format(gamma=data["gamma"]) for title in RAW_REWARD_COLUMNS.values()]
    header = ["scheme", "seed", "reached the goal", "x at the end", "‖v‖² per step", *returns]
    rows = []
    for name in in_table_order(data["schemes"]):
        for seed, r in sorted(data["schemes"][name]["per_seed"].items(), key=lambda item: int(item[0])):
            scores = [f"{r[key]:,.0f}" for key in RAW_REWARD_COLUMNS]
            state = [f"{r['reached']:.0%}", f"{r['end_x']:.1f}", f"{r['mean_velocities']:,.1f}"]
            rows.append([name, seed, *state, *scores])
    return table(header, rows)
