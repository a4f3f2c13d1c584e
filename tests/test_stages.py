"""Each stage as a subprocess: bad input gives one clear line, exit 1, and no output."""

import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import ROOT

PARAMS = yaml.safe_load((ROOT / "params.yaml").read_text())


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", *args], cwd=cwd, capture_output=True, text=True, timeout=300)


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


def small_data(tmp_path: Path) -> tuple[Path, Path]:
    params = params_with(tmp_path, envs__umaze__collect__trajectories=6, envs__umaze__collect__steps=30)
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
    ok = run("pcrl.inspect", str(mcap), str(data / "trajectories.parquet"), cwd=ROOT)
    assert ok.returncode == 0 and "6 trajectories, 180 steps" in ok.stdout
    mcap.write_bytes(mcap.read_bytes()[:-200])
    assert_one_line_error(run("pcrl.inspect", str(mcap), cwd=ROOT), "inspect: error:", str(mcap))
