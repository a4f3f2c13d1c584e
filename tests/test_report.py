import json

from pcrl.report import results_table


def test_table_reads_every_maze_and_marks_missing_ones(tmp_path):
    (tmp_path / "umaze").mkdir()
    stat = {"mean": 0.5, "std": 0.25}
    scheme = {"success_rate": stat, "success_auc": stat}
    (tmp_path / "umaze" / "summary.json").write_text(json.dumps({"schemes": {"sparse": scheme, "cluster": scheme}}))
    fit = {"spearman": 0.8, "pearson": 0.7}
    (tmp_path / "umaze" / "distance.json").write_text(json.dumps({"latent": fit, "euclidean": fit}))
    table = results_table(tmp_path)
    assert "| umaze | 61% → 98% | 50% ± 25% | 50% ± 25% | 0.50 ± 0.25 / 0.50 ± 0.25 | 0.80 / 0.80 |" in table
    assert "| four_rooms | 71% → 98% | not run |" in table
