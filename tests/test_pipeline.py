"""End to end: `dvc repro` in a temporary git copy of the repo with tiny budgets."""

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import ROOT, TEST_ENV
from test_dvc_deps import declared_params, uncovered_reads, unused_params
from test_kinds import TOY_KIND

from pcrl.envs.maze import Maze
from pcrl.params_trace import TRACE_ENV
from pcrl.reporting import provenance

pytestmark = pytest.mark.xdist_group("pipeline")  # a module fixture: one worker runs the file

TINY = {
    "collect": {"trajectories": 16, "steps": 30},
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
        "workers": 2,
    },
}


def read_trace(path: Path) -> dict[str, set[str]]:
    """``{stage: keys read}`` from a trace file (``pcrl.params_trace``: one ``stage\tkey`` per line)."""
    reads: dict[str, set[str]] = {}
    for line in path.read_text().splitlines():
        stage, key = line.split("\t")
        reads.setdefault(stage, set()).add(key)
    return reads


TRACE = ".params-trace.tsv"
"""Every stage run in the copy appends the params keys it reads here (``pcrl.params_trace``)."""


def sh(*cmd: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {
        **os.environ,
        "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
        TRACE_ENV: str(cwd / TRACE),
    }
    result = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, f"{' '.join(cmd)}\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
    return result


TINY_TEXTURES = {"size": 16, "collect": {"trajectories": 6, "steps": 30, "hold_steps": 1}, "probe": {"states": 40}}
TINY_TEXTURE_CPC = {"epochs": 1, "context_length": 4, "predict_length": 3, "window_stride": 1,
                    "min_accuracy_ratio": 0.01, "held_out": 0.5}  # fmt: skip


@pytest.fixture(scope="module")
def repo(tmp_path_factory) -> Path:
    """A git copy of the tracked (and new, not ignored) files, with tiny budgets and 2 seeds."""
    dest = tmp_path_factory.mktemp("repo")
    files = subprocess.run(
        ["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    for name in files:
        if (ROOT / name).is_file() and not name.startswith(("metrics/", "dvc.lock")):
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, dest / name)
    params = {**yaml.safe_load((dest / "params.yaml").read_text()), "env": TEST_ENV}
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
    (dest / "params.yaml").write_text(yaml.safe_dump({**params, "env": "pendulum"}, sort_keys=False))
    sh("git", "init", "-q", cwd=dest)
    sh("dvc", "repro", "texture", cwd=dest)  # the texture study's stages, traced like the rest
    (dest / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    sh("git", "add", "-A", cwd=dest)
    sh("git", "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "copy", cwd=dest)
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


def test_the_texture_study_ran_for_pendulum_and_wrote_markers_for_umaze(repo):
    study = json.loads((repo / "metrics" / "pendulum" / "texture" / "texture.json").read_text())
    assert study["held_out"] == "wood" and set(study) >= {"cpc_batch", "cpc_walk", "autoencoder"}
    headline = json.loads((repo / "metrics" / "pendulum" / "texture" / "headline.json").read_text())
    assert list(headline) == ["probe_r2", "ari", "cross_texture_distance"]
    assert headline["ari"]["cpc_walk"] == round(study["cpc_walk"]["ari"]["wood"], 4)
    encoders = {p.name for p in (repo / "models" / "pendulum" / "frames").iterdir()}
    assert encoders == {"cpc_batch.pt", "cpc_walk.pt", "autoencoder.pt", "train.json"}
    assert json.loads((repo / "metrics" / "umaze" / "texture" / "texture.json").read_text()) == {"textures": None}
    assert [p.name for p in (repo / "data" / "umaze" / "frames").iterdir()] == ["none.json"]


def test_second_repro_has_nothing_to_do(repo):
    """Only the params check runs again (DVC runs it every time); it writes the same bytes, so
    nothing downstream runs."""
    out = sh("dvc", "repro", cwd=repo).stdout
    assert ran(out) == ["check_params@umaze"]
    assert "Stage 'train_ppo@umaze' didn't change, skipping" in out
    assert status_lines(repo) == ["check_params@umaze:", "always changed"]


def ran(out: str) -> list[str]:
    """The stages a ``dvc repro``'s output says it ran."""
    return re.findall(r"Running stage '([\w@]+)'", out)


def status_lines(repo: Path) -> list[str]:
    """``dvc status``'s report, one stripped line each."""
    return [line.strip() for line in sh("dvc", "status", cwd=repo).stdout.splitlines() if line.strip()]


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


PROVENANCE = [sys.executable, "-m", "pcrl.reporting.provenance"]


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
    ``dvc status`` and the provenance findings of each env the copy ran read as before (a stage
    depends on its env's kind and schemes, not on every module of the registries); ``dvc repro``
    reruns only the params check, whose code files come out the same."""
    sh(*PROVENANCE, "--record", "umaze", cwd=repo)
    params, envs = repo / "params.yaml", ("umaze", "pendulum")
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


def stage_commands(repo: Path, env: str) -> dict[str, list[str]]:
    """Each stage's command line from ``dvc.yaml``, templated on ``env``."""
    commands = {}
    for name, stage in provenance.stages(repo).items():
        cmd = stage["cmd"].replace("${env}", env).split()
        assert cmd[:2] == ["python", "-m"], cmd
        commands[name] = [sys.executable, *cmd[1:]]
    return commands


def test_unknown_env_fails_before_any_work(repo):
    """``dvc repro`` stops at its first stage, check_params, with our one line naming the known envs
    (before DVC would look for the ``envs.nosuch`` keys of the next stage); and every stage, run as
    ``dvc.yaml`` would run it, refuses the env itself in that line too, so no stage can ever work
    on an unknown env."""
    params = repo / "params.yaml"
    original = params.read_text()
    known = ", ".join(yaml.safe_load(original)["envs"])
    try:
        params.write_text(original.replace("env: umaze", "env: nosuch", 1))
        env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
        result = subprocess.run(["dvc", "repro"], cwd=repo, env=env, capture_output=True, text=True, timeout=120)
        assert result.returncode != 0 and re.findall(r"Running stage '(\w+)@nosuch'", result.stdout) == ["check_params"]
        assert f"check_params: error: params.yaml: env: unknown environment 'nosuch'; known: {known}" in result.stderr
        for stage, cmd in stage_commands(repo, "nosuch").items():
            result = subprocess.run(cmd, cwd=repo, capture_output=True, text=True, timeout=300)
            lines = [line for line in result.stderr.splitlines() if line.strip()]
            assert result.returncode == 1 and len(lines) == 1, f"{stage}: {result.stderr}"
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


def test_exp_run_switches_the_pipeline_to_another_maze(repo):
    """``dvc exp run -S env=four_rooms``: every stage runs on four_rooms' maze and writes under
    ``four_rooms``; umaze's results stay as they were."""
    umaze_summary = (repo / "metrics" / "umaze" / "summary.json").read_bytes()
    sh("dvc", "exp", "run", "-S", "env=four_rooms", cwd=repo)
    envs = yaml.safe_load((repo / "params.yaml").read_text())["envs"]
    four_rooms = envs["four_rooms"]
    summary = json.loads((repo / "metrics" / "four_rooms" / "summary.json").read_text())
    assert summary["env"] == "four_rooms" and summary["params"]["task"]["maze"] == four_rooms["task"]["maze"]
    assert set(summary["schemes"]) == {"sparse", "cluster"}
    maze = Maze.parse(four_rooms["task"]["maze"])
    clusters = json.loads((repo / "models" / "four_rooms" / "clusters.json").read_text())
    assert {(r, c) for r, c, _ in clusters["cells"]} == {tuple(map(int, c)) for c in maze.free_cells}
    assert maze.free_cells.tolist() != Maze.parse(envs["umaze"]["task"]["maze"]).free_cells.tolist()  # a switch
    for seed in (0, 1):
        assert (repo / "models" / "four_rooms" / "ppo" / f"seed{seed}" / "cluster_to_goal.zip").is_file()
    lock = yaml.safe_load((repo / "dvc.lock").read_text())["stages"]
    assert "data/four_rooms" in lock["collect@four_rooms"]["cmd"]
    assert lock["collect@four_rooms"]["params"]["params.yaml"]["env"] == "four_rooms"
    assert "data/umaze" in lock["collect@umaze"]["cmd"]  # one lock for every env: umaze's entries stay
    assert (repo / "metrics" / "umaze" / "summary.json").read_bytes() == umaze_summary


@pytest.mark.parametrize("env", ["halfcheetah", "antmaze"])
def test_exp_run_on_a_control_env_trains_every_scheme(repo, env):
    """``dvc exp run -S env=...`` switches the whole pipeline (runs last: it leaves the copy on ``env``);
    one seed: every scheme trains, and a second seed of each would check nothing new."""
    sh("dvc", "exp", "run", "-S", f"env={env}", "-S", "seeds=[0]", cwd=repo)
    m = repo / "metrics" / env
    summary = json.loads((m / "summary.json").read_text())
    shipped = yaml.safe_load((repo / "params.yaml").read_text())["envs"][env]["ppo"]["schemes"]
    assert set(summary["schemes"]) == set(shipped) >= {"sparse", "hand", "raw", "embedding", "potential", "oracle"}
    for s in summary["schemes"].values():
        assert s["seeds"] == [0] and 0 <= s["success_rate"]["mean"] <= 1
    for name in ["figures/clusters.png", "figures/distance.png", "figures/learning_curves.png"]:
        assert (m / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    distance = json.loads((m / "distance.json").read_text())
    assert -1 <= distance["latent"]["spearman"] <= 1
    assert (repo / "metrics" / "umaze" / "summary.json").is_file()  # the other env's results stay
    curve = (m / "curves" / "raw.tsv").read_text().splitlines()[0].split("\t")
    if env == "halfcheetah":  # where the cheetahs end up, over training, with its interval
        assert {"end_x", "end_x_low", "end_x_high"} <= set(curve)
        assert all(set(s["at_end"]) == {"x"} for s in summary["schemes"].values())
    else:
        assert not any(c.startswith("end_") for c in curve)
    walker = json.loads((m / "walker.json").read_text())
    headline = json.loads((m / "headline.json").read_text())
    if env == "antmaze":  # the walker was trained, measured and reported
        assert set(walker) >= {"speed", "heading_error_deg", "falls_per_1000", "per_direction"}
        assert len(walker["per_direction"]) == 8 and (repo / "models" / env / "walker" / "walker.pt").is_file()
        assert headline["walker"]["speed"] == round(walker["speed"], 4)
    else:
        assert walker == {"walker": None} and "walker" not in headline


def test_every_stage_tracks_exactly_the_params_it_reads(repo):
    """What the stages read while the copy ran umaze, Pendulum and AntMaze (above) against their
    ``params:`` in dvc.yaml: a key read but not tracked is a result DVC would call up to date after
    it changed; a key tracked but never read reruns a stage for nothing."""
    reads = read_trace(repo / TRACE)
    declared = declared_params(repo / "dvc.yaml")
    assert set(reads) == set(declared)  # every stage ran
    for stage, keys in reads.items():
        assert uncovered_reads(keys, declared[stage]) == [], stage
        assert unused_params(keys, declared[stage]) == [], stage
