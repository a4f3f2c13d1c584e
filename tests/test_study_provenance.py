"""A study's record says what made its committed output, and the check names what HEAD changed since."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import yaml
from conftest import ROOT

from pcrl.errors import DataError
from pcrl.reporting import study_provenance
from pcrl.reporting.study_provenance import STUDIES, Part, check_studies, record_path, record_study, study_files
from studies.runner import Stages

MODULE = "studies.latent_seeds"


@pytest.fixture
def root(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A copy of the project's code, params.yaml and U-Maze's pipeline record, with one study output."""
    for folder in ("pcrl", "stages", "studies"):
        shutil.copytree(ROOT / folder, tmp_path / folder, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "params.yaml", tmp_path / "params.yaml")
    (tmp_path / "metrics" / "umaze").mkdir(parents=True)
    shutil.copy(ROOT / "metrics" / "umaze" / "provenance.json", tmp_path / "metrics" / "umaze" / "provenance.json")
    (tmp_path / "metrics" / "study.json").write_text('{"umaze": 1}\n')
    monkeypatch.setattr(study_provenance, "STUDIES", {MODULE: ("metrics/study.json",)})
    monkeypatch.setattr(study_provenance, "OUTPUT_PARTS", {"metrics/study.json": study_provenance._keys})
    return tmp_path


def record(root: Path, params: Path | None = None, reads: tuple[str, ...] = (), env: str | None = "umaze",
           schemes: tuple[str, ...] = ("potential",)) -> Path:  # fmt: skip
    part = Part(keys=["envs.umaze", "statistics"], env=env, schemes=schemes, stages=("train_cpc",), reads=reads)
    return record_study(root / "metrics" / "study.json", MODULE, {"umaze": part},
                        params_file=params or root / "params.yaml", root=root)  # fmt: skip


def states(root: Path, monkeypatch: pytest.MonkeyPatch) -> list[tuple[str, str, str]]:
    monkeypatch.setattr(study_provenance, "check", lambda env, r: [])  # the env's own check: not this test's
    return [(f.what, f.state, f.why) for f in check_studies(root)]


def test_a_fresh_record_is_current_and_names_its_commit(root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = record(root)
    assert path == root / "metrics" / "study.study.json"
    part = json.loads(path.read_text())["parts"]["umaze"]
    assert part["command"].startswith(f"python -m {MODULE}")
    assert "pcrl/representation/cpc.py" in part["code"] and "stages/train_cpc.py" in part["code"]
    assert "studies/latent_seeds.py" in part["code"] and "studies/runner.py" in part["code"]
    assert part["outputs"] == {"study.json": study_provenance.file_digest(root / "metrics" / "study.json")}
    [(what, state, why)] = states(root, monkeypatch)
    assert (what, state) == ("metrics/study.json [umaze]", "current") and why.startswith("made at ")


def test_an_edit_to_code_it_runs_makes_it_stale_and_one_it_does_not_leaves_it(
    root: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    record(root)
    bench = root / "pcrl" / "reporting" / "metrics_diff.py"  # no stage of the study imports it
    bench.write_text(bench.read_text() + "\n# edited\n")
    assert states(root, monkeypatch)[0][1] == "current"
    cpc = root / "pcrl" / "representation" / "cpc.py"
    cpc.write_text(cpc.read_text() + "\n# edited\n")
    [(_, state, why)] = states(root, monkeypatch)
    assert state == "stale" and "code pcrl/representation/cpc.py" in why
    stage = root / "stages" / "train_cpc.py"  # an import it did not have: the closure is found again
    stage.write_text(stage.read_text() + "\nimport pcrl.reporting.metrics_diff  # noqa: E402,F401\n")
    assert "+pcrl/reporting/metrics_diff.py" in states(root, monkeypatch)[0][2]


@pytest.mark.parametrize("env", ["umaze", None])
def test_with_its_env_only_that_kind_and_its_schemes_count(root: Path, monkeypatch: pytest.MonkeyPatch, env) -> None:
    """As a stage's code deps do (pcrl/registry_code.py); without an env, every kind and scheme."""
    record(root, env=env)
    for other in ("pcrl/envs/pendulum.py", "pcrl/rl/rewards/potential_online.py"):
        (root / other).write_text((root / other).read_text() + "\n# edited\n")
    assert states(root, monkeypatch)[0][1] == ("current" if env else "stale")
    maze = root / "pcrl" / "envs" / "maze.py"  # U-Maze's kind
    maze.write_text(maze.read_text() + "\n# edited\n")
    [(_, state, why)] = states(root, monkeypatch)
    assert state == "stale" and "pcrl/envs/maze.py" in why


def test_code_edited_while_the_study_ran_refuses_the_record(root: Path) -> None:
    started = study_provenance._code_now(root)
    cpc = root / "pcrl" / "representation" / "cpc.py"
    cpc.write_text(cpc.read_text() + "\n# edited\n")
    with pytest.raises(DataError, match="pcrl/representation/cpc.py: changed while studies.latent_seeds ran"):
        part = Part(keys=["envs.umaze"], stages=("train_cpc",))
        record_study(root / "metrics" / "study.json", MODULE, {"umaze": part},
                     params_file=root / "params.yaml", root=root, started=started)  # fmt: skip
    assert not record_path(root / "metrics" / "study.json").exists()


def test_a_params_key_it_read_or_an_edited_output_makes_it_stale(root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    record(root)
    raw = yaml.safe_load((root / "params.yaml").read_text())
    raw["envs"]["umaze"]["ppo"]["schemes"] = ["sparse"]  # a study sets its own schemes
    raw["envs"]["umaze"]["ppo"]["workers"] = 1  # where runs execute
    raw["envs"]["four_rooms"]["cpc"]["epochs"] = 1  # a block it did not read
    (root / "params.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    assert states(root, monkeypatch)[0][1] == "current"
    raw["envs"]["umaze"]["cpc"]["epochs"] += 1
    (root / "params.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    [(_, state, why)] = states(root, monkeypatch)
    assert state == "stale" and "params envs.umaze" in why
    (root / "metrics" / "study.json").write_text('{"umaze": 2}\n')
    assert "its files differ from what it wrote: study.json" in states(root, monkeypatch)[0][2]


@pytest.mark.parametrize("schemes", [("potential",), ("sparse", "potential_online")])
def test_the_online_block_counts_only_for_a_part_that_trains_an_online_scheme(
    root: Path, monkeypatch: pytest.MonkeyPatch, schemes: tuple[str, ...]
) -> None:
    record(root, schemes=schemes)
    raw = yaml.safe_load((root / "params.yaml").read_text())
    serpentine = raw["envs"]["serpentine"]["online"]
    raw["envs"]["umaze"]["online"] = {**serpentine, "every": serpentine["every"] + 1}
    (root / "params.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    [(_, state, why)] = states(root, monkeypatch)
    if "potential_online" in schemes:
        assert state == "stale" and "params envs.umaze" in why
    else:  # its CPC and PPO runs read no online key
        assert state == "current", why


def test_a_rerun_of_the_env_it_read_makes_it_stale(root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    record(root, reads=("umaze",))
    assert states(root, monkeypatch)[0][1] == "current"
    env_record = root / "metrics" / "umaze" / "provenance.json"
    data = json.loads(env_record.read_text())
    data["commit"] = "another"  # where it was made says nothing of what it holds
    env_record.write_text(json.dumps(data))
    assert states(root, monkeypatch)[0][1] == "current"
    data["runs"]["sparse"]["keys"]["0"] = "0" * 64
    env_record.write_text(json.dumps(data))
    [(_, state, why)] = states(root, monkeypatch)
    assert state == "stale" and "umaze's pipeline results changed since it read them" in why


def test_parts_of_other_runs_are_kept_and_an_output_without_a_record_is_unknown(
    root: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (root / "metrics" / "study.json").write_text('{"umaze": 1, "four_rooms": 1}\n')
    record_study(root / "metrics" / "study.json", MODULE, {"four_rooms": Part(keys=["envs.four_rooms"])},
                 params_file=root / "params.yaml", root=root)  # fmt: skip
    record(root)
    assert sorted(json.loads(record_path(root / "metrics" / "study.json").read_text())["parts"]) == [
        "four_rooms",
        "umaze",
    ]
    record_path(root / "metrics" / "study.json").unlink()
    [(what, state, why)] = states(root, monkeypatch)
    assert (what, state) == ("metrics/study.json", "unknown") and why.startswith("no record")


def test_a_part_the_output_holds_without_a_record_is_unknown(root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """An output of several parts (one env per key) where only one run kept a record: each other
    part is ``unknown`` on its own line, not hidden behind the recorded part's ``current``."""
    record(root)
    (root / "metrics" / "study.json").write_text('{"umaze": 1, "four_rooms": 1, "serpentine": 1}\n')
    found = {what: (state, why) for what, state, why in states(root, monkeypatch)}
    assert found["metrics/study.json [umaze]"][0] == "stale"  # the file it wrote changed
    for part in ("four_rooms", "serpentine"):
        state, why = found[f"metrics/study.json [{part}]"]
        assert state == "unknown" and why.startswith("no record of this part")
    (root / "metrics" / "study.json").write_text("{")
    with pytest.raises(DataError, match=r"study\.json: not a study output"):
        states(root, monkeypatch)


def test_a_damaged_record_is_one_error_naming_it(root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = record(root)
    for damage in ("[]", '{"study": "x", "parts": {"umaze": {"code": 1}}}', "{"):
        path.write_text(damage)
        with pytest.raises(DataError, match="study.study.json: not a study record"):
            states(root, monkeypatch)


def test_a_study_runs_only_the_stages_it_lists(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="stage train_ppo is not among this study's stages"):
        Stages("collect").run("train_ppo", tmp_path / "params.yaml")


def test_every_study_is_registered_with_outputs_that_are_committed() -> None:
    not_studies = ("__init__", "__main__", "runner")
    modules = {f"studies.{p.stem}" for p in (ROOT / "studies").glob("*.py") if p.stem not in not_studies}
    assert set(STUDIES) == modules
    for module, outputs in STUDIES.items():
        assert study_files(module, ())  # the module and what it imports resolve
        for output in outputs:
            assert (ROOT / output).exists(), output
    assert set(study_provenance.OUTPUT_PARTS) <= {o for outputs in STUDIES.values() for o in outputs}


def test_a_part_of_a_keyed_output_is_its_own_entry_not_the_whole_file(root: Path, monkeypatch) -> None:
    """A study run an env at a time into one file: the next env's run rewrites the file and keeps
    the first env's entry as it was, which stays current; an edit to that entry makes it stale."""
    monkeypatch.setattr(study_provenance, "KEYED", {"metrics/study.json": 1})
    out = root / "metrics" / "study.json"
    record(root)
    out.write_text('{"four_rooms": 2, "umaze": 1}\n')
    other = Part(keys=["envs.four_rooms"], env="four_rooms", stages=("train_cpc",))
    record_study(out, MODULE, {"four_rooms": other}, params_file=root / "params.yaml", root=root)
    parts = json.loads(record_path(out).read_text())["parts"]
    assert set(parts["umaze"]["outputs"]) == {"study.json#umaze"}
    assert [s for _, s, _ in states(root, monkeypatch)] == ["current", "current"]
    out.write_text('{"four_rooms": 2, "umaze": 3}\n')
    found = {what: (state, why) for what, state, why in states(root, monkeypatch)}
    assert found["metrics/study.json [four_rooms]"][0] == "current"
    state, why = found["metrics/study.json [umaze]"]
    assert state == "stale" and why.endswith("; its files differ from what it wrote: study.json#umaze")
