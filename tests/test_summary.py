import json

import numpy as np
import pytest
from conftest import shipped

from pcrl.analysis.summary import (
    area_under_curve,
    collect_runs,
    headline,
    markdown_table,
    mean_curve,
    mean_std,
    read_json,
    summarize,
)
from pcrl.config import StatisticsConfig
from pcrl.errors import DataError


def test_mean_std_uses_sample_std():
    assert mean_std([0.5, 1.0, 0.0]) == {"mean": 0.5, "std": 0.5}
    assert mean_std([0.7]) == {"mean": 0.7, "std": 0.0}


def test_area_under_curve_is_the_mean_rate_over_training():
    curve = {"timesteps": np.array([0.0, 10, 20]), "success_rate": np.array([0.0, 1.0, 1.0])}
    assert area_under_curve(curve) == pytest.approx(0.75)


def _write_run(folder, scheme, seed, rates, end_x=None):
    run = folder / f"seed{seed}"
    run.mkdir(parents=True, exist_ok=True)
    final = {"success_rate": rates[-1], "sparse_return": rates[-1], "mean_steps": 10.0, "steps_to_goal": 5.0}
    (run / f"{scheme}.json").write_text(json.dumps({"scheme": scheme, "seed": seed, "final": final}))
    rows = ["timesteps\tsuccess_rate\tsparse_return\tmean_steps\tsteps_to_goal" + ("\tend_x" if end_x else "")]
    rows += [f"{i * 100}\t{r}\t{r}\t10\t" + (f"\t{end_x[i]}" if end_x else "") for i, r in enumerate(rates)]
    (run / f"{scheme}_curve.tsv").write_text("\n".join(rows) + "\n")


def test_summary_over_seeds(tmp_path):
    for seed, rates in enumerate([[0, 0.5, 1.0], [0, 0.5, 0.5], [0, 1.0, 0.0]]):
        _write_run(tmp_path, "cluster", seed, rates)
    for seed, rates in enumerate([[0, 0, 0], [0, 0, 0.5], [0, 0, 0]]):
        _write_run(tmp_path, "sparse", seed, rates)
    runs = collect_runs(tmp_path)
    cfg = shipped(StatisticsConfig, resamples=2000)
    summary = summarize(runs, cfg)
    s = summary["cluster"]
    assert s["success_rate"] == {"mean": 0.5, "std": 0.5}
    assert s["seeds"] == [0, 1, 2] and len(s["runs"]) == 3
    mean = s["intervals"]["success_rate"]["mean"]
    assert mean["estimate"] == 0.5 and 0.0 <= mean["low"] < 0.5 < mean["high"] <= 1.0
    assert s["intervals"]["success_rate"]["iqm"]["estimate"] == 0.5  # 3 seeds: IQM trims nothing
    # cluster's finals 1, .5, 0 against sparse's 0, .5, 0: 1 beats all 3; .5 beats two, ties one;
    # 0 ties two, loses one. A tie counts one half: (3 + 2.5 + 1) / 9
    assert s["improvement"]["success_rate"]["estimate"] == pytest.approx(6.5 / 9)
    assert summary["sparse"]["improvement"] is None
    # 80 % first reached at step 200 (seed 0) and 100 (seed 2); seed 1 never gets there
    to80 = s["steps_to"]["0.8"]
    assert (to80["reached"], to80["seeds"], to80["steps"]["estimate"]) == (2, 3, 150.0)
    assert summary["sparse"]["steps_to"]["0.8"] == {"reached": 0, "seeds": 3, "steps": None}
    assert s["curves"]["timesteps"] == [0, 100, 200] and s["curves"]["success_rate"]["1"] == [0, 0.5, 0.5]
    curve = mean_curve(runs["cluster"], cfg)
    assert curve["mean"].tolist() == pytest.approx([0, 2 / 3, 0.5])
    assert curve["low"][0] == curve["high"][0] == 0  # every seed at 0: a point
    assert (curve["low"] <= curve["mean"]).all() and (curve["mean"] <= curve["high"]).all()


def test_a_tracked_field_is_summarised_where_the_last_evaluation_left_it(tmp_path):
    for seed, xs in enumerate([[0.0, 4.0, 2.0], [0.0, 1.0, 6.0]]):
        _write_run(tmp_path, "raw", seed, [0, 0, 0], end_x=xs)
        _write_run(tmp_path, "sparse", seed, [0, 0, 0], end_x=[0.0, -1.0, -3.0])
    summary = summarize(collect_runs(tmp_path), shipped(StatisticsConfig, resamples=2000))
    x = summary["raw"]["at_end"]["x"]
    assert x["final"]["estimate"] == 4.0 and x["final"]["low"] == 2.0 and x["final"]["high"] == 6.0
    assert x["per_seed"] == {"0": 2.0, "1": 6.0} and x["curves"]["1"] == [0.0, 1.0, 6.0]
    table = markdown_table("halfcheetah", summary)
    assert "| x at episode end |" in table.splitlines()[0]
    assert table.splitlines()[2].endswith("| 4.00 [2.00, 6.00] |") and "-3.00 [-3.00, -3.00]" in table
    _write_run(tmp_path / "untracked", "sparse", 0, [0, 1])
    plain = summarize(collect_runs(tmp_path / "untracked"), shipped(StatisticsConfig, resamples=2000))
    assert "at_end" not in plain["sparse"] and "episode end" not in markdown_table("umaze", plain)


def test_no_runs_is_an_error(tmp_path):
    with pytest.raises(DataError, match="no PPO runs"):
        collect_runs(tmp_path)


def test_malformed_run_file_names_the_file(tmp_path):
    _write_run(tmp_path, "sparse", 0, [0, 1])
    (tmp_path / "seed0" / "sparse.json").write_text("{broken")
    with pytest.raises(DataError, match="sparse.json"):
        collect_runs(tmp_path)


def test_headline_holds_the_few_numbers_a_reader_compares():
    stat = {"mean": 0.123456, "std": 0.05}
    point = {"estimate": 0.5, "low": 0.5, "high": 0.5}
    ci = {"success_rate": {"mean": {"estimate": 0.12, "low": 0.1, "high": 0.15}}, "success_auc": {"mean": point}}
    summary = {
        s: {"success_rate": stat, "success_auc": {"mean": 0.5, "std": 0.0}, "intervals": ci, "improvement": None}
        for s in ("sparse", "cluster")
    }
    summary["cluster"]["improvement"] = {"success_rate": {"estimate": 0.66666}, "success_auc": point}
    cpc = {"accuracy_mean": 0.41, "accuracy_per_k": {"k01": 0.6}}
    distance = {
        "latent": {"spearman": 0.81, "pearson": 0.8},
        "euclidean": {"spearman": 0.72, "pearson": 0.7},
        "order": {"latent": {"fraction_right": 0.91234567}, "euclidean": {"fraction_right": 0.86}},
    }
    h = headline(summary, cpc, distance)
    assert h == {
        "success": {"sparse": 0.1235, "cluster": 0.1235},
        "success_std": {"sparse": 0.05, "cluster": 0.05},
        "auc": {"sparse": 0.5, "cluster": 0.5},
        "success_ci": {"sparse": {"low": 0.1, "high": 0.15}, "cluster": {"low": 0.1, "high": 0.15}},
        "auc_std": {"sparse": 0.0, "cluster": 0.0},
        "improvement": {"cluster": {"success": 0.6667, "auc": 0.5}},
        "spearman": {"latent": 0.81, "euclidean": 0.72},
        "order": {"latent": 0.9123, "euclidean": 0.86},
        "cpc_accuracy": 0.41,
    }
    no_far_pairs = {name: {"compared": 0, "fraction_right": None} for name in ("latent", "euclidean")}
    assert headline(summary, cpc, distance | {"order": no_far_pairs})["order"] == {"latent": None, "euclidean": None}


def test_read_json_names_a_damaged_file(tmp_path):
    path = tmp_path / "cpc.json"
    path.write_text('{"accuracy_mean": 0.4')
    with pytest.raises(DataError, match="cpc.json: not valid JSON"):
        read_json(path)
    with pytest.raises(DataError, match="file not found"):
        read_json(tmp_path / "missing.json")
