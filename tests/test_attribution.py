"""The attribution study (studies/attribution.py): each arm's params, and the shaping measures of a
distance against the true one."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import shipped_params

from pcrl.params import load_params
from studies import attribution


def test_each_arm_trains_its_scheme_with_its_geodesic():
    raw = shipped_params()
    for arm, spec in attribution.MAZE_ARMS.items():
        block = attribution.arm_params(raw, "serpentine", arm, [0, 1])
        env = block["envs"]["serpentine"]
        assert block["env"] == "serpentine" and block["seeds"] == [0, 1]
        assert env["ppo"]["schemes"] == [spec["scheme"]]
        geodesic = env["cpc"]["geodesic"]
        if arm == "z":
            assert geodesic is None
        elif arm == "temporal":
            assert geodesic == raw["envs"]["antmaze"]["cpc"]["geodesic"] and geodesic["method"] == "temporal"
        elif arm == "qrl":
            assert geodesic["method"] == "qrl"
        else:
            assert geodesic == raw["envs"]["serpentine"]["cpc"]["geodesic"]
    assert raw["envs"]["serpentine"]["ppo"]["schemes"] != ["sparse"]  # the shipped params are left alone
    antmaze = attribution.arm_params(raw, "antmaze", "graph", [0])["envs"]["antmaze"]["cpc"]["geodesic"]
    assert antmaze == attribution.CONTINUOUS_GRAPH and antmaze["neighbours"] > 0  # no state recurs there


@pytest.mark.parametrize("env", ["serpentine", "antmaze"])
def test_every_arms_params_file_is_one_the_stages_read(tmp_path, env):
    """As the study writes them: the temporal arm copies AntMaze's head block into the maze's."""
    reuse = {"walker": tmp_path / "walker", "walks": tmp_path / "trajectories.parquet"}  # nothing is collected
    arms = attribution.prepare_env(env, [0, 1], tmp_path, shipped_params(), reuse)
    assert {arm.name for arm in arms} == set(attribution.arms_for(load_params(arms[0].params).active))
    for arm in arms:
        assert load_params(arm.params).active == arm.cfg
    first = max(arms, key=lambda arm: arm.cost)  # the arms start slowest first
    assert first.reads_cpc and first.cfg.cpc.geodesic.method == "temporal"
    assert all(arm.cost == 0 for arm in arms if not arm.reads_cpc)  # sparse and oracle: no CPC to train


@pytest.fixture
def maze_cfg(tiny_cfg):
    return tiny_cfg


def test_the_true_distance_measures_as_itself(maze_cfg):
    m = attribution.shaping_measures(maze_cfg, None, walks=None)
    assert m["spearman"] == pytest.approx(1.0) and m["largest_gap"] == 0.0 and m["wrong_edges"] == 0.0
    assert m["edges"] > 0


@pytest.mark.parametrize(("flip", "wrong"), [(False, 0.0), (True, 1.0)])
def test_a_learnt_distance_is_measured_against_the_true_one(maze_cfg, monkeypatch, flip, wrong):
    """A stand-in encoder whose distance is the true one, or its reverse: every edge then points away."""
    from pcrl.envs import make_env

    task = make_env(maze_cfg)
    far = float(task.goal_distance(task.every_state()).max())
    true = task.goal_distance
    monkeypatch.setattr(attribution, "load_cpc", lambda path: None)
    monkeypatch.setattr(attribution, "embedding_distance",
                        lambda task, cpc: (lambda obs: far - true(obs)) if flip else true)  # fmt: skip
    m = attribution.shaping_measures(maze_cfg, "cpc.pt", walks=None)
    assert m["wrong_edges"] == wrong
    assert m["spearman"] == pytest.approx(-1.0 if flip else 1.0)
    assert m["largest_gap"] == pytest.approx(1.0 if flip else 0.0)
    assert np.isfinite(m["edges"])


def test_a_rerun_keeps_an_arms_cpc_only_while_its_params_and_walks_are_the_ones_it_was_made_from(tmp_path):
    params, walks = tmp_path / "params.yaml", tmp_path / "walks.parquet"
    params.write_text("seed: 0\n")
    walks.write_bytes(b"walks")
    arm = attribution.Arm("serpentine", "z", "potential", params, None, tmp_path / "walker", walks, tmp_path, tmp_path)
    for name in ("cpc.pt", "cpc.json", "cpc_curve.tsv"):
        (tmp_path / name).write_bytes(b"x")
    assert not attribution.cpc_stands(arm)  # no record of what it was made from
    (tmp_path / attribution.STAMP).write_text(attribution.cpc_inputs(arm))
    assert attribution.cpc_stands(arm)
    params.write_text("seed: 1\n")
    assert not attribution.cpc_stands(arm)
    params.write_text("seed: 0\n")
    walks.write_bytes(b"other walks")
    assert not attribution.cpc_stands(arm)
    walks.write_bytes(b"walks")
    (tmp_path / "cpc.json").unlink()
    assert not attribution.cpc_stands(arm)
