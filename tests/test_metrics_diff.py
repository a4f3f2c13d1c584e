import json
import subprocess
import sys

import pytest
from conftest import ROOT

from pcrl.reporting.metrics_diff import GITHUB_COMMENT_LIMIT, Row, comment_markdown, rows_of

SCHEMES = ("sparse", "hand", "raw", "embedding", "cluster")


def headline_diff(envs: int, changed: bool) -> dict:
    """What ``dvc metrics diff --all --json`` prints for ``envs`` envs' headline files."""
    out = {}
    for e in range(envs):
        metrics = {}
        for name in ("success", "success_std", "auc", "auc_std"):
            for scheme in SCHEMES:
                old = 0.1234 + e / 1000
                metrics[f"{name}.{scheme}"] = {"old": old, "new": old + (0.25 if changed else 0.0)}
        metrics["cpc_accuracy"] = {"old": 0.41, "new": 0.41}
        out[f"metrics/env{e:03d}/headline.json"] = metrics
    return out


def test_every_row_is_there_when_it_fits():
    rows = rows_of(headline_diff(envs=7, changed=True))
    text = comment_markdown(rows, "Metrics")
    assert len(text) < GITHUB_COMMENT_LIMIT
    for row in rows:
        assert row.markdown() in text
    assert "left out" not in text


def test_changed_rows_come_before_the_folded_unchanged_ones():
    rows = rows_of(headline_diff(envs=2, changed=True))
    text = comment_markdown(rows, "Metrics")
    first_unchanged = text.index("<details>")
    assert text.index("| env000 | `success.sparse` | 0.1234 | 0.3734 | +0.25 |") < first_unchanged
    assert text.index("| env000 | `cpc_accuracy` | 0.41 | 0.41 | 0 |") > first_unchanged
    assert "**40 changed**" in text and "2 unchanged" in text


@pytest.mark.parametrize("changed", [True, False])
def test_a_huge_diff_is_cut_to_the_limit_and_says_so(changed):
    rows = rows_of(headline_diff(envs=400, changed=changed))
    text = comment_markdown(rows, "Metrics", note="_smoke budgets_")
    assert len(text) <= GITHUB_COMMENT_LIMIT
    assert "rows left out to fit a comment" in text and text.endswith("_smoke budgets_\n")
    if changed:  # unchanged rows are dropped before any changed one
        assert "<details>" not in text and "| env000 | `success.sparse` |" in text


def test_a_small_limit_still_holds():
    rows = rows_of(headline_diff(envs=3, changed=True))
    for limit in (200, 1000, 5000):
        assert len(comment_markdown(rows, "Metrics", limit=limit)) <= limit


def test_values_are_formatted_for_reading():
    row = Row("umaze", "success.sparse", None, 0.98)
    assert row.markdown() == "| umaze | `success.sparse` | — | 0.98 | — |\n"
    assert Row("a", "m", 1, 3).markdown() == "| a | `m` | 1 | 3 | +2 |\n"
    assert Row("a", "m", "x|y", "x|y").markdown() == "| a | `m` | x\\|y | x\\|y | — |\n"
    assert rows_of({"other.json": {"m": {"old": 1, "new": 1}}})[0].env == "other.json"


def test_no_change_says_so():
    text = comment_markdown(rows_of(headline_diff(envs=1, changed=False)), "Metrics")
    assert "No metric changed." in text


def test_cli_compares_the_working_tree_with_a_revision():
    result = subprocess.run(
        [sys.executable, "-m", "pcrl.reporting.metrics_diff", "--base", "HEAD"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("## Metrics against `HEAD`")
    committed = json.loads((ROOT / "metrics" / "umaze" / "headline.json").read_text())
    assert f"| umaze | `success.sparse` | {committed['success']['sparse']:.4g} |" in result.stdout


def test_cli_names_a_bad_revision_in_one_line():
    result = subprocess.run(
        [sys.executable, "-m", "pcrl.reporting.metrics_diff", "--base", "no-such-rev"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert result.returncode == 1
    assert result.stderr.startswith("metrics_diff: error: dvc metrics diff no-such-rev")
    assert len(result.stderr.strip().splitlines()) == 1
