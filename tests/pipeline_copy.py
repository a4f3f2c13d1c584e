"""The end-to-end tests' workspace: a git copy of the repo with tiny budgets and 2 seeds, and the
commands they run in it (``test_pipeline.py`` runs U-Maze in one, ``test_pipeline_switch.py``
switches another between envs, so that the two xdist workers share the end-to-end time)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import yaml
from conftest import ROOT, TEST_ENV

from pcrl.params_trace import TRACE_ENV
from pcrl.reporting import provenance

TINY = {  # one process each: the suite's two workers keep both cores busy (the pools: test_backends, test_exploration)
    "collect": {"trajectories": 16, "steps": 30, "workers": 1},
    "cpc": {"epochs": 1, "batch_size": 16, "min_accuracy_ratio": 1.5},  # the gate at toy budgets: above chance
    "cluster": {"tsne_perplexity": 5.0},
    "distance": {"pairs": 200},
    "ppo": {
        "timesteps": 1024,
        "eval_every": 512,
        "eval_episodes": 10,
        "n_envs": 2,
        "n_steps": 64,
        "batch_size": 64,
        "n_epochs": 2,
        "workers": 1,
    },
}
TINY_TEXTURES = {"size": 16, "collect": {"trajectories": 6, "steps": 30, "hold_steps": 1}, "probe": {"states": 40}}
TINY_TEXTURE_CPC = {"epochs": 1, "context_length": 4, "predict_length": 3, "window_stride": 1,
                    "min_accuracy_ratio": 0.01, "held_out": 0.5}  # fmt: skip

TRACE = ".params-trace.tsv"
"""Every stage run in the copy appends the params keys it reads here (``pcrl.params_trace``)."""
PROVENANCE = [sys.executable, "-m", "pcrl.reporting.provenance"]


def tiny_params() -> dict[str, Any]:
    """The shipped params.yaml on :data:`TEST_ENV` with every env's budgets cut to :data:`TINY`."""
    params = {**yaml.safe_load((ROOT / "params.yaml").read_text()), "env": TEST_ENV}
    params["seeds"] = [0, 1]
    for env in params["envs"].values():
        for block, values in TINY.items():
            env[block].update(values)
        if env["kind"] == "gridworld":  # 16 walks need not meet: latent neighbours join them
            env["cpc"]["geodesic"]["neighbours"] = 3
            env["collect"]["steps"] = 60  # walks of 30 steps: a 1-epoch CPC hardly generalises to the held-out ones
        if env["kind"] != "gridworld":  # trajectories of 30 steps: shorter windows
            env["cpc"].update(context_length=4, predict_length=4, window_stride=2)
            env["cluster"]["states"] = 200
        if env["kind"] == "halfcheetah":  # evaluation episodes of 1000 steps would dominate the run
            env["task"]["max_steps"] = 60
        if env["kind"] == "antmaze":  # a walker of a few updates, 2 walker steps per direction
            env["walker"].update(timesteps=512, n_envs=2, n_steps=256, batch_size=64, n_epochs=1, quality_steps=40)
            env["task"].update(low_level_steps=2, max_steps=20)
            env["collect"].update(trajectories=8, hold_steps=5)
            env["ppo"].update(eval_episodes=4)
            env["cpc"]["geodesic"].update(fit_steps=50, batch_size=64)  # the temporal head: a few TD steps
            env["cpc"]["min_accuracy_ratio"] = 0.01  # a walker of 512 steps barely moves the ant: CPC sees
            # near-identical states and sits at chance (the gate's own tests are in test_stages.py)
    textures = params["envs"]["pendulum"]["textures"]
    for key, value in {**TINY_TEXTURES, "cpc": TINY_TEXTURE_CPC}.items():  # every key stays spelled out
        textures[key] = {**textures[key], **value} if isinstance(value, dict) else value
    return params


def copy_repo(dest: Path) -> dict[str, Any]:
    """Copies the tracked (and new, not ignored) files but committed results into ``dest``, a new
    git repository; returns :func:`tiny_params`, which the caller writes and commits."""
    files = subprocess.run(
        ["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    for name in files:
        if (ROOT / name).is_file() and not name.startswith(("metrics/", "dvc.lock")):
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, dest / name)
    sh("git", "init", "-q", cwd=dest)
    return tiny_params()


def write_params(repo: Path, params: dict[str, Any]) -> None:
    (repo / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))


def commit(repo: Path) -> None:
    sh("git", "add", "-A", cwd=repo)
    sh("git", "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "copy", cwd=repo)


def sh(*cmd: str, cwd: Path) -> subprocess.CompletedProcess:
    """Runs ``cmd`` in the copy with this venv's tools on PATH and the params trace on; asserts exit 0."""
    result = subprocess.run(cmd, cwd=cwd, env=tool_env(cwd), capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, f"{' '.join(cmd)}\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
    return result


def tool_env(cwd: Path) -> dict[str, str]:
    return {
        **os.environ,
        "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
        TRACE_ENV: str(cwd / TRACE),
    }


def read_trace(path: Path) -> dict[str, set[str]]:
    """``{stage: keys read}`` from a trace file (``pcrl.params_trace``: one ``stage\tkey`` per line)."""
    reads: dict[str, set[str]] = {}
    for line in path.read_text().splitlines():
        stage, key = line.split("\t")
        reads.setdefault(stage, set()).add(key)
    return reads


def ran(out: str) -> list[str]:
    """The stages a ``dvc repro``'s output says it ran."""
    return re.findall(r"Running stage '([\w@]+)'", out)


def status_lines(repo: Path) -> list[str]:
    """``dvc status``'s report, one stripped line each."""
    return [line.strip() for line in sh("dvc", "status", cwd=repo).stdout.splitlines() if line.strip()]


def stage_commands(repo: Path, env: str) -> dict[str, list[str]]:
    """Each stage's command line from ``dvc.yaml``, templated on ``env`` (``python -m stages.x ...``)."""
    commands = {}
    for name, stage in provenance.stages(repo).items():
        cmd = stage["cmd"].replace("${env}", env).split()
        assert cmd[:2] == ["python", "-m"], cmd
        commands[name] = cmd[2:]
    return commands


RUN_STAGES = r"""
import json, os, runpy, sys, tempfile
results, out = {}, os.fdopen(os.dup(1), "w")
for stage, argv in json.loads(sys.argv[1]).items():
    sys.argv = list(argv)  # runpy puts the module's file first, as `python -m` does
    with tempfile.TemporaryFile() as err, tempfile.TemporaryFile() as printed:
        saved = os.dup(1), os.dup(2)
        os.dup2(printed.fileno(), 1)
        os.dup2(err.fileno(), 2)
        try:
            runpy.run_module(argv[0], run_name="__main__", alter_sys=True)
            code = 0
        except SystemExit as exit:
            code = exit.code
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
        err.seek(0)
        printed.seek(0)
        results[stage] = [code, err.read().decode(), printed.read().decode()]
out.write(json.dumps(results))
"""
"""Runs each stage's CLI as ``python -m`` would, one after another in one interpreter (the imports
paid once), and prints ``{stage: [exit code, its stderr, its stdout]}`` as JSON."""
