"""The provenance check without a pipeline run: a missing record, a damaged one, an unknown env.
(``tests/test_pipeline.py`` records a real run and checks what an edit, a param and a hand-edited
metrics file make stale.)"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

from pcrl.errors import DataError
from pcrl.reporting.provenance import RECORD, check


@pytest.fixture
def project(tmp_path) -> Path:
    for package in ("pcrl", "stages"):
        shutil.copytree(ROOT / package, tmp_path / package, ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("dvc.yaml", "params.yaml"):
        shutil.copy(ROOT / name, tmp_path / name)
    (tmp_path / "metrics" / "umaze").mkdir(parents=True)
    return tmp_path


def test_without_a_record_the_env_is_unknown_and_its_summary_params_are_compared(project):
    (finding,) = check("umaze", project)
    assert finding.state == "unknown" and "no results either" in finding.why
    from pcrl.config import PpoConfig
    from pcrl.params import load_params

    summary = json.loads((ROOT / "metrics" / "umaze" / "summary.json").read_text())
    umaze = load_params(project / "params.yaml").envs["umaze"]  # as aggregate records them, from these params
    summary["params"] = umaze.model_dump(exclude={"ppo": set(PpoConfig.EXECUTION)})
    summary["params"]["cluster"]["k"] = 9
    (project / "metrics" / "umaze" / "summary.json").write_text(json.dumps(summary))
    (finding,) = check("umaze", project)
    assert finding.why.endswith("its summary.json was made with other params: cluster.k")
    summary["seeds"] = [0]
    (project / "metrics" / "umaze" / "summary.json").write_text(json.dumps(summary))
    (finding,) = check("umaze", project)
    assert finding.why.endswith("its summary.json was made with other params: cluster.k, seeds")


@pytest.mark.parametrize(
    "content",
    ["{not json", "[]", '{"stages": {}}', "[" * 100_000 + "]" * 100_000,
     '{"stages": {"collect": "collect"}, "runs": {}, "files": {}}',
     '{"stages": {"collect": {"outs": 3}}, "runs": {"sparse": {"keys": []}}, "files": {}}',
     '{"stages": {}, "runs": {}, "files": {}, "code": 7}'],
)  # fmt: skip
def test_a_damaged_record_is_one_error_naming_the_file(project, content):
    (project / "metrics" / "umaze" / RECORD).write_text(content)
    with pytest.raises(DataError, match=r"metrics/umaze/provenance.json: not a provenance record"):
        check("umaze", project)


def test_an_unknown_env_is_one_line():
    result = subprocess.run([sys.executable, "-m", "pcrl.reporting.provenance", "nosuch"], cwd=ROOT,
                            capture_output=True, text=True, timeout=300)  # fmt: skip
    assert result.returncode == 1 and result.stdout == ""
    assert result.stderr.strip().splitlines() == [
        "provenance: error: no env nosuch in params.yaml (known: umaze, four_rooms, block_maze, serpentine, umaze_far, "
            "four_rooms_far, pendulum, "
        "reacher, reacher_features, halfcheetah, antmaze)"
    ]


def test_an_envs_findings_do_not_depend_on_the_env_params_yaml_is_on(project):
    """A record of four_rooms made with ``env: four_rooms`` is checked on a HEAD whose params.yaml
    says ``env: umaze``: the ``env`` param is the checked env's own, never "stale: params env"."""
    shutil.copytree(ROOT / "metrics" / "four_rooms", project / "metrics" / "four_rooms")
    params = project / "params.yaml"
    params.write_text(re.sub(r"^env: \w+", "env: umaze", params.read_text(), count=1, flags=re.M))
    on_umaze = check("four_rooms", project)
    assert on_umaze and not any(re.search(r"params (.*, )?env\b(?!s)", f.why) for f in on_umaze), on_umaze
    params.write_text(params.read_text().replace("\nenv: umaze\n", "\nenv: four_rooms\n", 1))
    assert "\nenv: four_rooms\n" in params.read_text()
    assert check("four_rooms", project) == on_umaze


def git(*args: str, cwd: Path) -> str:
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, check=True).stdout.strip()


def test_a_record_is_dirty_for_a_params_edit_but_not_for_the_env_it_records(project):
    """Recording another env's pipeline sets params.yaml's ``env``: that alone is not ``+dirty``."""
    from pcrl.reporting.provenance import commit

    git("init", "-q", cwd=project)
    git("add", "-A", cwd=project)
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "copy", cwd=project)
    head = git("rev-parse", "HEAD", cwd=project)
    assert commit(project) == head
    params = project / "params.yaml"
    text = params.read_text()
    other = re.sub(r"^env: \w+", "env: four_rooms_far", text, count=1, flags=re.M)
    assert other != text
    params.write_text(other)
    assert commit(project) == head
    params.write_text(re.sub(r"^(seeds:.*\n- 0\n- 1\n)(- \d+\n)+", r"\1", text, count=1, flags=re.M))
    assert text != params.read_text() and commit(project) == head + "+dirty"
    params.write_text(text)
    (project / "pcrl" / "errors.py").write_text("# edited\n")
    assert commit(project) == head + "+dirty"
    assert commit(project, files=["pcrl/errors.py"]) == head + "+dirty"  # a file the record lists
    assert commit(project, files=["pcrl/atomic.py"]) == head  # an edit to a file no run executes: clean


def test_the_provenance_line_counts_an_env_current_only_when_every_stage_and_run_is():
    from pcrl.reporting.provenance import Finding
    from pcrl.reporting.tables.provenance import summarise

    findings = {
        "umaze": [Finding("umaze", "stage collect", "current"), Finding("umaze", "run sparse@0", "current")],
        "pendulum": [Finding("pendulum", "stage collect", "current"), Finding("pendulum", "run hand@0", "stale")],
        "reacher": [Finding("reacher", "all stages", "unknown")],
    }
    line = summarise(findings, {"umaze": "0123456789abcdef", "pendulum": "fedcba9876543210", "reacher": None})
    assert line.startswith("**1 of 3 envs**")
    assert "commit `0123456`;" in line and "fedcba9" not in line
    assert "stale: `pendulum`;" in line and "unknown: `reacher`." in line and "`umaze`" not in line
    findings["pendulum"][1] = Finding("pendulum", "run hand@0", "current")
    line = summarise(findings, {"umaze": "0123456789abcdef", "pendulum": "fedcba9876543210", "reacher": None})
    one_code = "one code version, this HEAD's (each file they execute byte for byte), at commits `0123456`, `fedcba9`;"
    assert one_code in line


def test_the_provenance_line_names_the_cpus_of_the_current_envs():
    from pcrl.reporting.provenance import Finding
    from pcrl.reporting.tables.provenance import summarise

    envs = ["umaze", "four_rooms", "block_maze", "serpentine", "reacher", "pendulum", "halfcheetah"]
    findings = {env: [Finding(env, "stage collect", "current")] for env in envs}
    findings["halfcheetah"] = [Finding("halfcheetah", "stage collect", "stale")]
    cpus = {env: "Intel Xeon (6/167/1)" for env in envs[:4]} | {"reacher": "AMD EPYC (26/2/1)", "pendulum": None,
                                                                 "halfcheetah": "AMD EPYC (26/2/1)"}  # fmt: skip
    line = summarise(findings, dict.fromkeys(envs, "0123456789abcdef"), cpus)
    cpu_part = ", on Intel Xeon (6/167/1) (4 envs), AMD EPYC (26/2/1) (`reacher`) and a CPU the record does not name"
    assert cpu_part + " (`pendulum`);" in line  # halfcheetah is stale: its CPU is not one the results come from


def test_the_provenance_line_says_which_results_were_computed_with_the_pinned_kernels():
    from pcrl import kernels
    from pcrl.reporting.provenance import Finding
    from pcrl.reporting.tables.provenance import cpu_label, summarise

    pinned = {"cpu": "AMD EPYC (25/1/1)", "kernels": {"native": False, "environment": dict(kernels.PINNED)}}
    native = {"cpu": "AMD EPYC (25/1/1)", "kernels": {"native": True, "environment": dict(kernels.PINNED)}}
    unpinned = {**kernels.PINNED, "MKL_CBWR": None}
    other = {"cpu": "AMD EPYC (25/1/1)", "kernels": {"native": False, "environment": unpinned}}
    assert cpu_label(pinned) == "AMD EPYC (25/1/1), pinned kernels"
    assert cpu_label(native) == cpu_label(other) == cpu_label({"cpu": "AMD EPYC (25/1/1)"}) == "AMD EPYC (25/1/1)"
    envs = {"umaze": pinned, "reacher": {"cpu": "Intel Xeon (6/167/1)"}}
    findings = {env: [Finding(env, "stage collect", "current")] for env in envs}
    line = summarise(findings, dict.fromkeys(envs, "0123456789abcdef"), {e: cpu_label(m) for e, m in envs.items()})
    assert "AMD EPYC (25/1/1), pinned kernels (`umaze`)" in line and "Intel Xeon (6/167/1) (`reacher`)" in line
    assert "the same bytes on any x86-64 CPU" in line
    unnamed = summarise(findings, dict.fromkeys(envs, "0123456789abcdef"), {"umaze": "X", "reacher": "Y"})
    assert "any x86-64" not in unnamed


def test_a_record_that_already_says_the_same_is_kept_with_the_commit_and_cpu_that_made_it(tmp_path):
    """``make repro`` in a clone records the same stages, runs and files on another commit (and
    maybe another CPU): the committed record stays, so ``git status`` stays clean."""
    from pcrl.reporting.provenance import write_record

    path = tmp_path / RECORD
    first = {"commit": "aaa", "machine": {"cpu": "Intel"}, "stages": {"collect": {"outs": {"x": "1"}}}, "runs": {},
             "files": {"pcrl/a.py": "2"}}  # fmt: skip
    assert write_record(path, first)
    again = {**first, "commit": "bbb", "machine": {"cpu": "AMD"}}
    assert not write_record(path, again)
    assert json.loads(path.read_text())["commit"] == "aaa"
    moved = {**again, "stages": {"collect": {"outs": {"x": "3"}}}}
    assert write_record(path, moved)
    assert json.loads(path.read_text()) == moved


def test_a_new_kind_or_scheme_module_changes_no_findings_and_an_edit_to_the_envs_kind_does(project):
    """Each stage's code is what it imports plus its env's kind and schemes (pcrl/registry_code.py):
    a user's new kind and scheme modules leave umaze's findings as they were; an edit to another
    kind's module too; an edit to umaze's own kind makes the stages that run it stale. A record
    made when the stages depended on every module of the registries (it lists more files) is current."""
    from test_kinds import TOY_KIND

    from pcrl.reporting.provenance import record

    path = project / "metrics" / "umaze" / RECORD
    made = record("umaze", project, models=project / "models")
    made["stages"]["collect"]["code"].append("pcrl/envs/reacher.py")  # a wider dep of an earlier day
    made["files"]["pcrl/envs/reacher.py"] = "0" * 16
    path.write_text(json.dumps(made))
    before = check("umaze", project)
    assert {f.state for f in before if f.what.startswith("stage")} == {"current"}
    (project / "pcrl" / "envs" / "toy.py").write_text(TOY_KIND)
    rewards = project / "pcrl" / "rl" / "rewards"
    (rewards / "mine.py").write_text((rewards / "sparse.py").read_text().replace('Scheme("sparse"', 'Scheme("mine"'))
    reacher = project / "pcrl" / "envs" / "reacher.py"
    reacher.write_text(reacher.read_text() + "# an edit\n")
    assert check("umaze", project) == before
    gridworld = project / "pcrl" / "envs" / "gridworld.py"
    gridworld.write_text(gridworld.read_text() + "# an edit\n")
    after = {f.what: f for f in check("umaze", project)}
    assert after["stage collect"].state == "stale" and "code pcrl/envs/gridworld.py" in after["stage collect"].why
    assert after["stage train_walker"].state == "current"  # it runs no kind


def test_restamp_names_head_as_the_code_of_a_current_record_and_leaves_an_edited_one(project):
    """A record made at one commit, checked at a later one that left its files as they were:
    ``--restamp`` names the later commit as its code; with a listed file edited (uncommitted, or
    committed: then stale) it leaves the record as it was."""
    from pcrl.reporting.provenance import record, restamp

    git("init", "-q", cwd=project)
    git("add", "-A", cwd=project)
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "copy", cwd=project)
    made_at = git("rev-parse", "HEAD", cwd=project)
    path = project / "metrics" / "umaze" / RECORD
    made = record("umaze", project, models=project / "models")
    assert made["commit"] == made["code"] == made_at
    for run in made["runs"].values():  # as if its runs were trained (their receipts are not in the project)
        run["keys"] = dict.fromkeys(run["keys"], "a run key")
    path.write_text(json.dumps(made))
    (project / "notes.txt").write_text("a later commit that executes the same code\n")
    git("add", "-A", cwd=project)
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "later", cwd=project)
    later = git("rev-parse", "HEAD", cwd=project)
    assert {f.state for f in check("umaze", project)} == {"current"}
    assert restamp("umaze", project) == later
    stamped = json.loads(path.read_text())
    assert stamped == {**made, "code": later} and stamped["commit"] == made_at
    sparse = project / "pcrl" / "rl" / "rewards" / "sparse.py"
    assert "pcrl/rl/rewards/sparse.py" in made["files"]
    sparse.write_text(sparse.read_text() + "# an edit\n")
    assert restamp("umaze", project) is None and json.loads(path.read_text()) == stamped  # stale now
    dirty = record("umaze", project, models=project / "models")  # a run on the edited, uncommitted file
    dirty["runs"] = made["runs"]
    path.write_text(json.dumps(dirty))
    assert dirty["code"] == later + "+dirty" and {f.state for f in check("umaze", project)} == {"current"}
    assert restamp("umaze", project) is None and json.loads(path.read_text()) == dirty  # HEAD lacks the edit
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qam", "edit", cwd=project)
    assert restamp("umaze", project) == git("rev-parse", "HEAD", cwd=project)  # now it holds it
    (project / "metrics" / "four_rooms").mkdir()
    assert restamp("four_rooms", project) is None  # no record


def test_the_provenance_line_names_one_commit_when_every_record_names_one_code():
    from pcrl.reporting.provenance import Finding
    from pcrl.reporting.tables.provenance import summarise

    findings = {env: [Finding(env, "stage collect", "current")] for env in ("umaze", "pendulum", "reacher")}
    findings["reacher"] = [Finding("reacher", "stage collect", "stale")]
    commits = {"umaze": "0123456789abcdef", "pendulum": "fedcba9876543210", "reacher": "aaaaaaaaaaaaaaaa"}
    one = summarise(findings, commits, None, {"umaze": "bbbbbbbbbbbb", "pendulum": "bbbbbbbbbbbb", "reacher": "c" * 12})
    one_commit = "; they ran on the code of commit `bbbbbbb` (every file they execute, byte for byte); stale: `reacher`"
    assert one_commit + "." in one
    assert "0123456" not in one and "fedcba9" not in one
    two = summarise(findings, commits, None, {"umaze": "bbbbbbbbbbbb", "pendulum": "dddddddddddd"})
    assert "at commits `0123456`, `fedcba9`" in two and "bbbbbbb" not in two
    before_codes = summarise(findings, commits, None, {"umaze": "bbbbbbbbbbbb", "pendulum": None})
    assert before_codes == two
