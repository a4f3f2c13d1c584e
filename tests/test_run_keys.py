"""A PPO run's key is what the run executes: the modules it imports, its settings, seed, scheme and
input files; not the env's name, the schemes beside it, the reporting code or the other schemes."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import pytest
from conftest import ROOT

from pcrl.params import load_params
from pcrl.rl.ppo import RunSpec
from pcrl.rl.receipts import code_digest, run_key, run_modules

PARAMS = load_params(ROOT / "params.yaml")


def spec(env: str, scheme: str, seed: int = 0) -> RunSpec:
    cfg = PARAMS.envs[env]
    return RunSpec(cfg, cfg.ppo, scheme, seed)


def digest_of(spec: RunSpec, root: Path) -> str:
    return code_digest.__wrapped__(run_modules(spec), root)  # uncached: the files change under it


@pytest.fixture
def code(tmp_path) -> Path:
    for package in ("pcrl", "stages"):
        shutil.copytree(ROOT / package, tmp_path / package, ignore=shutil.ignore_patterns("__pycache__"))
    return tmp_path


def append(path: Path, text: str = "# an edit\n") -> None:
    with open(path, "a") as f:
        f.write(text)


def test_the_run_modules_are_the_runner_its_scheme_and_its_kind():
    assert run_modules(spec("umaze", "cluster")) == (
        "pcrl.rl.ppo", "pcrl.rl.sweep", "pcrl.rl.rewards.cluster", "pcrl.envs.gridworld",
    )  # fmt: skip


@pytest.mark.parametrize(
    ("edited", "changes"),
    [
        ("pcrl/reporting/report.py", set()),
        ("pcrl/reporting/plotting.py", set()),
        ("pcrl/reporting/tables/gridworld.py", set()),
        ("pcrl/analysis/summary.py", set()),
        ("stages/train_ppo.py", set()),
        ("pcrl/envs/pendulum.py", set()),  # another kind
        ("pcrl/rl/rewards/hand.py", set()),  # a scheme U-Maze does not train
        ("pcrl/rl/rewards/sparse.py", {"sparse"}),
        ("pcrl/rl/rewards/cluster.py", {"cluster", "cluster_bonus"}),  # cluster_bonus imports cluster
        ("pcrl/envs/gridworld.py", {"sparse", "cluster", "cluster_bonus"}),
        ("pcrl/rl/ppo.py", {"sparse", "cluster", "cluster_bonus"}),
        ("pcrl/rl/sweep.py", {"sparse", "cluster", "cluster_bonus"}),  # it writes the runs' files
    ],
)
def test_an_edit_changes_the_keys_of_the_runs_that_execute_it(code, edited, changes):
    schemes = ("sparse", "cluster", "cluster_bonus")
    before = {s: digest_of(spec("umaze", s), code) for s in schemes}
    append(code / edited)
    after = {s: digest_of(spec("umaze", s), code) for s in schemes}
    assert {s for s in schemes if before[s] != after[s]} == changes


def test_a_new_scheme_module_changes_no_key(code):
    before = digest_of(spec("pendulum", "embedding"), code)
    (code / "pcrl" / "rl" / "rewards" / "mine.py").write_text("SCHEME = None\n")
    assert digest_of(spec("pendulum", "embedding"), code) == before


def test_the_key_leaves_out_the_env_name_the_scheme_list_and_where_runs_execute():
    reacher, twin = PARAMS.envs["reacher"], PARAMS.envs["reacher_features"]
    assert reacher.ppo.schemes != twin.ppo.schemes  # the two blocks differ in their scheme lists only
    for scheme in set(reacher.ppo.schemes) & set(twin.ppo.schemes) - {"embedding"}:  # no CPC file needed
        assert run_key(spec("reacher", scheme)) == run_key(spec("reacher_features", scheme))
    moved = dataclasses.replace(
        spec("umaze", "sparse"), ppo=PARAMS.envs["umaze"].ppo.model_copy(update={"workers": 7, "backend": "ray"})
    )
    assert run_key(moved) == run_key(spec("umaze", "sparse"))


def test_the_key_follows_the_settings_the_seed_and_the_inputs(tmp_path):
    base = spec("umaze", "cluster")
    lr = dataclasses.replace(base, ppo=base.ppo.model_copy(update={"learning_rate": 1e-3}))
    assert len({run_key(base), run_key(lr), run_key(spec("umaze", "cluster", seed=1))}) == 3
    cpc = tmp_path / "cpc.pt"
    cpc.write_bytes(b"one")
    first = run_key(dataclasses.replace(base, cpc=cpc))
    cpc.write_bytes(b"two")
    assert run_key(dataclasses.replace(base, cpc=cpc)) != first
