"""The shaping table: potential-based shaping from the learned distance (``potential``) against the
dense ``embedding`` reward and ``sparse``, with the ceiling (``oracle``: Φ from the true distance),
on every env that ran them; on the mazes also the far third of the starts (``pcrl.rl.evaluation``)."""

from __future__ import annotations

from pathlib import Path

from pcrl.analysis.summary import BASELINE, ci
from pcrl.reporting.formatting import beats_sparse, scheme_mean, table
from pcrl.reporting.summaries import Json, read_json
from pcrl.rl.rewards import in_table_order

SHAPED = ("potential", "oracle")
"""An env with either of these schemes gets rows in the table."""
MAZES_FIRST = ("serpentine", "umaze_far", "four_rooms_far")
"""The mazes sparse PPO cannot solve lead the table; the other envs follow in name order."""


def _envs(folder: Path) -> list[tuple[str, Json]]:
    found = {}
    for path in sorted(folder.glob("*/summary.json")):
        summary = read_json(path)
        if set(SHAPED) & set(summary["schemes"]):
            found[path.parent.name] = summary
    return sorted(found.items(), key=lambda item: (0, MAZES_FIRST.index(item[0])) if item[0] in MAZES_FIRST
                  else (1, item[0]))  # fmt: skip


def far_third(scheme: Json) -> tuple[str, str]:
    """The far third's final success and P(beats sparse) on it; ``—`` without start bands."""
    far = scheme.get("by_start", {}).get("far")
    if far is None:
        return "—", "—"
    better = far["improvement"]
    return ci(far["success_rate"]["mean"], percent=True), "—" if better is None else ci(better["success_rate"])


def _gap(scheme: Json, oracle: Json | None) -> str:
    """The oracle's mean final success less this scheme's, in points."""
    if oracle is None:
        return "—"
    return f"{(oracle['success_rate']['mean'] - scheme['success_rate']['mean']) * 100:+.0f}"


def shaping_table(folder: Path) -> str:
    """One row per env and scheme: the policy's input, final success, final success from the far third
    of the starts, success AUC, P(a run beats a sparse run) on final success, AUC and the far third,
    and the oracle's lead in final success; every number with its 95 % bootstrap interval over seeds."""
    rows = []
    for env, summary in _envs(folder):
        ppo, task = summary["params"]["ppo"], summary["params"]["task"]
        setting = f"{ppo['input']}, {task.get('spawn', 'all')} starts" if "spawn" in task else ppo["input"]
        schemes = summary["schemes"]
        oracle = schemes.get("oracle")
        label = f"{env} ({len(summary['seeds'])} seeds, {ppo['timesteps'] // 1000}k steps)"
        for name in in_table_order(schemes):
            s = schemes[name]
            far, far_better = far_third(s)
            beats = "—" if name == BASELINE else beats_sparse(s)
            rows.append([label, setting, name, scheme_mean(s), far, scheme_mean(s, "success_auc"), beats, far_better,
                         _gap(s, oracle) if name != "oracle" else "—"])  # fmt: skip
            label, setting = "", ""
    header = ["env", "input, starts", "scheme", "final success", "far third: final success", "success AUC",
              "P(beats sparse): final / AUC", "far third", "oracle − scheme (points)"]  # fmt: skip
    return table(header, rows) if rows else "_No env has run the potential or oracle scheme yet._"
