"""The warm stage runner (``warm_stages.py``) gives what ``python -m stages.<name>`` gives: the same
exit code and lines, the same output bytes; a run it times out is killed and the next one runs."""

import subprocess
import sys

import pytest
from conftest import ROOT
from test_stages import collect_args, params_with
from warm_stages import run_stage


def fresh(args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", *args], cwd=ROOT, capture_output=True, text=True, timeout=300)


def test_a_refusal_is_the_same_exit_code_and_line(tmp_path):
    args = collect_args(params_with(tmp_path, envs__umaze__collect__trajectories=-3), tmp_path / "data")
    warm, cold = run_stage(args), fresh(args)
    assert warm.returncode == cold.returncode == 1
    assert warm.stderr == cold.stderr and "envs.umaze.collect.trajectories" in warm.stderr
    assert warm.stdout == cold.stdout == ""


def test_a_run_writes_the_same_bytes(tmp_path):
    params = params_with(tmp_path, envs__umaze__collect__trajectories=6, envs__umaze__collect__steps=20)
    warm_out, cold_out = tmp_path / "warm", tmp_path / "cold"
    warm = run_stage([*collect_args(params, warm_out), "--no-progress"])
    cold = fresh([*collect_args(params, cold_out), "--no-progress"])
    assert warm.returncode == cold.returncode == 0, warm.stderr + cold.stderr  # stderr: the refusal's test
    names = sorted(p.name for p in cold_out.iterdir())
    assert sorted(p.name for p in warm_out.iterdir()) == names and "trajectories.parquet" in names
    for name in names:
        assert (warm_out / name).read_bytes() == (cold_out / name).read_bytes(), name


def test_a_run_past_its_timeout_is_killed_and_the_next_one_runs(tmp_path):
    params = params_with(tmp_path, envs__umaze__collect__trajectories=100_000)
    with pytest.raises(subprocess.TimeoutExpired):
        run_stage([*collect_args(params, tmp_path / "long"), "--no-progress"], timeout=3)
    assert not (tmp_path / "long" / "trajectories.parquet").exists()
    test_a_refusal_is_the_same_exit_code_and_line(tmp_path)
