"""The texture study's stages as subprocesses: a tiny end-to-end run, the no-op for other envs,
and one-line errors for bad params and damaged inputs."""

import json
import shutil
from pathlib import Path

import pytest
from conftest import ROOT
from test_stages import assert_one_line_error, params_with, run

pytestmark = pytest.mark.xdist_group("texture_stages")  # a module fixture: one worker runs the file

TINY = {
    "env": "pendulum",
    "envs__pendulum__textures__size": 16,
    "envs__pendulum__textures__collect": {"trajectories": 6, "steps": 30, "hold_steps": 1},
    "envs__pendulum__textures__cpc__epochs": 1,
    "envs__pendulum__textures__cpc__held_out": 0.5,  # 3 of 6 walks: a batch of held-out windows
    "envs__pendulum__textures__cpc__window_stride": 1,
    "envs__pendulum__textures__cpc__context_length": 4,
    "envs__pendulum__textures__cpc__predict_length": 3,
    "envs__pendulum__textures__cpc__context_dim": 16,
    "envs__pendulum__textures__cpc__min_accuracy_ratio": 0.01,
    "envs__pendulum__textures__probe__states": 60,
}


def texture_run(tmp_path: Path, **changes) -> tuple[Path, Path, Path, Path]:
    tmp_path.mkdir(parents=True, exist_ok=True)
    params = params_with(tmp_path, **{**TINY, **changes})
    frames, models, out = tmp_path / "frames", tmp_path / "models", tmp_path / "texture"
    for args in (
        ["stages.collect_frames", "--out", str(frames)],
        ["stages.train_frames", "--data", str(frames), "--out", str(models)],
        ["stages.texture", "--models", str(models), "--out", str(out)],
    ):
        result = run(*args, "--params", str(params), "--no-progress", cwd=ROOT)
        assert result.returncode == 0, result.stderr
    return params, frames, models, out


def copy_folder(source: Path, dest: Path) -> Path:
    """A copy of the study's models to damage."""
    shutil.copytree(source, dest)
    return dest


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory) -> tuple[Path, Path, Path, Path]:
    return texture_run(tmp_path_factory.mktemp("study"))


def test_the_texture_study_runs_end_to_end_and_repeats_to_the_byte(tiny_study, tmp_path):
    _, frames, models, out = tiny_study
    assert json.loads((frames / "collect.json").read_text())["frames"] == 180
    assert {p.name for p in models.iterdir()} == {"cpc_batch.pt", "cpc_walk.pt", "autoencoder.pt", "train.json"}
    report = json.loads((out / "texture.json").read_text())
    assert report["held_out"] == "wood" and report["frames"] == 180
    for encoder in ("cpc_batch", "cpc_walk", "autoencoder"):
        assert set(report[encoder]["probe_r2"]["wood"]) == {"cos_theta", "sin_theta", "omega"}
        assert set(report[encoder]["ari"]["per_family"]) == {"bricks", "sand", "cloth"}
    for figure in ("frames.png", "clusters.png"):
        assert (out / figure).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    _, frames_b, _, out_b = texture_run(tmp_path / "b")
    for name in ("frames.parquet", "frames.mcap"):
        assert (frames / name).read_bytes() == (frames_b / name).read_bytes()
    assert (out / "texture.json").read_text() == (out_b / "texture.json").read_text()


def test_an_env_without_textures_writes_only_markers(tmp_path):
    params = params_with(tmp_path)  # umaze
    f, m, t = tmp_path / "f", tmp_path / "m", tmp_path / "t"
    for args, marker in (
        (["stages.collect_frames", "--out", str(f)], f / "none.json"),
        (["stages.train_frames", "--data", str(f), "--out", str(m)], m / "none.json"),
        (["stages.texture", "--models", str(m), "--out", str(t)], t / "texture.json"),
    ):
        result = run(*args, "--params", str(params), cwd=ROOT)
        assert result.returncode == 0, result.stderr
        assert len(list(marker.parent.iterdir())) == 1
        assert None in json.loads(marker.read_text()).values()


@pytest.mark.parametrize(
    ("changes", "fragments"),
    [
        ({"envs__umaze__textures": {"size": 32}},
         ("envs.umaze", "textures: kind 'gridworld' has no texture study; set it to null")),  # fmt: skip
        ({"envs__pendulum__textures__held_out": "marble"}, ("envs.pendulum.textures", "'marble' is not a texture")),
        ({"envs__pendulum__textures__train": ["sand", "wood"]}, ("envs.pendulum.textures", "also a training")),
        ({"envs__pendulum__textures__size": 4}, ("envs.pendulum.textures.size", "greater than or equal to 16")),
        ({"envs__pendulum__textures__cpc__negatives": "walk"}, ("envs.pendulum.textures", "set textures.negatives")),
        ({"envs__pendulum__textures__negatives": ["walk", "walk"]}, ("envs.pendulum.textures", "listed twice")),
    ],
)
def test_bad_texture_params_are_one_line_naming_the_key(tmp_path, changes, fragments):
    env = "umaze" if "envs__umaze__textures" in changes else "pendulum"
    params = params_with(tmp_path, env=env, **changes)
    result = run("stages.collect_frames", "--params", str(params), "--out", str(tmp_path / "f"), cwd=ROOT)
    assert_one_line_error(result, "collect_frames: error:", *fragments)
    assert not (tmp_path / "f").exists()


def test_train_frames_names_a_folder_without_frames(tmp_path):
    params = params_with(tmp_path, **TINY)
    (tmp_path / "f").mkdir()
    (tmp_path / "f" / "none.json").write_text("{}")
    args = ["--params", str(params), "--data", str(tmp_path / "f"), "--out", str(tmp_path / "m")]
    result = run("stages.train_frames", *args, cwd=ROOT)
    assert_one_line_error(result, "train_frames: error:", str(tmp_path / "f"), "holds no frames")
    assert not (tmp_path / "m").exists()


def test_texture_names_a_damaged_encoder_and_writes_nothing(tiny_study, tmp_path):
    params, _, trained, _ = tiny_study
    models = copy_folder(trained, tmp_path / "models")
    (models / "autoencoder.pt").write_bytes(b"damaged")
    out = tmp_path / "again"
    result = run("stages.texture", "--params", str(params), "--models", str(models), "--out", str(out), cwd=ROOT)
    assert_one_line_error(result, "texture: error:", str(models / "autoencoder.pt"))
    assert not out.exists()


def test_texture_names_training_numbers_that_miss_an_encoder(tiny_study, tmp_path):
    params, _, trained, _ = tiny_study
    models = copy_folder(trained, tmp_path / "models")
    numbers = json.loads((models / "train.json").read_text())
    del numbers["cpc_walk"]
    (models / "train.json").write_text(json.dumps(numbers))
    args = ["--params", str(params), "--models", str(models), "--out", str(tmp_path / "t")]
    result = run("stages.texture", *args, cwd=ROOT)
    assert_one_line_error(result, "texture: error:", str(models / "train.json"), "no cpc_walk")
    assert not (tmp_path / "t").exists()
