"""Each stage as a subprocess: bad input gives one clear line, exit 1, and no output."""

import argparse
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import ROOT, shipped, shipped_params
from warm_stages import run_stage

from pcrl.config import TemporalConfig
from pcrl.errors import ConfigError

PARAMS = shipped_params()


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    """``python -m args`` in ``cwd``, its output captured (forked from the warm interpreter in this
    checkout: ``warm_stages.py``)."""
    return run_stage(list(args), cwd=cwd, timeout=300)


def params_with(tmp_path: Path, **changes) -> Path:
    params = yaml.safe_load(yaml.safe_dump(PARAMS))
    for key, value in changes.items():
        *parents, last = key.split("__")
        node = params
        for p in parents:
            node = node[p]
        node[last] = value
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(params))
    return path


def collect_args(params: Path, out: Path) -> list[str]:
    """The collect stage's command line, writing into ``out``."""
    return ["stages.collect", "--params", str(params), "--out", str(out), "--metrics", str(out / "c.json")]


def assert_one_line_error(result: subprocess.CompletedProcess, *fragments: str) -> None:
    assert result.returncode == 1, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


@pytest.mark.parametrize(
    ("changes", "fragments"),
    [
        ({"env": "nosuch"}, ("env: unknown environment 'nosuch'",)),
        ({"envs__umaze__collect__trajectories": -3}, ("envs.umaze.collect.trajectories", "greater than 0")),
        (
            {"envs__umaze__task__maze": "#####\n#...#\n#####"},
            ("envs.umaze.task", "exactly one goal"),
        ),
        (
            {"envs__umaze__task__maze": "#######\n#.#..G#\n#######"},
            ("envs.umaze.task", "cannot reach"),
        ),
    ],
)
def test_collect_refuses_bad_params_before_work(tmp_path, changes, fragments):
    params = params_with(tmp_path, **changes)
    out = tmp_path / "data"
    result = run(*collect_args(params, out), cwd=ROOT)
    assert_one_line_error(result, "collect: error:", *fragments)
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize(
    ("changes", "fragments"),
    [
        ({"seedz": [7]}, ("seedz: Extra inputs are not permitted",)),
        ({"envs__reacher__ppo__timestepz": 5}, ("envs.reacher.ppo.timestepz: Extra inputs are not permitted",)),
        ({"ppo_presets__mine": {"learning_rate": "fast"}}, ("ppo_presets.mine.learning_rate",)),
        ({"envs__umaze__ppo__schemes": ["sparse", "hand"]}, ("envs.umaze.ppo.schemes: hand not available",)),
        ({"envs__pendulum__ppo__schemes": ["cluster"]}, ("envs.pendulum.ppo.schemes: cluster not available",)),
        ({"envs__serpentine__ppo__schemes": ["sparse", "sparse"]}, ("envs.serpentine.ppo.schemes: a scheme",)),
        ({"envs__halfcheetah__ppo__input": "centred"}, ("envs.halfcheetah.ppo.input: centred is for maze kinds",)),
        ({"envs__reacher__online": None, "envs__reacher__ppo__schemes": ["potential_online"]},
         ("envs.reacher.online: potential_online needs an online block",)),
    ],
)  # fmt: skip
def test_the_first_stage_refuses_a_mistake_in_any_env_block(tmp_path, changes, fragments):
    """What a later stage would refuse (train_ppo, after the upstream stages ran for minutes to
    hours) is refused by check_params, for umaze (the env it runs) and for every other block alike;
    it writes nothing. (In-process: the stage's one-line form is cli.run's, checked below.)"""
    from stages import check_params

    out = tmp_path / "out"
    args = argparse.Namespace(params=str(params_with(tmp_path, **changes)), out=out / "params.ok", code=out / "code")
    with pytest.raises(ConfigError) as err:
        check_params.check(args, None)
    assert all(f in str(err.value) for f in fragments) and "\n" not in str(err.value), err.value
    assert not out.exists()


def test_the_first_stage_names_the_code_of_the_envs_kind_and_schemes(tmp_path):
    out = tmp_path / "out"
    result = run("stages.check_params", "--params", str(params_with(tmp_path, env="pendulum")),
                 "--out", str(out / "params.ok"), "--code", str(out / "code"), cwd=ROOT)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert (out / "params.ok").read_text() == "envs.pendulum: valid\n"
    kind = json.loads((out / "code" / "kind.json").read_text())
    schemes = json.loads((out / "code" / "schemes.json").read_text())
    assert kind["modules"] == ["pcrl.envs.pendulum"] and "pcrl/envs/pendulum.py" in kind["files"]
    assert not any(f in kind["files"] for f in ("pcrl/envs/gridworld.py", "pcrl/envs/antmaze.py"))
    listed = PARAMS["envs"]["pendulum"]["ppo"]["schemes"]
    assert schemes["modules"] == [f"pcrl.rl.rewards.{s}" for s in listed]
    assert "pcrl/rl/rewards/cluster.py" not in schemes["files"]


SMALL = {"envs__umaze__collect__trajectories": 6, "envs__umaze__collect__steps": 30, "envs__umaze__cpc__held_out": 0.5}
"""6 walks of 30 steps; CPC holds out 3 (the shipped share, 1 walk, holds fewer windows than a batch)."""


def small_data(tmp_path: Path) -> tuple[Path, Path]:
    params = params_with(tmp_path, **SMALL)
    out = tmp_path / "data"
    result = run(*collect_args(params, out), "--no-progress", cwd=ROOT)
    assert result.returncode == 0, result.stderr
    return params, out


@pytest.mark.parametrize("damage", ["truncate", "flip"])
def test_train_cpc_names_a_damaged_parquet_file(tmp_path, damage):
    params, data = small_data(tmp_path)
    parquet = data / "trajectories.parquet"
    blob = bytearray(parquet.read_bytes())
    if damage == "truncate":
        blob = blob[: len(blob) * 2 // 3]
    else:
        blob[len(blob) // 3] ^= 0x55
    parquet.write_bytes(bytes(blob))
    model = tmp_path / "models" / "cpc.pt"
    result = run(
        "stages.train_cpc",
        "--params",
        str(params),
        "--data",
        str(parquet),
        "--model",
        str(model),
        "--metrics",
        str(tmp_path / "m.json"),
        "--curve",
        str(tmp_path / "c.tsv"),
        cwd=ROOT,
    )
    assert_one_line_error(result, "train_cpc: error:", str(parquet))
    assert not model.exists() and not (tmp_path / "m.json").exists()


def test_inspect_names_a_truncated_mcap_file(tmp_path):
    _, data = small_data(tmp_path)
    mcap = data / "trajectories.mcap"
    ok = run("pcrl.data.inspect", str(mcap), str(data / "trajectories.parquet"), cwd=ROOT)
    assert ok.returncode == 0 and "6 trajectories, 180 steps" in ok.stdout
    mcap.write_bytes(mcap.read_bytes()[:-200])
    assert_one_line_error(run("pcrl.data.inspect", str(mcap), cwd=ROOT), "inspect: error:", str(mcap))


def pendulum_data(tmp_path: Path) -> tuple[Path, Path]:
    params = params_with(
        tmp_path, env="pendulum", envs__pendulum__collect__trajectories=4, envs__pendulum__collect__steps=40
    )
    out = tmp_path / "data"
    result = run(*collect_args(params, out), "--no-progress", cwd=ROOT)
    assert result.returncode == 0, result.stderr
    return params, out / "trajectories.parquet"


def test_control_collect_logs_the_ground_truth_and_the_collection_horizon(tmp_path):
    from pcrl.data.trajectories import read_parquet

    _, parquet = pendulum_data(tmp_path)
    data = read_parquet(parquet)
    assert len(data) == 160 and data.obs.shape == (160, 3) and data.action.shape == (160, 1)
    assert set(data.truth) == {"theta", "omega"}
    np.testing.assert_allclose(data.truth["theta"], np.arctan2(data.obs[:, 1], data.obs[:, 0]), atol=1e-6)
    assert data.t.max() == 39  # the collection horizon (40), not the task's (200)


@pytest.mark.parametrize("stage", ["cluster", "distance"])
def test_control_analysis_stages_name_a_damaged_parquet_file(tmp_path, stage):
    params, parquet = pendulum_data(tmp_path)
    parquet.write_bytes(parquet.read_bytes()[:-300])
    outputs = {
        "cluster": ["--clusters", "c.json", "--metrics", "m.json", "--figure", "f.png"],
        "distance": ["--metrics", "m.json", "--figure", "f.png", "--heatmap", "h.png"],
    }[stage]
    outputs = [str(tmp_path / o) if i % 2 else o for i, o in enumerate(outputs)]
    cpc = tmp_path / "cpc.pt"
    from pcrl.params import load_params
    from pcrl.representation.cpc import CPC, save_cpc

    cfg = load_params(params).active.cpc
    save_cpc(CPC((3,), cfg), cfg, str(cpc))
    result = run(f"stages.{stage}", "--params", str(params), "--data", str(parquet), "--cpc", str(cpc), *outputs,
                 cwd=ROOT)  # fmt: skip
    assert_one_line_error(result, f"{stage}: error:", str(parquet))
    assert not any((tmp_path / name).exists() for name in ("k.pkl", "c.json", "m.json", "f.png"))


def test_embedding_scheme_without_an_encoder_fails_before_training(tmp_path):
    params = params_with(tmp_path, env="pendulum")
    models, metrics = tmp_path / "models", tmp_path / "metrics"
    missing = tmp_path / "nosuch" / "cpc.pt"
    result = run("stages.train_ppo", "--params", str(params), "--clusters", str(tmp_path / "c.json"), "--cpc",
                 str(missing), "--models", str(models), "--metrics", str(metrics), cwd=ROOT)  # fmt: skip
    assert_one_line_error(result, "train_ppo: error:", str(missing), "train_cpc")
    assert not models.exists() and not metrics.exists()


def train_cpc_args(params: Path, data: Path, tmp_path: Path) -> list[str]:
    return [
        "stages.train_cpc",
        "--params",
        str(params),
        "--data",
        str(data / "trajectories.parquet"),
        "--model",
        str(tmp_path / "models" / "cpc.pt"),
        "--metrics",
        str(tmp_path / "cpc.json"),
        "--curve",
        str(tmp_path / "cpc.tsv"),
        "--no-progress",
    ]


@pytest.mark.parametrize(
    ("changes", "fragments"),
    [
        ({"envs__umaze__cpc__min_accuracy_ratio": 1000.0}, ("envs.umaze.cpc.min_accuracy_ratio: held-out", "× chance")),
        ({"envs__umaze__cpc__learning_rate": 50.0}, ("cpc.",)),  # collapses: at chance, or NaN
    ],
)
def test_an_encoder_that_did_not_learn_fails_train_cpc_and_writes_nothing(tmp_path, changes, fragments):
    _, data = small_data(tmp_path)
    params = params_with(tmp_path, **SMALL, **changes)
    result = run(*train_cpc_args(params, data, tmp_path), cwd=ROOT)
    assert_one_line_error(result, "train_cpc: error:", *fragments)
    assert not list(tmp_path.glob("cpc.*")) and not (tmp_path / "models" / "cpc.pt").exists()


def test_walks_that_never_meet_fail_train_cpc_with_the_key_to_change(tmp_path):
    """Two short walks on U-Maze that share no cell: no path joins them in the walks' graph, and a
    made-up distance between them would be worse than stopping."""
    small = dict(envs__umaze__collect__trajectories=2, envs__umaze__collect__steps=12)
    cpc = dict(envs__umaze__cpc__context_length=2, envs__umaze__cpc__predict_length=2, envs__umaze__cpc__batch_size=4,
               envs__umaze__cpc__min_accuracy_ratio=0.001)  # fmt: skip
    params = params_with(tmp_path, **small, **cpc)
    data = tmp_path / "data"
    assert run(*collect_args(params, data), "--no-progress", cwd=ROOT).returncode == 0
    result = run(*train_cpc_args(params, data, tmp_path), cwd=ROOT)
    assert_one_line_error(result, "train_cpc: error:", "cpc.geodesic.neighbours", "2 pieces")
    assert not list(tmp_path.glob("cpc.*")) and not (tmp_path / "models" / "cpc.pt").exists()
    joined = params_with(tmp_path, **small, **cpc, envs__umaze__cpc__geodesic__neighbours=2)
    assert run(*train_cpc_args(joined, data, tmp_path), cwd=ROOT).returncode == 0


def test_train_cpc_fits_a_temporal_head_that_embed_then_applies(tmp_path):
    """``geodesic: {method: temporal}``: the head is saved with the encoder, ``load_cpc`` rebuilds it
    (standardisation included) and the collected states span the diameter it was scaled to."""
    from pcrl.data.trajectories import read_parquet
    from pcrl.representation.cpc import embed, load_cpc

    _, parquet = pendulum_data(tmp_path)
    temporal = shipped(TemporalConfig, dimensions=3, fit_steps=40, batch_size=32).model_dump()
    cpc = dict(envs__pendulum__cpc__context_length=4, envs__pendulum__cpc__predict_length=4,
               envs__pendulum__cpc__min_accuracy_ratio=0.001, envs__pendulum__cpc__geodesic=temporal,
               envs__pendulum__cpc__held_out=0.5)  # fmt: skip
    params = params_with(tmp_path, env="pendulum", envs__pendulum__collect__trajectories=4,
                         envs__pendulum__collect__steps=40, **cpc)  # fmt: skip
    result = run(*train_cpc_args(params, parquet.parent, tmp_path), cwd=ROOT)
    assert result.returncode == 0, result.stderr
    fit = json.loads((tmp_path / "cpc.json").read_text())["geodesic"]
    assert set(fit) == {"diameter", "loss"} and fit["diameter"] > 0
    model = load_cpc(tmp_path / "models" / "cpc.pt")
    z = embed(model, read_parquet(parquet).obs)
    assert z.shape == (160, 3)
    assert np.isclose(np.linalg.norm(z[:, None] - z[None], axis=-1).max(), 2.0, rtol=1e-4)


@pytest.fixture(scope="module")
def loose_encoder(tmp_path_factory) -> tuple[Path, Path, Path]:
    """A CPC of one epoch on 6 short walks, its quality gate loosened: the params, the data and the
    checkpoint, trained once for the tests that damage a copy of it."""
    tmp_path = tmp_path_factory.mktemp("loose")
    _, data = small_data(tmp_path)
    loose = params_with(
        tmp_path,
        **SMALL,
        envs__umaze__cpc__epochs=1,
        envs__umaze__cpc__geodesic__neighbours=3,  # 6 short walks need not meet: latent neighbours join them
    )
    loose.write_text(loose.read_text().replace("min_accuracy_ratio: 3.0", "min_accuracy_ratio: 0.001"))
    assert run(*train_cpc_args(loose, data, tmp_path), cwd=ROOT).returncode == 0
    return loose, data, tmp_path / "models" / "cpc.pt"


@pytest.mark.parametrize("damage", ["constant", "nan"])
@pytest.mark.parametrize("stage", ["cluster", "distance"])
def test_analysis_stages_refuse_a_degenerate_encoder(loose_encoder, tmp_path, stage, damage):
    import torch

    params, data, trained = loose_encoder
    model = tmp_path / "cpc.pt"
    blob = torch.load(trained, weights_only=True)
    last = [k for k in blob["state_dict"] if k.startswith("encoder.") and k.endswith("weight")][-1]
    blob["state_dict"][last] = blob["state_dict"][last] * (0.0 if damage == "constant" else float("nan"))
    torch.save(blob, model)
    outputs = {"--metrics": tmp_path / "out.json", "--figure": tmp_path / "out.png"}
    if stage == "cluster":
        outputs["--clusters"] = tmp_path / "clusters.json"
    else:
        outputs["--heatmap"] = tmp_path / "heat.png"
    args = [f for k, v in outputs.items() for f in (k, str(v))]
    result = run(
        f"stages.{stage}", "--params", str(params), "--data", str(data / "trajectories.parquet"),
        "--cpc", str(model), *args, cwd=ROOT,
    )  # fmt: skip
    assert_one_line_error(result, f"{stage}: error:", str(model), "same point" if damage == "constant" else "finite")
    assert not any(path.exists() for path in outputs.values())


def aggregate_args(tmp_path: Path, runs: Path) -> tuple[list[str], list[Path]]:
    """The aggregate stage's command line over ``runs`` (the default env's committed metrics
    beside it), and its outputs."""
    committed = ROOT / "metrics" / "umaze"
    inputs = []
    for name in ("cpc", "distance", "walker"):
        (tmp_path / f"{name}.json").write_bytes((committed / f"{name}.json").read_bytes())
        inputs += [f"--{name}-metrics", str(tmp_path / f"{name}.json")]
    outputs = [tmp_path / "out" / n for n in ("headline.json", "summary.json", "summary.md", "curves", "diagnostics")]
    flags = ["--headline", "--summary", "--table", "--curves", "--diagnostics"]
    args = ["stages.aggregate", "--params", str(params_with(tmp_path)), "--runs", str(runs), *inputs]
    return args + [a for pair in zip(flags, map(str, outputs)) for a in pair], outputs


@pytest.mark.parametrize(
    ("remove", "fragments"),
    [
        (["seed1"], ("'sparse': [1]", "'cluster': [1]")),
        (["seed2/cluster.json", "seed2/cluster_curve.tsv"], ("'cluster': [2]",)),
    ],
)
def test_aggregate_names_the_missing_runs_in_one_line(tmp_path, remove, fragments):
    runs = tmp_path / "ppo"
    shutil.copytree(ROOT / "metrics" / "umaze" / "ppo", runs)
    args, outputs = aggregate_args(tmp_path, runs)
    complete = run(*args, cwd=ROOT)  # the same inputs with every run present: aggregated
    assert complete.returncode == 0, complete.stderr
    assert all(o.exists() for o in outputs)
    shutil.rmtree(tmp_path / "out")
    for name in remove:
        target = runs / name
        shutil.rmtree(target) if target.is_dir() else target.unlink()
    result = run(*args, cwd=ROOT)
    assert_one_line_error(result, "aggregate: error:", str(runs), "runs missing", "re-run train_ppo", *fragments)
    assert not (tmp_path / "out").exists()
