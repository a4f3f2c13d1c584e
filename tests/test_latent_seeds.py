"""``studies.latent_seeds`` run an env at a time into one file: the other envs (and their records)
stay; a damaged file stops it before any run."""

from __future__ import annotations

import json
import sys

import pytest

import studies.latent_seeds as study

RUN = {"spearman": {"latent": 0.9, "euclidean": 0.5}, "far_spearman": {"latent": 0.7, "euclidean": -0.2},
       "order": {"latent": 0.95, "euclidean": 0.8}, "goal_cluster_regions": 1}  # fmt: skip


@pytest.fixture
def ran(monkeypatch):
    """The study with its runs and its record stood in for: ``(env, preset, seed)`` of each run,
    and the parts each record call was given."""
    calls: dict[str, list] = {"runs": [], "records": []}

    def run_one(env, seed, preset, work, data=None):
        calls["runs"].append((env, preset, seed))
        return {**RUN, "goal_cluster_regions": seed + 1}

    monkeypatch.setattr(study, "run_one", run_one)
    monkeypatch.setattr(study, "record_study", lambda out, module, parts, **kw: calls["records"].append((parts, kw)))
    return calls


def main(monkeypatch, *argv: str) -> None:
    monkeypatch.setattr(sys, "argv", ["latent_seeds", *argv])
    study.main()


def test_a_run_of_one_env_keeps_the_others_of_the_file(tmp_path, monkeypatch, ran):
    out = tmp_path / "latent.json"
    out.write_text(json.dumps({"umaze": {"default": {"0": RUN}}, "antmaze": {"default": {"0": RUN, "1": RUN}}}))
    main(monkeypatch, "--envs", "antmaze", "--seeds", "3", "--presets", "default", "--out", str(out))
    held = json.loads(out.read_text())
    assert held["umaze"] == {"default": {"0": RUN}}  # kept as it was
    assert held["antmaze"] == {"default": {"3": {**RUN, "goal_cluster_regions": 4}}}  # replaced whole
    assert ran["runs"] == [("antmaze", "default", 3)]
    (parts, kw), = ran["records"]
    assert list(parts) == ["antmaze"] and kw.get("keep_others", True)  # the other envs' records stay


@pytest.mark.parametrize("damage", ["{broken", "[1, 2]"])
def test_a_damaged_file_stops_the_study_before_any_run(tmp_path, monkeypatch, ran, damage):
    out = tmp_path / "latent.json"
    out.write_text(damage)
    with pytest.raises(SystemExit, match=f"latent_seeds: error: {out}: .*remove it"):
        main(monkeypatch, "--envs", "umaze", "--seeds", "0", "--out", str(out))
    assert ran["runs"] == [] and out.read_text() == damage
