"""End to end, switching envs: ``dvc exp run -S env=...`` in a temporary git copy of the repo with
tiny budgets (a maze, two control envs), after ``dvc repro texture`` of Pendulum's texture study;
then every stage's params reads, traced over all of it, against ``dvc.yaml``."""

import json

import pytest
import yaml
from pipeline_copy import TRACE, commit, copy_repo, read_trace, sh, write_params
from test_dvc_deps import declared_params, uncovered_reads, unused_params

from pcrl.envs.maze import Maze

pytestmark = pytest.mark.xdist_group("pipeline_switch")  # a module fixture: one worker runs the file


@pytest.fixture(scope="module")
def repo(tmp_path_factory):
    """The copy (``pipeline_copy``) after ``dvc repro texture`` on Pendulum, committed on U-Maze."""
    dest = tmp_path_factory.mktemp("repo")
    params = copy_repo(dest)
    write_params(dest, {**params, "env": "pendulum"})
    sh("dvc", "repro", "texture", cwd=dest)  # the texture study's stages, traced like the rest
    write_params(dest, params)
    commit(dest)
    return dest


def test_the_texture_study_ran_for_pendulum(repo):
    study = json.loads((repo / "metrics" / "pendulum" / "texture" / "texture.json").read_text())
    assert study["held_out"] == "wood" and set(study) >= {"cpc_batch", "cpc_walk", "autoencoder"}
    headline = json.loads((repo / "metrics" / "pendulum" / "texture" / "headline.json").read_text())
    assert list(headline) == ["probe_r2", "ari", "cross_texture_distance"]
    assert headline["ari"]["cpc_walk"] == round(study["cpc_walk"]["ari"]["wood"], 4)
    encoders = {p.name for p in (repo / "models" / "pendulum" / "frames").iterdir()}
    assert encoders == {"cpc_batch.pt", "cpc_walk.pt", "autoencoder.pt", "train.json"}


def test_exp_run_switches_the_pipeline_to_another_maze(repo):
    """``dvc exp run -S env=four_rooms``: every stage runs on four_rooms' maze and writes under
    ``four_rooms`` (the texture stages their markers: a maze has no textures); Pendulum's texture
    study stays as it was, and so do its entries in the one ``dvc.lock``."""
    texture = (repo / "metrics" / "pendulum" / "texture" / "texture.json").read_bytes()
    sh("dvc", "exp", "run", "-S", "env=four_rooms", "-S", "seeds=[0]", cwd=repo)
    envs = yaml.safe_load((repo / "params.yaml").read_text())["envs"]
    four_rooms = envs["four_rooms"]
    summary = json.loads((repo / "metrics" / "four_rooms" / "summary.json").read_text())
    assert summary["env"] == "four_rooms" and summary["params"]["task"]["maze"] == four_rooms["task"]["maze"]
    assert set(summary["schemes"]) == {"sparse", "cluster"}
    maze = Maze.parse(four_rooms["task"]["maze"])
    clusters = json.loads((repo / "models" / "four_rooms" / "clusters.json").read_text())
    assert {(r, c) for r, c, _ in clusters["cells"]} == {tuple(map(int, c)) for c in maze.free_cells}
    assert maze.free_cells.tolist() != Maze.parse(envs["umaze"]["task"]["maze"]).free_cells.tolist()  # a switch
    assert (repo / "models" / "four_rooms" / "ppo" / "seed0" / "cluster_to_goal.zip").is_file()
    lock = yaml.safe_load((repo / "dvc.lock").read_text())["stages"]
    assert "data/four_rooms" in lock["collect@four_rooms"]["cmd"]
    assert lock["collect@four_rooms"]["params"]["params.yaml"]["env"] == "four_rooms"
    assert "data/pendulum/frames" in lock["collect_frames@pendulum"]["cmd"]  # one lock for every env
    assert (repo / "metrics" / "pendulum" / "texture" / "texture.json").read_bytes() == texture
    assert json.loads((repo / "metrics" / "four_rooms" / "texture" / "texture.json").read_text()) == {"textures": None}
    assert [p.name for p in (repo / "data" / "four_rooms" / "frames").iterdir()] == ["none.json"]


@pytest.mark.parametrize("env", ["halfcheetah", "antmaze"])
def test_exp_run_on_a_control_env_trains_every_scheme(repo, env):
    """``dvc exp run -S env=...`` switches the whole pipeline (runs last: it leaves the copy on ``env``);
    one seed: every scheme trains, and a second seed of each would check nothing new."""
    sh("dvc", "exp", "run", "-S", f"env={env}", "-S", "seeds=[0]", cwd=repo)
    m = repo / "metrics" / env
    summary = json.loads((m / "summary.json").read_text())
    shipped = yaml.safe_load((repo / "params.yaml").read_text())["envs"][env]["ppo"]["schemes"]
    assert set(summary["schemes"]) == set(shipped) >= {"sparse", "hand", "raw", "embedding", "potential", "oracle"}
    for s in summary["schemes"].values():
        assert s["seeds"] == [0] and 0 <= s["success_rate"]["mean"] <= 1
    for name in ["figures/clusters.png", "figures/distance.png", "figures/learning_curves.png"]:
        assert (m / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    distance = json.loads((m / "distance.json").read_text())
    assert -1 <= distance["latent"]["spearman"] <= 1
    assert (repo / "metrics" / "four_rooms" / "summary.json").is_file()  # the other env's results stay
    curve = (m / "curves" / "raw.tsv").read_text().splitlines()[0].split("\t")
    if env == "halfcheetah":  # where the cheetahs end up, over training, with its interval
        assert {"end_x", "end_x_low", "end_x_high"} <= set(curve)
        assert all(set(s["at_end"]) == {"x"} for s in summary["schemes"].values())
    else:
        assert not any(c.startswith("end_") for c in curve)
    walker = json.loads((m / "walker.json").read_text())
    headline = json.loads((m / "headline.json").read_text())
    if env == "antmaze":  # the walker was trained, measured and reported
        assert set(walker) >= {"speed", "heading_error_deg", "falls_per_1000", "per_direction"}
        assert len(walker["per_direction"]) == 8 and (repo / "models" / env / "walker" / "walker.pt").is_file()
        assert headline["walker"]["speed"] == round(walker["speed"], 4)
    else:
        assert walker == {"walker": None} and "walker" not in headline


def test_every_stage_tracks_exactly_the_params_it_reads(repo):
    """What the stages read while the copy ran Pendulum's texture study, Four-Rooms, HalfCheetah and
    AntMaze (above) against their ``params:`` in dvc.yaml: a key read but not tracked is a result DVC
    would call up to date after it changed; a key tracked but never read reruns a stage for nothing."""
    reads = read_trace(repo / TRACE)
    declared = declared_params(repo / "dvc.yaml")
    assert set(reads) == set(declared)  # every stage ran
    for stage, keys in reads.items():
        assert uncovered_reads(keys, declared[stage]) == [], stage
        assert unused_params(keys, declared[stage]) == [], stage
