"""PPO's own training diagnostics (approx KL, clip fraction, entropy loss, explained variance, value
loss, ...), one row per PPO update, through stable-baselines3's logger.

Every learner gets an SB3 :class:`~stable_baselines3.common.logger.Logger` whose only output is a
:class:`RowWriter` (a ``KVWriter``): the values SB3 records in ``PPO.train`` (its ``train/*`` keys,
``train/learning_rate`` included) land in a list of rows that the stage writes as
``<scheme>_diagnostics.tsv``. Two choices make the rows exact and reproducible:

- ``learn(..., log_interval=None)`` (:data:`LEARN_KWARGS`): SB3 dumps its logger *before* each
  ``train()``, so its own dumps pair an update's numbers with the next rollout's step count and
  never write the last update of a ``learn`` call. Instead :class:`DumpAfterUpdate` dumps right
  after each update (at the next rollout's start, or at the end of ``learn``), stamped with the
  learner's steps of that update. Without SB3's dumps, its ``time/*`` and ``rollout/*`` keys are
  never recorded either.
- :class:`RowWriter` drops every key of SB3's ``time/`` namespace all the same: ``time/fps`` and
  ``time/time_elapsed`` are wall clock (they would make two runs of one seed differ), and
  ``time/iterations`` / ``time/total_timesteps`` restate the step columns.

A custom logger set with ``set_logger`` survives repeated ``learn(reset_num_timesteps=False)``
calls (SB3 only builds its own when none was set), so one writer sees every chunk of a run. The
``cluster`` scheme's two learners write into the same rows, told apart by the ``learner`` column.
Rows: ``timesteps`` (the run's environment steps, all learners together: the x of the learning
curve), ``learner``, ``learner_timesteps`` (that learner's own steps), ``n_updates`` (SB3's count
of gradient epochs so far), then :data:`DIAGNOSTICS` in that order and any other ``train/*`` key SB3
records (e.g. ``std`` of a Gaussian policy), sorted.
"""

from __future__ import annotations

import csv
import re
from collections import defaultdict
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import KVWriter, Logger

from pcrl.errors import DataError, TrainingError, first_line

DIAGNOSTICS = (
    "approx_kl",
    "clip_fraction",
    "entropy_loss",
    "explained_variance",
    "value_loss",
    "policy_gradient_loss",
    "loss",
    "learning_rate",
    "clip_range",
)
"""SB3's ``train/*`` keys, in the order of the columns (and of the figure's panels)."""

LOSSES = ("loss", "policy_gradient_loss", "value_loss", "entropy_loss", "approx_kl")
"""The update's numbers that stop the run when one is not finite: the update has diverged, and
every later one would train on NaN."""

PANELS = (*DIAGNOSTICS[:6], "learning_rate", "std")
"""What the figure shows, one panel each (``std``: Gaussian policies only)."""

INDEX = ("timesteps", "learner", "learner_timesteps", "n_updates")
"""The columns that say which update a row is; the same in every seed of a scheme."""

WALL_CLOCK_PREFIX = "time/"
"""SB3's timing namespace (``time/fps``, ``time/time_elapsed``, ...): never written."""

LEARN_KWARGS: dict[str, Any] = {"log_interval": None}
"""For every ``learn`` call of a learner with diagnostics: no SB3 dumps of its own."""


def _number(value: Any) -> Any:
    """numpy scalars as Python numbers (np.float32 is no ``float`` and would print differently)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    return float(value)


class RowWriter(KVWriter):
    """Appends one row per logger dump to ``rows``: the index columns, then SB3's ``train/*`` values.

    Raises:
        TrainingError: one of :data:`LOSSES` is not finite (names the run, the update and the keys
            to look at).
    """

    def __init__(self, rows: list[dict[str, Any]], learner: str, run_steps: Callable[[], int], run: str = "") -> None:
        self.rows, self.learner, self.run_steps, self.run = rows, learner, run_steps, run or learner

    def write(self, key_values: dict[str, Any], key_excluded: dict[str, tuple[str, ...]], step: int = 0) -> None:
        values = {
            key.removeprefix("train/"): _number(value)
            for key, value in key_values.items()
            if not key.startswith(WALL_CLOCK_PREFIX)
        }
        if not values:
            return
        n_updates = values.pop("n_updates", None)
        if diverged := [k for k in LOSSES if k in values and not np.isfinite(values[k])]:
            raise TrainingError(
                f"{self.run}: PPO's {diverged[0]} is {values[diverged[0]]} after {step:,} steps of {self.learner}: "
                "the update diverged (look at ppo.potential_scale, ppo.learning_rate, ppo.normalize_reward)"
            )
        ordered = {k: values.pop(k) for k in DIAGNOSTICS if k in values}
        self.rows.append(
            {
                "timesteps": int(self.run_steps()),
                "learner": self.learner,
                "learner_timesteps": int(step),
                "n_updates": n_updates,
                **ordered,
                **dict(sorted(values.items())),
            }
        )

    def close(self) -> None:
        pass


class DumpAfterUpdate(BaseCallback):
    """Dumps the learner's logger once per PPO update, right after it: at the start of the next
    rollout, and at the end of each ``learn`` call (the chunk's last update)."""

    def _dump(self) -> None:
        if self.model.logger.name_to_value:
            self.model.logger.dump(step=self.model.num_timesteps)

    def _on_rollout_start(self) -> None:
        self._dump()

    def _on_training_end(self) -> None:
        self._dump()

    def _on_step(self) -> bool:
        return True


def record_diagnostics(
    model: BaseAlgorithm, learner: str, rows: list[dict[str, Any]], run_steps: Callable[[], int], run: str = ""
) -> BaseCallback:
    """Gives ``model`` a logger that appends its updates to ``rows``; returns the callback that each
    of its ``learn`` calls needs (with :data:`LEARN_KWARGS`). ``run_steps()``: the run's steps so far;
    ``run``: how a divergence names it (:class:`RowWriter`)."""
    model.set_logger(Logger(folder=None, output_formats=[RowWriter(rows, learner, run_steps, run)]))
    return DumpAfterUpdate()


def read_diagnostics(path: Path) -> list[dict[str, Any]]:
    """A ``<scheme>_diagnostics.tsv`` as rows (numbers parsed; empty cells become NaN).

    Raises:
        DataError: the file is missing, or not a whole table of numbers with the :data:`INDEX` columns.
    """
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f, delimiter="\t")
            rows, header = list(reader), reader.fieldnames or []
    except FileNotFoundError:
        raise DataError(f"{path}: file not found (re-run train_ppo)") from None
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise DataError(f"{path}: not a diagnostics table ({first_line(err)})") from None
    if not rows or not set(INDEX) <= set(header):
        raise DataError(f"{path}: not a diagnostics table (no rows, or not all of the columns {', '.join(INDEX)})")
    if len(set(header)) != len(header) or any(None in r or None in r.values() for r in rows):
        raise DataError(f"{path}: malformed diagnostics table (a column named twice, or a row of more or fewer cells)")
    try:
        return [
            {k: v if k == "learner" else (int(v) if k in INDEX else float(v) if v else np.nan) for k, v in r.items()}
            for r in rows
        ]
    except ValueError as err:
        raise DataError(f"{path}: malformed diagnostics table ({first_line(err)})") from None


def mean_diagnostics(runs: Sequence[list[dict[str, Any]]]) -> dict[str, list[dict[str, Any]]]:
    """Per learner, the mean over runs (seeds) of every diagnostic at each ``timesteps``: rows of
    the index columns, ``seeds`` (how many runs have that update) and the means, in step order."""
    groups: dict[tuple[str, int], list[dict[str, Any]]] = defaultdict(list)
    for rows in runs:
        for row in rows:
            groups[row["learner"], row["timesteps"]].append(row)
    out: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for (learner, _steps), rows in sorted(groups.items()):
        first = rows[0]
        mean = {k: float(np.mean([r[k] for r in rows])) for k in first if k not in INDEX}
        out[learner].append({**{k: first[k] for k in INDEX}, "seeds": len(rows), **mean})
    return dict(out)


def learner_files(folder: Path, scheme: str) -> list[Path]:
    """The aggregate's files of ``scheme``: ``<scheme>.tsv`` for one learner, ``<scheme>_<...>.tsv``
    (e.g. ``cluster_to_cluster``, ``cluster_to_goal``) for a scheme of several."""
    one = folder / f"{scheme}.tsv"
    return [one] if one.is_file() else sorted(folder.glob(f"{scheme}_*.tsv"))


def is_learner(name: str, scheme: str) -> bool:
    """Whether ``name`` can be a learner of ``scheme``: the scheme, or ``<scheme>_<word>`` (the
    aggregate names a file after it)."""
    return re.fullmatch(rf"{re.escape(scheme)}(_\w{{1,64}})?", name, re.ASCII) is not None


def seed_means(folder: Path, schemes: Sequence[str], seeds: Sequence[int]) -> dict[str, list[dict[str, Any]]]:
    """Per learner of every scheme, :func:`mean_diagnostics` of ``seed<N>/<scheme>_diagnostics.tsv``
    under ``folder`` (train_ppo's outputs) over ``seeds``.

    Raises:
        DataError: a damaged file (:func:`read_diagnostics`), one whose columns are not the first
            seed's, or a learner that is none of the scheme's.
    """
    out: dict[str, list[dict[str, Any]]] = {}
    for scheme in schemes:
        paths = [folder / f"seed{s}" / f"{scheme}_diagnostics.tsv" for s in seeds]
        runs = [read_diagnostics(path) for path in paths]
        for path, rows in zip(paths, runs):
            if set(rows[0]) != set(runs[0][0]):  # the mean is over the same diagnostics in every seed
                raise DataError(f"{path}: not the columns of {paths[0]} (re-run train_ppo)")
            if (wrong := next((r["learner"] for r in rows if not is_learner(r["learner"], scheme)), None)) is not None:
                raise DataError(f"{path}: learner {wrong[:40]!r} is not {scheme} or {scheme}_<name> (re-run train_ppo)")
        out |= mean_diagnostics(runs)
    return out


def as_columns(rows: Sequence[dict[str, Any]]) -> dict[str, np.ndarray]:
    """Rows (e.g. from :func:`read_diagnostics`) as numeric columns (``learner`` left out)."""
    return {k: np.array([r[k] for r in rows], dtype=float) for k in rows[0] if k != "learner"}
