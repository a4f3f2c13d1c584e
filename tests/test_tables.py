"""The results tables (``pcrl.reporting.tables``): every maze, env and scheme in its row, missing
metrics marked, scores with their intervals, matched budgets and spreads over seeds."""

import json

import numpy as np
import pytest

from pcrl.reporting.tables.control import control_table
from pcrl.reporting.tables.gridworld import matched_budget_table, results_table
from pcrl.reporting.tables.latent import latent_reading, latent_table
from pcrl.reporting.tables.runs import runs_table


def test_table_reads_every_maze_and_marks_missing_ones(tmp_path):
    (tmp_path / "umaze").mkdir()
    stat = {"mean": 0.5, "std": 0.25}
    mean = {"mean": {"estimate": 0.5, "low": 0.25, "high": 0.75}}
    p = {"estimate": 0.5, "low": 0.2, "high": 0.8}
    scheme = {"success_rate": stat, "success_auc": stat, "intervals": {"success_rate": mean, "success_auc": mean}}
    cluster = scheme | {"improvement": {"success_rate": p, "success_auc": p}}
    (tmp_path / "umaze" / "summary.json").write_text(json.dumps({"schemes": {"sparse": scheme, "cluster": cluster}}))
    fit = {"spearman": 0.8, "pearson": 0.7}
    bands = {"latent": {"far": {"spearman": 0.6}}, "euclidean": {"far": {"spearman": None}}}  # None: too few pairs
    (tmp_path / "umaze" / "distance.json").write_text(json.dumps({"latent": fit, "euclidean": fit, "bands": bands}))
    table = results_table(tmp_path)
    lines = table.splitlines()
    row = lines.index(next(line for line in lines if line.startswith("| umaze")))
    scores = "50% [25%, 75%] | 0.50 [0.25, 0.75]"
    assert lines[row] == f"| umaze | observation | 61% → 98% | sparse | {scores} | — | 0.80 / 0.80 | 0.60 / — |"
    assert lines[row + 1] == f"|  |  |  | cluster | {scores} | 0.50 [0.20, 0.80] / 0.50 [0.20, 0.80] |  |  |"
    assert "| four_rooms | | 71% → 98% | not run |" in table
    assert "| serpentine | | — | not run |" in table  # our own maze: no paper figure


def test_control_table_shows_every_scheme_and_marks_missing_envs(tmp_path):
    (tmp_path / "reacher").mkdir()
    rate, auc = {"mean": 0.9, "std": 0.1}, {"mean": 0.6, "std": 0.0}
    intervals = {"success_rate": {"mean": {"estimate": 0.9, "low": 0.8, "high": 1.0}}}
    scheme = {"success_rate": rate, "success_auc": auc, "intervals": intervals}
    schemes = {s: scheme for s in ("sparse", "hand", "embedding")}
    summary = {"schemes": schemes, "params": {"ppo": {"timesteps": 300_000}}}
    (tmp_path / "reacher" / "summary.json").write_text(json.dumps(summary))
    fits = {"latent": {"spearman": 0.81}, "euclidean": {"spearman": 0.42}}
    (tmp_path / "reacher" / "distance.json").write_text(json.dumps(fits))
    table = control_table(tmp_path)
    row = next(line for line in table.splitlines() if line.startswith("| reacher"))
    cell = "90% [80%, 100%] (0.60)"
    assert f"| 300k | {cell} | {cell} | — | {cell} | — | — | — | 0.81 / 0.42 |" in row  # 3 schemes not run
    assert "| pendulum |" in table and "not run" in next(r for r in table.splitlines() if r.startswith("| pendulum"))


def test_matched_budget_table_compares_where_sparse_reaches_the_papers_figure(tmp_path):
    (tmp_path / "umaze").mkdir()
    steps = [0, 10_000, 20_000, 30_000]

    def scheme(curves, to80):
        return {"curves": {"timesteps": steps, "success_rate": {str(i): c for i, c in enumerate(curves)}},
                "steps_to": {"0.8": to80, "0.9": {"reached": 0, "seeds": len(curves), "steps": None}}}  # fmt: skip

    never = {"reached": 0, "seeds": 3, "steps": None}
    reach = {"reached": 2, "seeds": 3, "steps": {"estimate": 25_000, "low": 20_000, "high": 30_000}}
    schemes = {
        # sparse's mean passes the paper's 61 % at 20k (0.3, 0.6, 0.9 -> 0.6 at 10k is not enough)
        "sparse": scheme([[0, 0.3, 0.7, 0.9], [0, 0.6, 0.6, 0.9], [0, 0.9, 0.6, 0.9]], reach),
        "cluster": scheme([[0, 0, 0.1, 0.2], [0, 0, 0.2, 0.2], [0, 0, 0.3, 0.2]], never),
    }
    (tmp_path / "umaze" / "summary.json").write_text(json.dumps({"schemes": schemes}))
    rows = {line.split(" | ")[3]: line for line in matched_budget_table(tmp_path).splitlines()[2:]}
    assert list(rows) == ["sparse", "cluster"]  # table order, whatever the file's
    assert rows["sparse"].startswith("| umaze | 61% | 20k | sparse | 63% [")
    assert "25k [20k, 30k] (2/3)" in rows["sparse"]
    assert "| 20% [10%, 30%] | 0.00 [0.00, 0.00] | never (0/3) | never (0/3) |" in rows["cluster"]


def _scheme(finals, curves, steps=(0, 10_000, 20_000), improvement=None):
    """A summary.json scheme with per-seed final success and success curves."""
    stat = {"estimate": float(np.mean(finals)), "low": min(finals), "high": max(finals)}
    return {
        "per_seed_success": {str(i): f for i, f in enumerate(finals)},
        "curves": {"timesteps": list(steps), "success_rate": {str(i): c for i, c in enumerate(curves)}},
        "intervals": {"success_rate": {"mean": stat}, "success_auc": {"mean": stat}},
        "improvement": improvement,
        "steps_to": {"0.8": {"reached": 0, "seeds": len(finals), "steps": None}},
    }


def test_runs_table_lists_every_seed(tmp_path):
    better = {k: {"estimate": 1.0, "low": 1.0, "high": 1.0} for k in ("success_rate", "success_auc")}
    embedding = _scheme([1.0, 0.9], [[0, 1, 1]] * 2, improvement=better)
    schemes = {"embedding": embedding, "sparse": _scheme([0.2, 0.0], [[0, 0, 0]] * 2)}
    table = runs_table([("toy", schemes)])
    rows = table.splitlines()
    assert rows[0].startswith("| env | scheme | final success |") and "steps to 80% (seeds reaching)" in rows[0]
    assert rows[2].startswith("| toy | sparse | 10% [0%, 20%] |") and rows[2].endswith("| never (0/2) | 20 / 0 |")
    assert "| 1.00 [1.00, 1.00] / 1.00 [1.00, 1.00] |" in rows[3] and rows[3].endswith("| 100 / 90 |")


def test_latent_table_spreads_over_seeds():
    run = {"far_spearman": {"latent": 0.5, "euclidean": 0.6}, "order": {"latent": 1.0}, "goal_cluster_regions": 2}
    seeds = {str(i): run | {"spearman": {"latent": 0.8 + i / 10, "euclidean": 0.85}} for i in range(3)}
    table = latent_table({"umaze": {"paper": seeds}, "other": {}}, ["umaze", "missing"])
    row = table.splitlines()[2]
    spreads = "0.80 / 0.90 / 1.00 | 0.85 / 0.85 / 0.85 | 0.50 / 0.50 / 0.50 | 0.60 / 0.60 / 0.60"
    assert row == f"| umaze | paper | {spreads} | -0.05 / -0.10 | 1.00 / 1.00 / 1.00 | 2 |"
    assert len(table.splitlines()) == 3


def test_latent_reading_counts_the_seeds_below_euclidean_and_the_goal_clusters_in_pieces():
    def run(latent: float, far: float, regions: int = 1) -> dict:
        return {"spearman": {"latent": latent, "euclidean": 0.8}, "far_spearman": {"latent": far, "euclidean": 0.5},
                "order": {"latent": 1.0}, "goal_cluster_regions": regions}  # fmt: skip

    results = {
        "umaze": {"paper": {"0": run(0.7, 0.6), "1": run(0.9, 0.3, regions=3), "2": run(0.797, 0.6)}},
        "four_rooms": {"paper": {"0": run(0.95, 0.9)}, "mine": {"0": run(0.85, 0.55)}},
    }
    reference = {"umaze": results["umaze"]["paper"]}
    reading = latent_reading(results, ["umaze", "four_rooms", "missing"], reference=reference)
    paper, mine = reading.splitlines()
    assert paper == (  # 0.797 is 0.80 at the tables' precision: not below
        "- `paper`: latent below Euclidean (all pairs / far third) on umaze 1 / 1 of 3 (worst -0.10 / -0.20) seeds; "
        "above it on every seed of four_rooms +0.15 / +0.40 (closest seed, all pairs / far third); "
        "the goal's cluster in pieces on umaze 1 of 3; median Spearman against the paper's embedding: umaze +0.00."
    )
    assert mine == ("- `mine`: latent above Euclidean on every seed of four_rooms +0.05 / +0.05 (closest seed, all "
                    "pairs / far third); the goal's cluster one piece on every seed.")  # fmt: skip


def test_shaping_table_gives_the_far_third_and_the_gap_to_the_oracle(tmp_path):
    from pcrl.reporting.tables.shaping import shaping_table

    def scheme(rate: float, far: float | None, better: bool) -> dict:
        stat = {"estimate": rate, "low": rate, "high": rate}
        p = {"estimate": 0.9, "low": 0.7, "high": 1.0}
        intervals = {"success_rate": {"mean": stat}, "success_auc": {"mean": stat}}
        improvement = {"success_rate": p, "success_auc": p} if better else None
        s = {"success_rate": {"mean": rate, "std": 0.0}, "intervals": intervals, "improvement": improvement}
        if far is not None:
            f = {"estimate": far, "low": far, "high": far}
            far_better = {"success_rate": p} if better else None
            s["by_start"] = {"far": {"success_rate": {"mean": f}, "improvement": far_better}}
        return s

    params = {"ppo": {"input": "centred", "timesteps": 153_600}, "task": {"spawn": "far"}}
    summary = {"seeds": [0, 1], "params": params, "schemes": {"sparse": scheme(0.1, 0.1, False),
               "potential": scheme(0.8, 0.8, True), "oracle": scheme(1.0, 1.0, True)}}  # fmt: skip
    (tmp_path / "umaze_far").mkdir()
    (tmp_path / "umaze_far" / "summary.json").write_text(json.dumps(summary))
    (tmp_path / "umaze").mkdir()  # no shaping scheme: no rows
    (tmp_path / "umaze" / "summary.json").write_text(json.dumps({"schemes": {"sparse": scheme(0.5, None, False)}}))
    rows = shaping_table(tmp_path).splitlines()[2:]
    assert len(rows) == 3
    assert rows[0] == ("| umaze_far (2 seeds, 153k steps) | centred, far starts | sparse | 10% [10%, 10%] "
                       "| 10% [10%, 10%] | 0.10 [0.10, 0.10] | — | — | +90 |")  # fmt: skip
    assert rows[1].endswith("| potential | 80% [80%, 80%] | 80% [80%, 80%] | 0.80 [0.80, 0.80] "
                            "| 0.90 [0.70, 1.00] / 0.90 [0.70, 1.00] | 0.90 [0.70, 1.00] | +20 |")  # fmt: skip
    assert rows[2].endswith("| — |")  # the oracle has no gap to itself


def _online_env(tmp_path, online_block):
    """A toy maze with sparse, potential and potential_online: seed 0's gate opens at 2,048 steps,
    seed 1's never."""
    folder = tmp_path / "metrics"
    schemes = {
        "sparse": _scheme([0.0, 0.2], [[0, 0, 0], [0, 0, 0.2]]),
        "potential": _scheme([1.0, 1.0], [[0, 1, 1]] * 2),
        "potential_online": _scheme([1.0, 0.0], [[0, 0, 1], [0, 0, 0]]),
    }
    params = {"kind": "gridworld", "collect": {"trajectories": 200, "steps": 100}, "ppo": {"timesteps": 20_000},
              "online": online_block}  # fmt: skip
    (folder / "toy").mkdir(parents=True)
    (folder / "toy" / "summary.json").write_text(
        json.dumps({"env": "toy", "params": params, "seeds": [0, 1], "schemes": schemes})
    )
    for seed, gates in ((0, (0, 1, 1)), (1, (0, 0, 0))):
        rows = [
            "timesteps\tlearner\tlearner_timesteps\tn_updates\tonline_gate",
            *(f"{1024 * (i + 1)}\tpotential_online\t{1024 * (i + 1)}\t{i + 1}\t{g}" for i, g in enumerate(gates)),
        ]
        (folder / "toy" / "ppo" / f"seed{seed}").mkdir(parents=True)
        (folder / "toy" / "ppo" / f"seed{seed}" / "potential_online_diagnostics.tsv").write_text("\n".join(rows) + "\n")
    return folder


def test_online_table_counts_the_walks_steps_and_reads_the_gate_and_the_bench(tmp_path):
    from pcrl.errors import DataError
    from pcrl.reporting.tables.online import online_table

    block = {"every": 4, "steps": 100}
    folder = _online_env(tmp_path, block)
    bench = {"toy": {"seconds": {"potential": 100.0, "potential_online": 150.0}, "timesteps": 20_000, "online": block}}
    (tmp_path / "bench").mkdir()
    (tmp_path / "bench" / "online_overhead.json").write_text(json.dumps(bench))
    cells = [[c.strip() for c in line.strip("|").split("|")] for line in online_table(folder).splitlines()[2:]]
    rows = {row[1]: row for row in cells}
    assert list(rows) == ["sparse", "potential", "potential_online"]
    assert rows["sparse"][7:10] == ["20k", "—", "—"]  # sparse reads nothing of the walks; the bench did not run it
    assert rows["potential"][7:9] == ["40k", "100 s"]  # PPO's 20,000 + the walks' 200 x 100
    assert rows["potential_online"][7:10] == ["20k", "150 s", "2k (1/2)"]
    assert rows["potential_online"][6].count("[") == 2 and rows["potential"][6] == "—"  # P(online beats offline)
    bench["toy"]["online"] = {"every": 16, "steps": 100}  # measured with another block: not these runs' wall
    (tmp_path / "bench" / "online_overhead.json").write_text(json.dumps(bench))
    assert online_table(folder).splitlines()[4].split("|")[9].strip() == "—"
    (folder / "toy" / "ppo" / "seed1" / "potential_online_diagnostics.tsv").write_text(
        "timesteps\tlearner\tlearner_timesteps\tn_updates\n1024\tx\t1024\t1\n"
    )
    with pytest.raises(DataError, match=r"seed1/potential_online_diagnostics\.tsv: no online gate column"):
        online_table(folder)
