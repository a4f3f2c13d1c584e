"""End to end: `dvc repro` of U-Maze in a temporary git copy of the repo with tiny budgets, then
what a second repro, a forced one, an edit, a new seed or module and bad params do to it."""

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from pipeline_copy import (
    PROVENANCE,
    RUN_STAGES,
    commit,
    copy_repo,
    ran,
    sh,
    stage_commands,
    status_lines,
    write_params,
)
from test_kinds import TOY_KIND

pytestmark = pytest.mark.xdist_group("pipeline")  # a module fixture: one worker runs the file


@pytest.fixture(scope="module")
def repo(tmp_path_factory) -> Path:
    """The copy (``pipeline_copy``), committed, after one ``dvc repro`` of U-Maze."""
    dest = tmp_path_factory.mktemp("repo")
    write_params(dest, copy_repo(dest))
    commit(dest)
    sh("dvc", "repro", cwd=dest)
    return dest


def test_repro_writes_every_output(repo):
    m = repo / "metrics" / "umaze"
    for name in [
        "collect.json",
        "cpc.json",
        "cpc_curve.tsv",
        "cluster.json",
        "distance.json",
        "headline.json",
        "summary.json",
        "summary.md",
        "curves/sparse.tsv",
        "curves/cluster.tsv",
        "diagnostics/sparse.tsv",
        "diagnostics/cluster_to_cluster.tsv",
        "diagnostics/cluster_to_goal.tsv",
        "figures/clusters.png",
        "figures/distance.png",
        "figures/latent_to_goal.png",
        "figures/learning_curves.png",
        "figures/ppo_diagnostics.png",
    ]:
        assert (m / name).is_file(), name
    for seed in (0, 1):
        assert {p.name for p in (m / "ppo" / f"seed{seed}").iterdir()} == {
            "sparse.json",
            "sparse_curve.tsv",
            "sparse_diagnostics.tsv",
            "cluster.json",
            "cluster_curve.tsv",
            "cluster_diagnostics.tsv",
        }
        assert {p.name for p in (repo / "models" / "umaze" / "ppo" / f"seed{seed}").iterdir()} == {
            "sparse.zip",
            "cluster_to_cluster.zip",
            "cluster_to_goal.zip",
            "runs.json",
        }
    summary = json.loads((m / "summary.json").read_text())
    assert set(summary["schemes"]) == {"sparse", "cluster"}
    for s in summary["schemes"].values():
        assert s["seeds"] == [0, 1] and 0 <= s["success_rate"]["mean"] <= 1
    assert summary["params"]["collect"]["trajectories"] == 16
    headline = json.loads((m / "headline.json").read_text())
    assert headline["success"] == {s: round(v["success_rate"]["mean"], 4) for s, v in summary["schemes"].items()}
    assert [p.name for p in (repo / "models" / "umaze" / "walker").iterdir()] == ["none.json"]  # trained nothing
    assert json.loads((m / "walker.json").read_text()) == {"walker": None}
    assert (m / "figures" / "learning_curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    diagnostics = (m / "diagnostics" / "sparse.tsv").read_text().splitlines()
    assert diagnostics[0].split("\t")[:5] == ["timesteps", "learner", "learner_timesteps", "n_updates", "seeds"]
    assert len(diagnostics) == 1 + 1024 // (2 * 64)  # one row per PPO update (TINY budget)


def test_second_repro_has_nothing_to_do(repo):
    """Only the params check runs again (DVC runs it every time); it writes the same bytes, so
    nothing downstream runs."""
    out = sh("dvc", "repro", cwd=repo).stdout
    assert ran(out) == ["check_params@umaze"]
    assert "Stage 'train_ppo@umaze' didn't change, skipping" in out
    assert status_lines(repo) == ["check_params@umaze:", "always changed"]


def test_dvc_shows_the_headline_metrics_only(repo):
    shown = json.loads(sh("dvc", "metrics", "show", "--json", cwd=repo).stdout)
    files = next(iter(shown.values()))["data"]
    assert "metrics/umaze/headline.json" in files
    assert not any(name.endswith(("summary.json", "cpc.json", "distance.json")) for name in files)
    headline = json.loads((repo / "metrics" / "umaze" / "headline.json").read_text())
    assert list(headline)[:2] == ["success", "success_std"]  # in the order a reader compares
    assert len(sh("dvc", "metrics", "show", "--md", cwd=repo).stdout) < 20_000


def test_forced_rerun_is_byte_identical(repo):
    """Every stage again from scratch: the same bytes, PPO policy archives and ``dvc.lock`` included,
    so that ``git status`` after a re-run shows real changes only."""

    def digest() -> dict[str, bytes]:
        files = [*repo.glob("data/**/*"), *repo.glob("metrics/**/*"), *repo.glob("models/**/*"), repo / "dvc.lock"]
        return {str(p.relative_to(repo)): p.read_bytes() for p in files if p.is_file()}

    before = digest()
    shutil.rmtree(repo / "models" / "umaze" / "ppo")  # else train_ppo keeps its runs (their receipts stand)
    sh("dvc", "repro", "--force", cwd=repo)
    after = digest()
    assert before.keys() == after.keys()
    changed = [name for name in before if before[name] != after[name]]
    assert changed == []


def findings(output: str) -> dict[str, tuple[str, str]]:
    """The provenance table's rows of one env: ``{"stage cluster": ("stale", why), ...}``."""
    rows = {}
    for line in output.splitlines():
        parts = line.split(None, 4)
        if len(parts) >= 4 and parts[1] in ("stage", "run"):
            rows[f"{parts[1]} {parts[2]}"] = (parts[3], parts[4] if len(parts) > 4 else "")
    return rows


def test_provenance_names_what_differs_from_what_produced_the_results(repo):
    """``--record`` after a run; then an edited scheme, a changed param and a hand-edited metrics
    file are each named, with the stages and runs downstream of them."""
    sh(*PROVENANCE, "--record", "umaze", cwd=repo)
    current = findings(sh(*PROVENANCE, "umaze", "--check", cwd=repo).stdout)
    assert {state for state, _ in current.values()} == {"current"} and "run sparse@0,1" in current
    assert sh(*PROVENANCE, "--stale-envs", "umaze", cwd=repo).stdout == "\n"  # make paper skips it
    sparse, params = repo / "pcrl/rl/rewards/sparse.py", repo / "params.yaml"
    summary = repo / "metrics/umaze/summary.json"
    originals = {path: path.read_bytes() for path in (sparse, params, summary)}
    try:
        sparse.write_text(originals[sparse].decode() + "# an edit\n")
        changed = yaml.safe_load(originals[params])
        changed["envs"]["umaze"]["cluster"]["k"] = 3
        params.write_text(yaml.safe_dump(changed, sort_keys=False))
        summary.write_bytes(originals[summary] + b"\n")
        result = subprocess.run([*PROVENANCE, "umaze", "--check"], cwd=repo, capture_output=True, text=True)
        assert result.returncode == 1, result.stderr
        rows = findings(result.stdout)
        assert rows["stage collect"] == ("current", "") and rows["stage train_cpc"] == ("current", "")
        assert rows["stage cluster"] == ("stale", "params envs.umaze.cluster")
        assert rows["stage train_ppo"][0] == "stale" and "code pcrl/rl/rewards/sparse.py" in rows["stage train_ppo"][1]
        assert rows["run sparse@0,1"] == ("stale", "code pcrl/rl/rewards/sparse.py")
        assert rows["run cluster@0,1"] == ("stale", "it reads the outputs of stale stage cluster")
        assert "committed outputs differ from what it wrote: metrics/umaze/summary.json" in rows["stage aggregate"][1]
        assert sh(*PROVENANCE, "--stale-envs", "umaze", cwd=repo).stdout == "umaze\n"  # make paper reruns it
    finally:
        for path, data in originals.items():
            path.write_bytes(data)
    assert findings(sh(*PROVENANCE, "umaze", "--check", cwd=repo).stdout) == current


def test_a_new_kind_and_scheme_module_leave_every_env_as_dvc_and_provenance_saw_it(repo):
    """A user's kind module and scheme module dropped into the copy: the registries find them, and
    ``dvc status`` and the provenance findings of the env the copy ran read as before (a stage
    depends on its env's kind and schemes, not on every module of the registries); ``dvc repro``
    reruns only the params check, whose code files come out the same."""
    sh(*PROVENANCE, "--record", "umaze", cwd=repo)
    params, envs = repo / "params.yaml", ("umaze",)
    original = params.read_text()

    def seen() -> dict[str, tuple[list[str], str]]:
        out = {}
        for env in envs:
            params.write_text(original.replace("\nenv: umaze\n", f"\nenv: {env}\n", 1))
            out[env] = (status_lines(repo), sh(*PROVENANCE, env, cwd=repo).stdout)
        params.write_text(original)
        return out

    code = repo / "models" / "umaze" / "code"
    before, files = seen(), {p.name: p.read_bytes() for p in code.iterdir()}
    kind, scheme = repo / "pcrl" / "envs" / "toy.py", repo / "pcrl" / "rl" / "rewards" / "mine.py"
    try:
        kind.write_text(TOY_KIND)
        scheme.write_text((repo / "pcrl/rl/rewards/sparse.py").read_text().replace('Scheme("sparse"', 'Scheme("mine"'))
        found = "import pcrl.envs as k, pcrl.rl.rewards as r; print('toy' in k.KINDS, 'mine' in r.SCHEMES)"
        assert sh(sys.executable, "-c", found, cwd=repo).stdout == "True True\n"
        assert seen() == before
        out = sh("dvc", "repro", cwd=repo).stdout
        assert ran(out) == ["check_params@umaze"]
        assert {p.name: p.read_bytes() for p in code.iterdir()} == files
    finally:
        params.write_text(original)
        kind.unlink(missing_ok=True)
        scheme.unlink(missing_ok=True)


def test_a_new_seed_trains_only_its_own_runs_and_an_edit_no_run_executes_keeps_the_others(repo):
    """``seeds`` grown by one, the reporting code edited and a scheme module added, in one ``dvc
    repro``: train_ppo trains the new seed's two runs and keeps the other four, whose keys name only
    the code each run executes. Undone, the next repro trains nothing and removes the seed."""
    params, report, mine = repo / "params.yaml", repo / "pcrl/reporting/report.py", repo / "pcrl/rl/rewards/mine.py"
    originals = {path: path.read_text() for path in (params, report)}
    try:
        params.write_text(originals[params].replace("seeds:\n- 0\n- 1\n", "seeds:\n- 0\n- 1\n- 2\n", 1))
        assert "- 2" in params.read_text()
        report.write_text(originals[report] + "# an edit\n")
        mine.write_text('"""A scheme of a user\'s, not written yet."""\n')
        out = sh("dvc", "repro", cwd=repo).stdout
        assert "train_ppo: 2 runs to train" in out and "4 kept" in out
        assert (repo / "metrics" / "umaze" / "ppo" / "seed2" / "cluster.json").is_file()
    finally:
        for path, text in originals.items():
            path.write_text(text)
        mine.unlink(missing_ok=True)
    out = sh("dvc", "repro", cwd=repo).stdout
    assert "train_ppo: 0 runs to train" in out and "seed 2 is no longer in seeds" in out


def test_unknown_env_fails_before_any_work(repo):
    """``dvc repro`` stops at its first stage, check_params, with our one line naming the known envs
    (before DVC would look for the ``envs.nosuch`` keys of the next stage); and every stage, run
    with ``dvc.yaml``'s command line, refuses the env itself in that line too, so no stage can ever
    work on an unknown env (the stages run in one interpreter, ``RUN_STAGES``: the imports once)."""
    params = repo / "params.yaml"
    original = params.read_text()
    known = ", ".join(yaml.safe_load(original)["envs"])
    try:
        params.write_text(original.replace("env: umaze", "env: nosuch", 1))
        env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
        result = subprocess.run(["dvc", "repro"], cwd=repo, env=env, capture_output=True, text=True, timeout=120)
        assert result.returncode != 0 and re.findall(r"Running stage '(\w+)@nosuch'", result.stdout) == ["check_params"]
        assert f"check_params: error: params.yaml: env: unknown environment 'nosuch'; known: {known}" in result.stderr
        commands = json.dumps(stage_commands(repo, "nosuch"))
        run = subprocess.run([sys.executable, "-c", RUN_STAGES, commands], cwd=repo, capture_output=True, text=True)
        assert run.returncode == 0, run.stderr
        results = json.loads(run.stdout)
        assert len(results) == 12, sorted(results)  # every stage of dvc.yaml
        for stage, (code, stderr, stdout) in results.items():
            lines = [line for line in stderr.splitlines() if line.strip()]
            assert code == 1 and len(lines) == 1 and stdout == "", f"{stage}: {stderr}{stdout}"
            ours = f"{stage}: error: params.yaml: env: unknown environment 'nosuch'; known: {known}"
            assert lines[0] == ours, lines[0]
        assert not (repo / "data" / "nosuch").exists() and not (repo / "metrics" / "nosuch").exists()
        assert not (repo / "models" / "nosuch").exists()
    finally:
        params.write_text(original)


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda p: p.update(seedz=[7]), "params.yaml: seedz: Extra inputs are not permitted"),
        (lambda p: p["envs"]["pendulum"]["ppo"].update(schemes=["sparse", "cluster"]),
         "envs.pendulum.ppo.schemes: cluster not available for kind 'pendulum'"),
    ],
)  # fmt: skip
def test_a_mistake_anywhere_in_the_params_stops_an_up_to_date_repro_at_its_first_stage(repo, edit, message):
    """In a workspace whose umaze pipeline is current, a typo key or another env's scheme its kind
    cannot serve stops ``dvc repro`` at check_params in our one line (DVC runs it every time; the
    cases it refuses: ``test_stages.py``); nothing else runs."""
    params = repo / "params.yaml"
    original = params.read_text()
    changed = yaml.safe_load(original)
    edit(changed)
    try:
        params.write_text(yaml.safe_dump(changed, sort_keys=False))
        env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
        result = subprocess.run(["dvc", "repro"], cwd=repo, env=env, capture_output=True, text=True, timeout=300)
        assert result.returncode != 0 and ran(result.stdout) == ["check_params@umaze"]
        ours = [line for line in result.stderr.splitlines() if line.startswith("check_params: error: ")]
        assert len(ours) == 1 and message in ours[0], result.stderr
    finally:
        params.write_text(original)
