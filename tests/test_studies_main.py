"""``python -m studies`` (``make studies``): runs each study part the record check does not call
current, in the order of ``RUNS``, after checking the inputs it needs from the pipeline."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

import studies.__main__ as runner
from pcrl.reporting.provenance import Finding
from pcrl.reporting.study_provenance import STUDIES

GRID = "metrics/gridworld_schemes/sb3"
ENTRY = "metrics/gridworld_schemes/cluster_entry.json"


class Records:
    """A stand-in for the record check: what is not current, and what a run makes current."""

    def __init__(self, behind: dict[str, list[str]], after: dict[str, dict[str, list[str]]] | None = None):
        self.behind, self.after, self.ran = behind, after or {}, []

    def check(self, root: Path, history: bool = True) -> list[Finding]:
        behind = [(out, part) for out, parts in self.behind.items() for part in parts]
        return [Finding("studies.x", f"{out} [{part}]" if part else out, "stale") for out, part in behind]

    def run(self, argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
        """The run's parts become current (or, with ``after``, what is behind becomes that)."""
        args = " ".join(argv[2:])
        self.ran.append(args)
        [made] = [r for r in runner.RUNS if r.args == args]
        if args in self.after:
            self.behind = self.after[args]
        else:
            left = [p for p in self.behind.get(made.output, []) if made.parts and p not in made.parts]
            self.behind = {o: p for o, p in self.behind.items() if o != made.output} | (
                {made.output: left} if left else {}
            )
        return subprocess.CompletedProcess(argv, 0)


@pytest.fixture
def records(monkeypatch: pytest.MonkeyPatch, tmp_path: Path):
    def install(behind, after=None, fail: str | None = None):
        fake = Records(behind, after)
        monkeypatch.setattr(runner, "check_studies", fake.check)

        def run(argv, cwd):
            done = fake.run(argv, cwd)
            return subprocess.CompletedProcess(argv, 1) if fail and fail in " ".join(argv) else done

        monkeypatch.setattr(runner.subprocess, "run", run)
        monkeypatch.setattr(runner, "ROOT", tmp_path)  # no pipeline inputs there unless a test makes them
        return fake

    return install


def args_of(output: str, part: str = "") -> str:
    return next(r.args for r in runner.RUNS if r.output == output and (not part or part in r.parts))


def every_run_of(output: str) -> list[str]:
    return [r.args for r in runner.RUNS if r.output == output]


def test_every_study_output_has_its_commands_in_order_of_what_they_read() -> None:
    outputs = {o for outs in STUDIES.values() for o in outs}
    assert {r.output for r in runner.RUNS} == outputs
    for run in runner.RUNS:
        assert run.output in STUDIES[run.module], run.args
    order = [r.output for r in runner.RUNS]
    assert order.index(ENTRY) > max(order.index(f"metrics/gridworld_schemes/{a}") for a in ("sb3", "ppo2"))


def test_only_the_parts_that_are_not_current_run(records, capsys) -> None:
    fake = records({"metrics/attribution.json": ["umaze_far"], "metrics/latent_variants.json": [""]})
    assert runner.main([]) == 0
    variants = every_run_of("metrics/latent_variants.json")  # one env each: all of them (no record says more)
    assert len(variants) == 4 and all("--out metrics/latent_variants.json" in a for a in variants)
    assert fake.ran == [args_of("metrics/attribution.json", "umaze_far"), *variants]
    out = capsys.readouterr().out
    assert "studies: to run:" in out and "attribution --envs serpentine" not in out and "took" in out


def test_a_study_with_a_part_per_env_runs_only_the_envs_that_are_not_current(records, capsys) -> None:
    fake = records({"metrics/latent_seeds.json": ["serpentine"], "metrics/latent_variants.json": ["umaze"]})
    assert runner.main([]) == 0
    seeds, variants = "metrics/latent_seeds.json", "metrics/latent_variants.json"
    assert fake.ran == [args_of(seeds, "serpentine"), args_of(variants, "umaze")]
    assert "--envs serpentine --seeds" in fake.ran[0] and "--envs umaze --seeds" in fake.ran[1]


def test_a_study_that_read_a_rerun_one_runs_after_it(records) -> None:
    """The GridWorld arm is re-run, which makes cluster_entry (that replays its policies) stale:
    cluster_entry runs next, though it was current when the plan was made."""
    fake = records({GRID: [""]}, after={args_of(GRID): {ENTRY: [""]}})
    Path(runner.ROOT, GRID).mkdir(parents=True)
    for arm in ("sb3", "ppo2"):
        for maze in runner.MAZES:
            Path(runner.ROOT, f"metrics/gridworld_schemes/{arm}/{maze}/models").mkdir(parents=True)
    assert runner.main([]) == 0
    assert fake.ran == [args_of(GRID), args_of(ENTRY)]


def test_a_missing_pipeline_input_is_one_line_before_anything_runs(records, capsys) -> None:
    fake = records({GRID: [""], "metrics/halfcheetah/raw_reward.json": [""]})
    assert runner.main([]) == 1
    assert fake.ran == []
    err = capsys.readouterr().err.strip()
    study = args_of("metrics/halfcheetah/raw_reward.json")
    assert err == (
        f"studies: error: models/halfcheetah/ppo: missing, needed by `python -m {study}`;"
        " `make paper ENVS=halfcheetah` makes it"
    )


def test_an_input_an_earlier_planned_run_makes_is_not_missing(records) -> None:
    fake = records({GRID: [""], "metrics/gridworld_schemes/ppo2": [""], ENTRY: [""]})
    assert runner.main(["--dry-run"]) == 0 and fake.ran == []
    fake = records({ENTRY: [""]})
    assert runner.main(["--dry-run"]) == 1  # the policies it replays are not there, and nothing makes them


def test_a_failed_run_stops_the_rest(records, capsys) -> None:
    fake = records({"metrics/attribution.json": ["serpentine", "umaze_far"]}, fail="serpentine")
    assert runner.main([]) == 1
    assert fake.ran == [args_of("metrics/attribution.json", "serpentine")]
    assert "failed; the runs after it did not start" in capsys.readouterr().err


def test_only_selects_studies_and_refuses_a_name_that_is_none(records, capsys) -> None:
    fake = records({"metrics/attribution.json": ["serpentine"], "metrics/latent_seeds.json": [""]})
    Path(runner.ROOT, "data/antmaze").mkdir(parents=True)
    Path(runner.ROOT, "data/antmaze/trajectories.parquet").touch()
    assert runner.main(["--only", "studies.latent_seeds"]) == 0
    assert fake.ran == every_run_of("metrics/latent_seeds.json")
    assert runner.main(["--only", "studies.latnet_seeds"]) == 2
    assert capsys.readouterr().err.startswith("studies: error: --only studies.latnet_seeds: not a study")
