"""The online table: the schemes whose encoder is learnt from the run's own episodes
(``embedding_online``, ``potential_online``) against their offline counterparts and ``sparse``, with
what each run costs.

Fair accounting: a run's environment steps are PPO's plus, for a scheme that reads what the
random walks made (the CPC encoder, its clusters, or on a control kind the walks themselves), the
collection's ``collect.trajectories × collect.steps``, in the agent's steps as PPO counts them. An
online run starts from nothing, so it pays PPO's steps only. AntMaze's walker drives every scheme,
online or not, so its training is in no column. Wall time per run comes from the side-by-side
bench (``bench/online_overhead.py --out``, both arms at once, one per core), not from the pipeline,
whose runs share the cores with whatever else runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pcrl.analysis.statistics import improvement
from pcrl.analysis.summary import BASELINE, ci
from pcrl.config import StatisticsConfig
from pcrl.errors import DataError
from pcrl.reporting.formatting import beats_sparse, scheme_mean, table
from pcrl.reporting.summaries import KEYS, REPORT_STATISTICS, Json, read_json, seed_scores
from pcrl.reporting.tables.shaping import far_third
from pcrl.rl.diagnostics import read_diagnostics
from pcrl.rl.rewards import NEEDS_CLUSTERS, NEEDS_CPC, NEEDS_ONLINE, in_table_order, reads_walks

OFFLINE = {"embedding_online": "embedding", "potential_online": "potential"}
"""Each online scheme's offline counterpart: the same reward from the collected walks' encoder."""
WALL = Path("bench") / "online_overhead.json"
"""The bench's measured wall times per env (``bench/online_overhead.py --out``), beside ``metrics/``."""


def environment_steps(summary: Json, scheme: str) -> int:
    """PPO's steps of a run, plus the collection's for a scheme that reads what the walks made."""
    params = summary["params"]
    walks = scheme in NEEDS_CPC | NEEDS_CLUSTERS or reads_walks(scheme, params["kind"])
    collect = params["collect"]["trajectories"] * params["collect"]["steps"] if walks else 0
    return params["ppo"]["timesteps"] + collect


def gate_steps(folder: Path, env: str, scheme: Json, name: str) -> list[float | None]:
    """Per seed, the step of the first PPO update logged with the gate open (None: never opened),
    from each run's diagnostics (``metrics/<env>/ppo/seed<k>/<scheme>_diagnostics.tsv``)."""
    opened = []
    for seed in sorted(scheme["per_seed_success"], key=int):
        path = folder / env / "ppo" / f"seed{seed}" / f"{name}_diagnostics.tsv"
        rows = read_diagnostics(path)
        if "online_gate" not in rows[0]:
            raise DataError(f"{path}: no online gate column to read; run train_ppo again")
        opened.append(next((float(r["timesteps"]) for r in rows if r["online_gate"] == 1.0), None))
    return opened


def gate_cell(opened: list[float | None]) -> str:
    """``median step (opened/seeds)`` over the seeds whose gate opened, ``never (0/n)`` if none did."""
    steps = [s for s in opened if s is not None]
    if not steps:
        return f"never (0/{len(opened)})"
    return f"{np.median(steps) / 1000:.0f}k ({len(steps)}/{len(opened)})"


def wall_cell(walls: Json, summary: Json, name: str) -> str:
    """The bench's mean wall time of a run of ``name`` on the summary's env, or ``—`` where the bench
    did not run it, or ran it at another PPO budget or with another online block than the runs'."""
    bench, params = walls.get(summary["env"], {}), summary["params"]
    same = bench.get("timesteps") == params["ppo"]["timesteps"] and bench.get("online") == params["online"]
    seconds = bench.get("seconds", {}).get(name) if same else None
    return "—" if seconds is None else f"{seconds:.0f} s"


def beats_offline(online: Json, offline: Json | None, cfg: StatisticsConfig) -> str:
    """P(an online run beats an offline run) on final success / on AUC, with intervals."""
    if offline is None:
        return "—"
    return " / ".join(ci(improvement(seed_scores(online, key), seed_scores(offline, key), cfg)) for key in KEYS)


def online_table(folder: Path, cfg: StatisticsConfig = REPORT_STATISTICS) -> str:
    """Per env with an online scheme: ``sparse``, each online scheme and its offline counterpart;
    final success, the far third's (mazes), AUC, P(beats sparse), P(the online run beats the offline
    one), environment steps per run with the walks, the bench's wall time per run, and the step at
    which the gate opened."""
    walls = read_json(folder.parent / WALL) if (folder.parent / WALL).is_file() else {}
    rows = []
    for path in sorted(folder.glob("*/summary.json")):
        summary = read_json(path)
        schemes, env = summary["schemes"], path.parent.name
        online = NEEDS_ONLINE & set(schemes)
        if not online:
            continue
        shown = {BASELINE} | online | {OFFLINE[s] for s in online}
        label = f"{env} ({len(summary['seeds'])} seeds)"
        for name in in_table_order(n for n in schemes if n in shown):
            s = schemes[name]
            versus = beats_offline(s, schemes.get(OFFLINE[name]), cfg) if name in online else "—"
            gate = gate_cell(gate_steps(folder, env, s, name)) if name in online else "—"
            beats = "—" if name == BASELINE else beats_sparse(s)
            steps = f"{environment_steps(summary, name) / 1000:,.0f}k"
            far = far_third(s)[0]
            rows.append([label, name, scheme_mean(s), far, scheme_mean(s, "success_auc"), beats, versus, steps,
                         wall_cell(walls, summary, name), gate])  # fmt: skip
            label = ""
    header = ["env", "scheme", "final success", "far third", "success AUC", "P(beats sparse): final / AUC",
              "P(online beats offline): final / AUC", "env steps per run (walks + PPO)", "wall per run (bench)",
              "gate opened at (seeds)"]  # fmt: skip
    return table(header, rows) if rows else "_No env has run an online scheme yet._"
