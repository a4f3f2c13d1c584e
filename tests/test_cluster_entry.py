"""``studies.cluster_entry`` replays the arms it is told to, and a policy it would load that is not
there stops it before any replay, in one line naming the file."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pytest

import studies.cluster_entry as study


def test_the_policies_it_loads_are_those_of_the_arms_mazes_and_seeds_it_is_given():
    args = argparse.Namespace(models="w", presets=["sb3"], envs=["umaze"], seeds=[3])
    names = sorted(p.name for p in study.policy_files(args))
    assert names == ["cluster_bonus.zip", "cluster_to_cluster.zip", "cluster_to_goal.zip"]
    assert {p.parent for p in study.policy_files(args)} == {Path("w/sb3/umaze/models/seed3")}


def test_an_arm_without_the_policies_is_one_line_before_any_replay(tmp_path, monkeypatch):
    """The centred arm trains no cluster_bonus: asked for, it is named, and nothing is written."""
    seed = tmp_path / "centred" / "umaze" / "models" / "seed0"
    seed.mkdir(parents=True)
    for name in ("sparse", "cluster_to_cluster", "cluster_to_goal"):
        (seed / f"{name}.zip").write_bytes(b"")
    monkeypatch.setattr(study, "episodes", lambda *a: pytest.fail("replayed"))
    out = tmp_path / "entry.json"
    argv = ["cluster_entry", "--models", str(tmp_path), "--presets", "centred", "--envs", "umaze", "--seeds", "0",
            "--out", str(out)]  # fmt: skip
    monkeypatch.setattr(sys, "argv", argv)
    with pytest.raises(SystemExit, match=f"cluster_entry: error: {seed / 'cluster_bonus.zip'}: missing"):
        study.main()
    assert not out.exists()
