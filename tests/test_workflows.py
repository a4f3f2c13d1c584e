"""The GitHub workflows: safe to run on strangers' pull requests (zizmor, offline) and split so that
the job that runs a pull request's code holds no write token."""

import re
import shutil
import subprocess

import pytest
import yaml
from conftest import ROOT

WORKFLOWS = ROOT / ".github" / "workflows"


def zizmor(folder) -> subprocess.CompletedProcess:
    exe = shutil.which("zizmor")
    if exe is None:
        pytest.fail("zizmor is not installed (it is in requirements.lock)")
    return subprocess.run(
        [exe, "--offline", "--min-severity", "medium", "--no-progress", str(folder)], capture_output=True, text=True
    )


def load(name: str) -> dict:
    data = yaml.safe_load((WORKFLOWS / name).read_text())
    data["on"] = data.pop(True, data.get("on"))  # YAML 1.1 reads the key `on` as True
    return data


def test_zizmor_reports_no_medium_or_high_finding():
    result = zizmor(WORKFLOWS)
    assert result.returncode == 0, result.stdout + result.stderr


def test_zizmor_catches_what_it_should(tmp_path):
    """The check can fail: the old workflow's template injection and unpinned action are findings."""
    bad = tmp_path / ".github" / "workflows"
    bad.mkdir(parents=True)
    (bad / "bad.yml").write_text(
        "on: pull_request\npermissions: {}\njobs:\n  j:\n    runs-on: ubuntu-latest\n    steps:\n"
        "      - uses: actions/checkout@v4\n      - run: git fetch origin ${{ github.base_ref }}\n"
    )
    result = zizmor(bad)
    assert result.returncode != 0
    assert "template-injection" in result.stdout and "unpinned-uses" in result.stdout


def test_every_action_is_pinned_to_a_commit():
    for path in WORKFLOWS.glob("*.yml"):
        for uses in re.findall(r"uses:\s*(\S+)", path.read_text()):
            assert re.fullmatch(r"[\w.-]+/[\w.-]+@[0-9a-f]{40}", uses), f"{path.name}: {uses}"


def test_the_job_that_runs_pr_code_cannot_write():
    wf = load("metrics-diff.yml")
    assert wf["on"] == {"pull_request": None} and wf["permissions"] == {}
    for job in wf["jobs"].values():
        assert job["permissions"] == {"contents": "read"}
        checkout = next(s for s in job["steps"] if s.get("uses", "").startswith("actions/checkout@"))
        assert checkout["with"]["persist-credentials"] is False
        assert any(s.get("uses", "").startswith("actions/upload-artifact@") for s in job["steps"])
        assert any("pcrl.reporting.metrics_diff" in s.get("run", "") for s in job["steps"])


def test_the_job_that_posts_never_runs_pr_code():
    wf = load("metrics-comment.yml")
    assert set(wf["on"]) == {"workflow_run"} and wf["on"]["workflow_run"]["workflows"] == ["metrics diff"]
    for job in wf["jobs"].values():
        uses = [s["uses"].split("@")[0] for s in job["steps"] if "uses" in s]
        assert uses == ["actions/download-artifact", "marocchino/sticky-pull-request-comment"]
        for step in job["steps"]:
            assert "${{" not in step.get("run", ""), "contexts reach a shell only through env:"
            assert "python" not in step.get("run", "") and "pip" not in step.get("run", "")
