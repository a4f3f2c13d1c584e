"""The verdicts (``pcrl.reporting.verdicts``) and the checks that decide them
(``pcrl.reporting.checks``): the scores they compare, the relation of two schemes, the verdict of a
claim, and a claim whose metrics are missing."""

import json

import pytest

from pcrl.reporting.checks import compare
from pcrl.reporting.summaries import seed_scores
from pcrl.reporting.verdicts import judge, verdict_table


def _runs(finals, curves, steps=(0, 10_000, 20_000)):
    """A summary.json scheme with the fields the checks read: per-seed final success and curves."""
    return {
        "per_seed_success": {str(i): f for i, f in enumerate(finals)},
        "curves": {"timesteps": list(steps), "success_rate": {str(i): c for i, c in enumerate(curves)}},
    }


@pytest.mark.parametrize(
    ("held", "verdict"),
    [([True, True], "reproduced"), ([True, False], "partly"), ([False, False], "not reproduced")],
)
def test_judge_reads_the_checks(held, verdict):
    assert judge(held) == verdict


def test_seed_scores_give_auc_as_the_aggregate_stage_does():
    s = _runs([1.0, 0.5], [[0.0, 1.0, 1.0], [0.0, 0.0, 0.5]])
    assert seed_scores(s, "success_rate") == [1.0, 0.5]
    assert seed_scores(s, "success_auc") == pytest.approx([0.75, 0.125])


@pytest.mark.parametrize(("relation", "holds"), [("better", True), ("within noise", False), ("worse", False)])
def test_compare_checks_the_interval_of_the_probability_of_improvement(tmp_path, relation, holds):
    ones, zeros = [[0.0, 1.0, 1.0]] * 3, [[0.0, 0.0, 0.0]] * 3
    schemes = {"hand": _runs([0.0] * 3, zeros), "embedding": _runs([1.0] * 3, ones)}
    (tmp_path / "toy").mkdir()
    (tmp_path / "toy" / "summary.json").write_text(json.dumps({"schemes": schemes}))
    check = compare(relation, "toy", "embedding", "hand", "success_auc")
    assert check.holds(tmp_path) is holds
    assert "embedding" in check.says and "hand" in check.says and "success AUC" in check.says


def test_a_claim_whose_metrics_are_missing_is_not_run(tmp_path):
    assert all("| not run |" in row for row in verdict_table(tmp_path).splitlines()[2:])


@pytest.mark.parametrize(("low", "holds"), [(0.6, True), (0.4, False), (None, False)])
def test_the_far_spawn_claim_asks_the_attribution_study_whether_cpc_z_alone_beats_sparse(tmp_path, low, holds):
    """The check of predictive coding without a graph reads ``attribution.json``'s ``z`` arm on the
    far third; no study (or no such arm) is no evidence."""
    from pcrl.reporting.verdicts import CLAIMS

    claim = next(c for c in CLAIMS if "far-away" in c.says)
    check = next(c for c in claim.checks if c.says.startswith("serpentine:") and "CPC z" in c.says)
    if low is not None:
        beats = {"estimate": low + 0.1, "low": low, "high": low + 0.2}
        arms = {"z": {"success_far_beats_sparse": beats}, "sparse": {"success_far_beats_sparse": None}}
        (tmp_path / "attribution.json").write_text(json.dumps({"serpentine": arms}))
    assert check.holds(tmp_path) is holds
    assert any("walk-graph head" in c.says for c in claim.checks)  # the shipped potential says what it is made of
