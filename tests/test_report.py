import json
from pathlib import Path

import numpy as np
import pytest

from pcrl.reporting.report import (
    compare,
    control_table,
    fill,
    judge,
    latent_table,
    problems,
    results_table,
    runs_table,
    section,
    seed_scores,
)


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
    assert lines[row] == f"| umaze | 61% → 98% | sparse | {scores} | — | 0.80 / 0.80 | 0.60 / — |"
    assert lines[row + 1] == f"|  |  | cluster | {scores} | 0.50 [0.20, 0.80] / 0.50 [0.20, 0.80] |  |  |"
    assert "| four_rooms | 71% → 98% | not run |" in table
    assert "| serpentine | — | not run |" in table  # our own maze: no paper figure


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
    assert f"| 300k | {cell} | {cell} | — | {cell} | 0.81 / 0.42 |" in row
    assert "| pendulum |" in table and "not run" in next(r for r in table.splitlines() if r.startswith("| pendulum"))


def test_matched_budget_table_compares_where_sparse_reaches_the_papers_figure(tmp_path):
    from pcrl.reporting.report import matched_budget_table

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


@pytest.mark.parametrize(
    ("held", "verdict"),
    [([True, True], "reproduced"), ([True, False], "partly"), ([False, False], "not reproduced")],
)
def test_judge_reads_the_checks(held, verdict):
    assert judge(held) == verdict


def test_seed_scores_give_auc_as_the_aggregate_stage_does():
    s = _scheme([1.0, 0.5], [[0.0, 1.0, 1.0], [0.0, 0.0, 0.5]])
    assert seed_scores(s, "success_rate") == [1.0, 0.5]
    assert seed_scores(s, "success_auc") == pytest.approx([0.75, 0.125])


@pytest.mark.parametrize(("relation", "holds"), [("better", True), ("within noise", False), ("worse", False)])
def test_compare_checks_the_interval_of_the_probability_of_improvement(tmp_path, relation, holds):
    ones, zeros = [[0.0, 1.0, 1.0]] * 3, [[0.0, 0.0, 0.0]] * 3
    schemes = {"hand": _scheme([0.0] * 3, zeros), "embedding": _scheme([1.0] * 3, ones)}
    (tmp_path / "toy").mkdir()
    (tmp_path / "toy" / "summary.json").write_text(json.dumps({"schemes": schemes}))
    check = compare(relation, "toy", "embedding", "hand", "success_auc")
    assert check.holds(tmp_path) is holds
    assert "embedding" in check.says and "hand" in check.says and "success AUC" in check.says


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


def test_missing_metrics_make_a_note_not_an_error(tmp_path):
    assert section("textures", tmp_path).startswith("_Not run: `")
    assert all("| not run |" in row for row in section("verdicts", tmp_path).splitlines()[2:])


def test_fill_replaces_known_sections_only():
    two = "<!-- report:two -->\nkept\n<!-- /report:two -->\n"
    out = fill(f"a\n<!-- report:one -->\nold\n<!-- /report:one -->\n{two}", {"one": "| new |"})
    assert out == f"a\n<!-- report:one -->\n| new |\n<!-- /report:one -->\n{two}"
    assert problems(Path("f.md"), out, {"one": "| new |", "two": "kept"}) == []
