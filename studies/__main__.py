"""Every study whose committed output HEAD would not make again, one after another: what
``make paper`` is to the envs, this is to the studies (``make studies``). A study whose output
holds a part per env (the attribution and latent-seeds studies) runs an env at a time, so that an
interrupted plan resumes at the first env that is not current.

    python -m studies                 # the plan, then each study part that is not current
    python -m studies --dry-run       # the plan only
    python -m studies --only studies.latent_seeds metrics/attribution.json

:data:`RUNS` holds each study's command as the docs give it, in an order where a study comes after
the ones it reads. The record check (:func:`pcrl.reporting.study_provenance.check_studies`)
decides what runs: a run is due when a part it makes is stale or unknown. After each run the check
is made again, so that a study that read a re-run one (``cluster_entry`` replays
``gridworld_schemes``' policies) runs next. Before anything starts, every due run's inputs from
the pipeline (``models/<env>/…``, ``data/<env>/…``: not in git) must exist, or one line names the
missing path and the env whose ``make paper`` makes it. Each run prints its wall time; the first
failure stops the rest.
"""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from pcrl.errors import PipelineError
from pcrl.reporting import console
from pcrl.reporting.study_provenance import STUDIES, check_studies

ROOT = Path(__file__).resolve().parents[1]
SEEDS = "--seeds 0 1 2 3 4"


@dataclass(frozen=True)
class Run:
    """One command of a study and the parts of its output it makes."""

    output: str
    """The committed output (a key of :data:`pcrl.reporting.study_provenance.STUDIES`' values)."""
    args: str
    """``python -m`` arguments, from the repository's root."""
    parts: Sequence[str] = ()
    """The parts of ``output`` it makes (empty: all of them)."""
    needs: Sequence[str] = ()
    """Paths it reads that the pipeline (or an earlier run) makes, outside git."""

    @property
    def module(self) -> str:
        return self.args.split()[0]


MAZES = ("umaze", "four_rooms", "block_maze")
# fmt: off
RUNS: tuple[Run, ...] = (
    *(Run("metrics/attribution.json", f"studies.attribution --envs {env} {SEEDS}", parts=(env,))
      for env in ("serpentine", "four_rooms_far", "umaze_far")),
    Run("metrics/attribution.json",
        f"studies.attribution --envs antmaze {SEEDS} --reuse antmaze:walker=models/antmaze/walker "
        "antmaze:walks=data/antmaze/trajectories.parquet",
        parts=("antmaze",), needs=("models/antmaze/walker", "data/antmaze/trajectories.parquet")),
    *(Run(f"metrics/gridworld_schemes/{arm}",
          f"studies.gridworld_schemes --envs {' '.join(MAZES)} {SEEDS} --presets {arm} --out metrics/gridworld_schemes")
      for arm in ("sb3", "ppo2")),
    Run("metrics/gridworld_schemes/centred",
        "studies.gridworld_schemes --envs umaze --seeds 0 1 2 --presets centred --schemes sparse cluster "
        "--out metrics/gridworld_schemes"),
    Run("metrics/gridworld_schemes/cluster_entry.json",
        f"studies.cluster_entry --models metrics/gridworld_schemes --envs {' '.join(MAZES)} {SEEDS} "
        "--out metrics/gridworld_schemes/cluster_entry.json",
        needs=tuple(f"metrics/gridworld_schemes/{a}/{m}/models" for a in ("sb3", "ppo2") for m in MAZES)),
    Run("metrics/halfcheetah/raw_reward.json",
        f"studies.halfcheetah_raw --models models/halfcheetah/ppo {SEEDS} --out metrics/halfcheetah/raw_reward.json",
        needs=("models/halfcheetah/ppo",)),
    *(Run("metrics/latent_seeds.json", f"studies.latent_seeds --envs {env} {SEEDS} --out metrics/latent_seeds.json",
          parts=(env,)) for env in (*MAZES, "serpentine")),
    Run("metrics/latent_seeds.json",
        f"studies.latent_seeds --envs antmaze {SEEDS} --data antmaze=data/antmaze/trajectories.parquet "
        "--out metrics/latent_seeds.json",
        parts=("antmaze",), needs=("data/antmaze/trajectories.parquet",)),
    *(Run("metrics/latent_variants.json",
          f"studies.latent_seeds --envs {env} {SEEDS} --presets paper_off_sphere paper_k20 paper_5x_walks "
          "--out metrics/latent_variants.json",
          parts=(env,)) for env in (*MAZES, "serpentine")),
    Run("metrics/reacher_features/inputs.json",
        "studies.reacher_inputs --cpc models/reacher_features/cpc.pt --seeds 0 1 2 --runs metrics/reacher_features/ppo "
        "--work metrics/reacher_features/inputs --out metrics/reacher_features/inputs.json",
        needs=("models/reacher_features/cpc.pt",)),
)
# fmt: on
"""Every study output's commands, a study after those it reads."""


def due(runs: Sequence[Run], root: Path = ROOT) -> list[Run]:
    """The runs a part of whose output the record check does not call current."""
    behind: dict[str, set[str]] = {}
    for finding in check_studies(root, history=False):
        if finding.state != "current":
            output, _, part = finding.what.partition(" [")
            behind.setdefault(output, set()).add(part.removesuffix("]"))
    return [r for r in runs if r.output in behind and (not r.parts or behind[r.output] & {"", *r.parts})]


def missing_inputs(plan: Sequence[Run], root: Path = ROOT) -> str | None:
    """One line naming the first input a planned run needs that is not there and that no run
    before it in ``plan`` makes, or None."""
    for i, run in enumerate(plan):
        for path in run.needs:
            if (root / path).exists() or any(path.startswith(f"{r.output}/") for r in plan[:i]):
                continue
            top, env = Path(path).parts[:2]
            makers = (f"python -m {r.args}" for r in RUNS if path.startswith(f"{r.output}/"))
            made_by = f"make paper ENVS={env}" if top in ("models", "data") else next(makers, "its study")
            return f"{path}: missing, needed by `python -m {run.args}`; `{made_by}` makes it"
    return None


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--dry-run", action="store_true", help="print the plan, run nothing")
    p.add_argument("--only", nargs="+", default=[], metavar="STUDY|OUTPUT", help="these studies or outputs only")
    args = p.parse_args(argv)
    known = set(STUDIES) | {o for outputs in STUDIES.values() for o in outputs}
    if unknown := sorted(set(args.only) - known):
        print(
            f"studies: error: --only {unknown[0]}: not a study or study output ({', '.join(sorted(STUDIES))})",
            file=sys.stderr,
        )
        return 2
    runs = [r for r in RUNS if not args.only or r.module in args.only or r.output in args.only]
    try:
        plan = due(runs, ROOT)
        print("studies: to run:" if plan else "studies: every study output is current", flush=True)
        for run in plan:
            print(f"  python -m {run.args}", flush=True)
        if (missing := missing_inputs(plan, ROOT)) is not None:
            print(f"studies: error: {missing}", file=sys.stderr)
            return 1
        done: set[Run] = set()
        while not args.dry_run and (todo := [r for r in due(runs, ROOT) if r not in done]):
            run, start = todo[0], time.monotonic()
            if subprocess.run([sys.executable, "-m", *shlex.split(run.args)], cwd=ROOT).returncode != 0:
                print(
                    f"studies: error: `python -m {run.args}` failed; the runs after it did not start", file=sys.stderr
                )
                return 1
            done.add(run)
            print(f"studies: {run.module} ({run.output}) took {time.monotonic() - start:.0f} s", flush=True)
    except PipelineError as err:
        print(f"studies: error: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("studies: interrupted; a rerun resumes from the first part that is not current", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    console.run(main)
