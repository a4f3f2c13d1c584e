"""Env kinds are a registry: a new kind is one module of ``pcrl/envs``, found by itself, and runs
through collect -> train_cpc -> cluster -> distance -> train_ppo with no stage edited; a module
that is not a complete kind stops every stage with one line naming it and the hook."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest
import yaml
from conftest import ROOT
from test_stages import assert_one_line_error

from pcrl.envs import KINDS
from pcrl.envs.kind import FAMILIES, Kind

pytestmark = pytest.mark.xdist_group("kinds")  # a module fixture: one worker runs the file

TOY_KIND = '''"""A toy kind: MountainCarContinuous with a sparse goal at the hilltop (a test's)."""

from __future__ import annotations

from typing import Literal

import numpy as np

from pcrl.config import Block, EnvBlock, PositiveInt
from pcrl.envs.task import ControlKind, SparseGoalTask


class HillTop(SparseGoalTask):
    env_id = "MountainCarContinuous-v0"
    truth_fields = ("x", "v")

    def at_goal(self, obs):
        return bool(obs[0] >= 0.45)

    def truth(self, obs):
        return {"x": float(obs[0]), "v": float(obs[1])}

    def goal_states(self, obs):
        return np.broadcast_to(np.array([0.45, 0.0], np.float32), (len(obs), 1, 2)).copy()

    def hand_reward(self, obs, action, next_obs):
        return next_obs[:, 0] - obs[:, 0]

    def goal_distance(self, obs):
        return np.maximum(0.45 - obs[:, 0], 0.0)


class ToyTask(Block):
    max_steps: PositiveInt


class ToyEnv(EnvBlock):
    kind: Literal["toy"]
    task: ToyTask


class Toy(ControlKind):
    name, config, env_class = "toy", ToyEnv, HillTop
    distance_label = "true distance to the hilltop"


KIND = Toy()
'''

TINY_PPO = {"timesteps": 256, "eval_every": 128, "eval_episodes": 2, "n_envs": 2, "n_steps": 64, "batch_size": 64,
            "n_epochs": 1, "workers": 1, "schemes": ["sparse", "hand", "raw", "embedding"]}  # fmt: skip


def project_copy(dest: Path) -> Path:
    """The project's code and params in ``dest`` (the stages run from there: ``python -m``)."""
    for package in ("pcrl", "stages"):
        shutil.copytree(ROOT / package, dest / package, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "params.yaml", dest / "params.yaml")
    return dest


def stage(repo: Path, name: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", f"stages.{name}", "--no-progress", *args], cwd=repo,
                          capture_output=True, text=True, timeout=600)  # fmt: skip


def ok(result: subprocess.CompletedProcess) -> str:
    assert result.returncode == 0, result.stderr[-3000:]
    return result.stdout


@pytest.fixture(scope="module")
def toy(tmp_path_factory) -> Path:
    """A project copy with the toy kind's module and an env block of it, through every stage."""
    repo = project_copy(tmp_path_factory.mktemp("toy"))
    (repo / "pcrl" / "envs" / "toy.py").write_text(TOY_KIND)
    params = yaml.safe_load((repo / "params.yaml").read_text())
    block = json.loads(json.dumps(params["envs"]["pendulum"]))  # the shared blocks of a control env
    block.update(kind="toy", task={"max_steps": 40}, textures=None)
    block["collect"].update(trajectories=12, steps=40)
    block["cpc"].update(epochs=1, context_length=4, predict_length=4, batch_size=16, min_accuracy_ratio=1.5,
                        geodesic=None)  # fmt: skip
    block["cluster"].update(states=200, tsne_perplexity=5.0)
    block["distance"]["pairs"] = 100
    block["ppo"].update(TINY_PPO)
    params["envs"]["toy"] = block
    params.update(env="toy", seeds=[0])
    (repo / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    data, models, metrics = repo / "data/toy", repo / "models/toy", repo / "metrics/toy"
    ok(stage(repo, "train_walker", "--out", str(models / "walker"), "--metrics", str(metrics / "walker.json")))
    ok(stage(repo, "collect", "--walker", str(models / "walker"), "--out", str(data),
             "--metrics", str(metrics / "collect.json")))  # fmt: skip
    ok(stage(repo, "train_cpc", "--data", str(data / "trajectories.parquet"), "--model", str(models / "cpc.pt"),
             "--metrics", str(metrics / "cpc.json"), "--curve", str(metrics / "cpc_curve.tsv")))  # fmt: skip
    common = ["--data", str(data / "trajectories.parquet"), "--cpc", str(models / "cpc.pt")]
    ok(stage(repo, "cluster", *common, "--clusters", str(models / "clusters.json"),
             "--metrics", str(metrics / "cluster.json"), "--figure", str(metrics / "clusters.png")))  # fmt: skip
    ok(stage(repo, "distance", *common, "--metrics", str(metrics / "distance.json"),
             "--figure", str(metrics / "distance.png"), "--heatmap", str(metrics / "to_goal.png")))  # fmt: skip
    ok(stage(repo, "train_ppo", "--clusters", str(models / "clusters.json"), "--cpc", str(models / "cpc.pt"),
             "--walker", str(models / "walker"), "--models", str(models / "ppo"),
             "--metrics", str(metrics / "ppo")))  # fmt: skip
    return repo


SHIPPED_KINDS = {"antmaze", "gridworld", "halfcheetah", "pendulum", "reacher"}


def test_the_shipped_kinds_are_found_by_themselves():
    """Each shipped kind is found from its module alone; a user's own kind beside them is welcome."""
    assert set(KINDS) >= SHIPPED_KINDS
    assert all(isinstance(k, Kind) and k.family in FAMILIES for k in KINDS.values())


def test_a_new_kind_runs_through_the_stages(toy):
    metrics = toy / "metrics" / "toy"
    assert pq.read_metadata(toy / "data/toy/trajectories.parquet").num_rows == 12 * 40
    assert json.loads((toy / "models/toy/clusters.json").read_text()) == {"cells": None}  # a control kind
    distance = json.loads((metrics / "distance.json").read_text())
    assert distance["pairs"] == 100 and -1 <= distance["latent"]["spearman"] <= 1
    for name in ("clusters.png", "distance.png", "to_goal.png"):
        assert (metrics / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    for scheme in TINY_PPO["schemes"]:
        record = json.loads((metrics / "ppo" / "seed0" / f"{scheme}.json").read_text())
        assert record["env"] == "toy" and record["config"]["task"] == {"max_steps": 40}
        assert 0 <= record["final"]["success_rate"] <= 1


def test_a_maze_scheme_is_refused_for_a_control_kind_in_one_line(toy):
    params = yaml.safe_load((toy / "params.yaml").read_text())
    params["envs"]["toy"]["ppo"]["schemes"] = ["sparse", "cluster"]
    bad = toy / "bad_params.yaml"
    bad.write_text(yaml.safe_dump(params, sort_keys=False))
    result = stage(toy, "train_ppo", "--params", str(bad), "--clusters", "x", "--cpc", "x", "--models", "m",
                   "--metrics", "m")  # fmt: skip
    assert_one_line_error(result, "envs.toy.ppo.schemes: cluster not available for kind 'toy'")


@pytest.mark.parametrize(
    ("edits", "message"),
    [
        ([("class Toy(ControlKind):", "class Toy:")], "pcrl.envs.toy: KIND is not a pcrl.envs.kind.Kind (got Toy)"),
        ([("class Toy(ControlKind):", "class Toy(Kind):"),
          ('env_class = "toy", ToyEnv, HillTop', 'family = "toy", ToyEnv, "control"')],
         "pcrl.envs.toy: kind 'toy' lacks the hook 'make_env'"),
        ([('    distance_label = "', '    distance_lable = "')],
         "pcrl.envs.toy: kind 'toy': unknown hook 'distance_lable' (hooks: cells, config, distance_label, env_class,"),
        ([('name, config, env_class = "toy", ToyEnv, HillTop', 'name, config = "toy", ToyEnv')],
         "pcrl.envs.toy: kind 'toy' lacks the hook 'env_class' (a SparseGoalTask subclass"),
        ([("    def goal_distance(self, obs):", "    def goal_distanse(self, obs):")],
         "pcrl.envs.toy: kind 'toy' lacks env_class.goal_distance()"),
        ([('    env_id = "MountainCarContinuous-v0"', '    env_name = "MountainCarContinuous-v0"'),
          ("    def hand_reward(self,", "    def hand_rewards(self,")],
         "pcrl.envs.toy: kind 'toy' lacks env_class.env_id, env_class.hand_reward()"),
        ([("import numpy as np", "import numpy as np\nimport no_such_package")],
         "pcrl.envs.toy: cannot import it (ModuleNotFoundError: No module named 'no_such_package')"),
        ([('name, config, env_class = "toy", ToyEnv', 'name, config, env_class = "pendulum", ToyEnv')],
         "pcrl.envs.toy: kind 'pendulum': its config needs the field kind: Literal['pendulum']"),
    ],
)  # fmt: skip
def test_a_module_that_is_not_a_complete_kind_stops_every_stage_in_one_line(tmp_path, edits, message):
    repo = project_copy(tmp_path)
    text = TOY_KIND.replace("from pcrl.envs.task import", "from pcrl.envs.kind import Kind\nfrom pcrl.envs.task import")
    for old, new in edits:
        assert old in text
        text = text.replace(old, new)
    assert text != TOY_KIND
    (repo / "pcrl" / "envs" / "toy.py").write_text(text)
    result = stage(repo, "collect", "--walker", "w", "--out", str(tmp_path / "out"), "--metrics", str(tmp_path / "c"))
    assert_one_line_error(result, message)
    assert not (tmp_path / "out").exists()


def test_a_users_new_kind_leaves_the_registry_tests_green(toy):
    """The tests that check the shipped kinds and params pass in a copy that holds one more kind
    (and an env block of it): they ask for the shipped ones, not for them alone."""
    shutil.copytree(ROOT / "tests", toy / "tests", ignore=shutil.ignore_patterns("__pycache__"), dirs_exist_ok=True)
    checks = ["tests/test_kinds.py::test_the_shipped_kinds_are_found_by_themselves",
              "tests/test_config.py::test_shipped_params_are_valid"]  # fmt: skip
    done = subprocess.run([sys.executable, "-m", "pytest", "-p", "no:xdist", "-p", "no:cacheprovider", "-q", *checks],
                          cwd=toy, capture_output=True, text=True, timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stdout[-3000:]
    assert "2 passed" in done.stdout
