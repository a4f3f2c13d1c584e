"""Fuzzing the input files the stages read: for any content, a reader returns the right value or
raises one :class:`~pcrl.errors.PipelineError` line that names the file, never another exception.

Each reader gets random bytes, its own valid file truncated, with bytes changed or spliced, and
valid files holding the wrong things (tables that do not fit the maze, missing columns, wrong
types or shapes). The last tests run stage CLIs on damaged files: one line ``<stage>: error: ...``,
exit 1, no traceback. ``PCRL_FUZZ_SCALE=10`` runs ten times the examples (a longer hunt).
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import csv
import io
import json
import math
import os
import shutil
import zipfile
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute  # noqa: F401 - pa.compute
import pyarrow.parquet as pq
import pytest
import torch
import yaml
from conftest import ROOT, TINY_MAZE, collect_to, shipped, shipped_params
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import Writer
from torch import nn
from warm_stages import run_stage

from pcrl.analysis.summary import RATES, area_under_curve, read_curve
from pcrl.codebase import digest
from pcrl.config import CpcConfig, ExploreConfig
from pcrl.data.trajectories import read_mcap, read_parquet
from pcrl.envs import WALKER_FILE, load_walker
from pcrl.envs.gridworld import GridWorldEnv, GridWorldTask
from pcrl.envs.maze import Maze
from pcrl.errors import PipelineError
from pcrl.params import load_params
from pcrl.representation.autoencoder import Autoencoder, load_autoencoder
from pcrl.representation.cpc import CPC, load_cpc, save_cpc
from pcrl.rl.diagnostics import INDEX, as_columns, mean_diagnostics, read_diagnostics
from pcrl.rl.ppo import Clusters
from pcrl.rl.receipts import RECEIPT, Entry, read_receipt, still_stands
from pcrl.walker import FEATURE_DIM, N_ACT, FrozenWalker, save_walker
from stages.aggregate import aggregate

pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning", "ignore::UserWarning")
"""Damaged numbers overflow or are NaN (numpy warns); torch warns of odd pickles before it refuses them."""

FUZZ = {"deadline": None, "suppress_health_check": [HealthCheck.function_scoped_fixture]}


def fuzz(examples: int) -> Any:
    """Hypothesis settings for one reader: ``examples`` inputs, no deadline (the CPUs are shared).
    The suite draws the same inputs on every run; ``PCRL_FUZZ_SCALE=N`` draws N times as many, new
    ones each run (a longer search)."""
    scale = os.environ.get("PCRL_FUZZ_SCALE")
    return settings(max_examples=round(examples * float(scale or 1)), derandomize=scale is None, **FUZZ)


def assert_one_line(err: BaseException, *paths: Path) -> None:
    """``err``'s message is one line naming one of ``paths``."""
    text = str(err)
    assert len(text.splitlines()) == 1, text
    assert any(str(p) in text for p in paths), (paths, text)


def outcome(read: Any, path: Path, *args: Any) -> Any:
    """``read(path, *args)``, or None after a PipelineError: one line that names ``path``. Any
    other exception fails the test."""
    try:
        return read(path, *args)
    except PipelineError as err:
        assert_one_line(err, path)
        return None


@st.composite
def damaged(draw: st.DrawFn, base: bytes) -> bytes:
    """``base`` (a valid file) damaged: random bytes, truncated, some bytes changed, a slice replaced."""
    how = draw(st.sampled_from(["random", "truncated", "changed", "spliced"]))
    if how == "random" or not base:  # nothing left to damage (e.g. metadata already emptied)
        return draw(st.binary(max_size=300))
    if how == "truncated":
        return base[: draw(st.integers(0, len(base) - 1))]
    data = bytearray(base)
    if how == "changed":
        for _ in range(draw(st.integers(1, 4))):
            data[draw(st.integers(0, len(data) - 1))] = draw(st.integers(0, 255))
        return bytes(data)
    start = draw(st.integers(0, len(data)))
    end = draw(st.integers(start, min(len(data), start + 64)))
    return bytes(data[:start]) + draw(st.binary(max_size=64)) + bytes(data[end:])


JSON_KEYS = st.sampled_from(["cells", "goal_cluster", "key", "files", "scheme", "seed", "final", "success_rate"])
JSON = st.recursive(
    st.none() | st.booleans() | st.integers(-3, 12) | st.floats() | st.text(max_size=6),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(JSON_KEYS | st.text(max_size=4), inner, max_size=4),
    max_leaves=12,
)
"""Any JSON value, its object keys often those the readers look for."""

DEEP = [b"[" * 100_000, b'{"cells": ' + b"[" * 5000, b"{" + b'"a": {' * 3000]
"""Nesting deeper than the JSON parser recurses."""


def decoded_json(content: bytes) -> tuple[bool, Any]:
    """``(True, value)`` for UTF-8 JSON text, ``(False, None)`` for anything else."""
    try:
        return True, json.loads(content.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        return False, None


# 1. The cluster table: models/<env>/clusters.json -----------------------------------------------
MAZE = Maze.parse(TINY_MAZE)


def cluster_table(maze: Maze = MAZE) -> dict[str, Any]:
    """A table that fits ``maze``: its left and right halves."""
    cells = [[int(r), int(c), int(c > 3)] for r, c in maze.free_cells]
    return {"goal_cluster": int(maze.goal[1] > 3), "cells": cells}


def fits(data: Any, maze: Maze = MAZE) -> bool:
    """Whether ``data`` is a cluster table of ``maze``: every free cell once, whole-number entries,
    ``goal_cluster`` the goal cell's."""
    if not isinstance(data, dict) or type(data.get("goal_cluster")) is not int:
        return False
    rows = data.get("cells")
    if not isinstance(rows, list) or not all(
        isinstance(row, list) and len(row) == 3 and all(type(v) is int for v in row) for row in rows
    ):
        return False
    cells = [(r, c) for r, c, _ in rows]
    free = {(int(r), int(c)) for r, c in maze.free_cells}
    if len(cells) != len(set(cells)) or set(cells) != free:
        return False
    return {(r, c): k for r, c, k in rows}[tuple(map(int, maze.goal))] == data["goal_cluster"]


def check_clusters(path: Path, content: bytes) -> None:
    """A cluster file of ``content`` reads as the table it holds if that fits the maze, else one line."""
    path.write_bytes(content)
    read = outcome(Clusters.read, path, MAZE)
    ok, data = decoded_json(content)
    if ok and fits(data):
        assert read == Clusters({(r, c): k for r, c, k in data["cells"]}, data["goal_cluster"])
    else:
        assert read is None, (content[:200], read)


@st.composite
def edited_table(draw: st.DrawFn) -> Any:
    """A valid cluster table with a few edits: cells dropped, listed twice, outside the maze,
    recoloured; entries or ``goal_cluster`` replaced by other values (bools, floats, strings...)."""
    data = cluster_table()
    cells = data["cells"]
    entry = st.integers(-2, 9) | st.booleans() | st.floats(-2, 9) | st.text(max_size=2) | st.none()
    for _ in range(draw(st.integers(0, 3))):
        i = draw(st.integers(0, len(cells) - 1)) if cells else 0
        edit = draw(st.sampled_from(["drop", "twice", "outside", "recolour", "entry", "row", "goal", "shape", "key"]))
        if edit == "drop" and cells:
            del cells[i]
        elif edit == "twice" and cells:
            cells.insert(draw(st.integers(0, len(cells))), list(cells[i]))
        elif edit == "outside":
            cells.append([draw(st.integers(-2, 7)), draw(st.integers(-2, 9)), 0])  # a wall, off the grid, or free
        elif edit == "recolour" and cells and isinstance(cells[i], list) and len(cells[i]) == 3:
            cells[i][2] = draw(st.integers(-3, 5))
        elif edit == "entry" and cells and isinstance(cells[i], list) and len(cells[i]) == 3:
            cells[i][draw(st.integers(0, 2))] = draw(entry)
        elif edit == "row" and cells:
            cells[i] = draw(JSON | st.lists(st.integers(0, 6), max_size=4))
        elif edit == "goal":
            data["goal_cluster"] = draw(entry | JSON)
        elif edit == "shape":
            data = draw(st.sampled_from([[data], cells, {"cells": {"0": cells}, "goal_cluster": 0}, {"cells": cells}]))
        else:
            data[draw(st.sampled_from(["extra", "cells", "goal_cluster"]))] = draw(JSON)
        if not isinstance(data, dict):
            break
    return data


@fuzz(150)
@given(data=edited_table())
def test_an_edited_cluster_table_is_read_as_it_is_or_refused_in_one_line(tmp_path, data):
    check_clusters(tmp_path / "clusters.json", json.dumps(data).encode())


@fuzz(100)
@given(content=JSON.map(lambda v: json.dumps(v).encode()) | damaged(json.dumps(cluster_table()).encode()))
@example(content=json.dumps(cluster_table()).encode())
@example(content=b"\xff\xfe" + json.dumps(cluster_table()).encode("utf-16-le"))
@example(content=DEEP[0])
@example(content=DEEP[1])
@example(content=b'{"cells": ' + b"[" * 900 + b"]" * 900 + b', "goal_cluster": 1}')
def test_any_cluster_file_is_read_right_or_refused_in_one_line(tmp_path, content):
    check_clusters(tmp_path / "clusters.json", content)


def test_a_missing_or_unreadable_cluster_table_is_named(tmp_path):
    assert outcome(Clusters.read, tmp_path / "nowhere.json", MAZE) is None
    assert outcome(Clusters.read, tmp_path, MAZE) is None  # a folder


# 2. Run receipts: models/<env>/ppo/seed<N>/runs.json --------------------------------------------
KEY = "0" * 64
"""The run key the receipt under test records (the stage's own, in these tests)."""


def seed_folders(tmp_path: Path) -> dict[str, Path]:
    """A seed's two folders with a run's files, and ``outside.txt`` beside them."""
    folders = {"models": tmp_path / "models", "metrics": tmp_path / "metrics"}
    for folder in folders.values():
        folder.mkdir(exist_ok=True)
    (folders["models"] / "sparse.zip").write_bytes(b"PK policy")
    (folders["metrics"] / "sparse.json").write_text('{"scheme": "sparse"}')
    (tmp_path / "outside.txt").write_text("not the run's")
    return folders


def receipt(folders: dict[str, Path]) -> dict[str, Any]:
    """A receipt of one run, ``sparse``, that wrote the files in ``folders``."""
    files = {f"{name}/{f.name}": digest(f.read_bytes()) for name, folder in folders.items() for f in folder.iterdir()
             if f.name != RECEIPT}  # fmt: skip
    return {"sparse": {"key": KEY, "files": dict(sorted(files.items()))}}


def entries(data: Any) -> dict[str, Entry]:
    """What a receipt holding ``data`` lists: every scheme's key and files, or nothing if any entry
    is not ``{"key": ..., "files": {name: digest}}`` (all its runs are then trained again)."""
    if not isinstance(data, dict) or not all(
        isinstance(e, dict) and "key" in e and isinstance(e.get("files"), dict) for e in data.values()
    ):
        return {}
    return {s: Entry(str(e["key"]), {str(k): str(v) for k, v in e["files"].items()}) for s, e in data.items()}


def stands(entry: Entry, folders: dict[str, Path]) -> bool:
    """Whether each file ``entry`` lists is one in ``folders`` (``<folder>/<name>``) with the digest it records."""
    if entry.key != KEY or not entry.files:
        return False
    present = {f"{name}/{f.name}": digest(f.read_bytes()) for name, folder in folders.items() for f in folder.iterdir()}
    return all(present.get(name) == expected for name, expected in entry.files.items())


def check_receipt(folders: dict[str, Path], content: bytes) -> None:
    """A damaged receipt reads as no runs (they train again), never as an error (module doc)."""
    (folders["models"] / RECEIPT).write_bytes(content)
    read = read_receipt(folders["models"])
    ok, data = decoded_json(content)
    assert read == (entries(data) if ok else {})
    for entry in read.values():
        assert still_stands(entry, KEY, folders) is stands(entry, folders)


@fuzz(100)
@given(content=st.data())
def test_a_damaged_receipt_reads_as_no_runs(tmp_path, content):
    folders = seed_folders(tmp_path)
    base = json.dumps(receipt(folders)).encode()
    check_receipt(folders, content.draw(damaged(base) | JSON.map(lambda v: json.dumps(v).encode())))


@pytest.mark.parametrize("content", [*DEEP, b"", b"\xff\xfe{}", b"[]", b'{"sparse": {"key": 1}}'])
def test_a_receipt_that_does_not_parse_reads_as_no_runs(tmp_path, content):
    check_receipt(seed_folders(tmp_path), content)


FILE_NAMES = st.sampled_from(
    [
        "models/sparse.zip",
        "metrics/sparse.json",
        "models/../outside.txt",
        "metrics//etc/hostname",
        "models/",
        "models/.",
        "models/..",
        "models",
        "sparse.zip",
        "other/sparse.zip",
        "metrics/sub/sparse.json",
        "models/" + "a" * 300,
        "models/a\0b",
        "metrics/" + "é" * 200,
    ]
) | st.text(max_size=12)
"""Names of a run's files in a receipt: its own, others' (outside the seed's folders), ones no file has."""


@st.composite
def edited_receipt(draw: st.DrawFn, folders: dict[str, Path], outside: Path) -> dict[str, Any]:
    """A valid receipt whose files are renamed (paths out of the folders, too long, odd characters),
    added or dropped, with right or wrong digests."""
    data = receipt(folders)
    files = data["sparse"]["files"]
    known = {"models/../outside.txt": digest(outside.read_bytes())}  # with its right digest
    for _ in range(draw(st.integers(0, 3))):
        edit = draw(st.sampled_from(["add", "rename", "drop", "digest", "key"]))
        name = draw(FILE_NAMES)
        if edit == "add":
            files[name] = known.get(name, draw(st.sampled_from([*files.values(), "x"])))
        elif edit == "rename" and files:
            files[name] = files.pop(draw(st.sampled_from(sorted(files))))
        elif edit == "drop" and files:
            files.pop(draw(st.sampled_from(sorted(files))))
        elif edit == "digest" and files:
            files[draw(st.sampled_from(sorted(files)))] = draw(st.text(max_size=64))
        else:
            data["sparse"]["key"] = draw(st.sampled_from([KEY, "1" * 64, 0]))
    return data


@fuzz(80)
@given(data=st.data())
@example(data=None)
def test_a_receipt_stands_only_for_its_own_intact_files(tmp_path, data):
    folders = seed_folders(tmp_path)
    if data is None:  # a file outside the seed's folders, with its right digest: not the run's
        edited = receipt(folders)
        edited["sparse"]["files"]["models/../outside.txt"] = digest((tmp_path / "outside.txt").read_bytes())
    else:
        edited = data.draw(edited_receipt(folders, tmp_path / "outside.txt"))
    check_receipt(folders, json.dumps(edited).encode())


def test_an_intact_receipt_stands(tmp_path):
    folders = seed_folders(tmp_path)
    (folders["models"] / RECEIPT).write_text(json.dumps(receipt(folders)))
    assert still_stands(read_receipt(folders["models"])["sparse"], KEY, folders)


# 3. Learning curves, diagnostics and run records: metrics/<env>/ppo/seed<N>/ ---------------------
CURVE_COLUMNS = ["timesteps", "success_rate", "sparse_return", "mean_steps", "steps_to_goal"]
DIAGNOSTIC_COLUMNS = ["timesteps", "learner", "learner_timesteps", "n_updates", "approx_kl", "explained_variance"]
CELL = st.sampled_from(["0", "1", "0.5", "-3", "1e3", "", "nan", "inf", "sparse", "1.5.2", " 7 ", '"', "a\tb"])


@st.composite
def table_text(draw: st.DrawFn, columns: list[str], valid: bool) -> bytes:
    """A TSV with ``columns``: with ``valid``, whole and numeric (the learner column a name);
    otherwise columns dropped, added or repeated, ragged rows, any cells, odd characters."""
    header = list(columns)
    if not valid:
        for _ in range(draw(st.integers(0, 2))):
            edit = draw(st.sampled_from(["drop", "add", "repeat"]))
            if edit == "drop" and header:
                header.pop(draw(st.integers(0, len(header) - 1)))
            elif edit == "add":
                header.append(draw(st.sampled_from(["end_x", "", "std"]) | st.text(max_size=4)))
            elif header:
                header.append(draw(st.sampled_from(header)))
    number = st.integers(0, 5000).map(str) | st.floats(allow_nan=False, allow_infinity=False).map(repr)
    rows = []
    for _ in range(draw(st.integers(0 if not valid else 1, 4))):
        cells = [
            draw(st.sampled_from(["sparse", "cluster_to_goal"]) if c == "learner" else
                 st.integers(0, 5000).map(str) if c in DIAGNOSTIC_COLUMNS[:4] else number | st.just(""))
            for c in header
        ]  # fmt: skip
        if not valid:
            for _ in range(draw(st.integers(0, 2))):
                edit = draw(st.sampled_from(["cell", "cut", "extend"]))
                if edit == "cell" and cells:
                    cells[draw(st.integers(0, len(cells) - 1))] = draw(CELL | st.text(max_size=3))
                elif edit == "cut":
                    cells = cells[: draw(st.integers(0, len(cells)))]
                else:
                    cells.append(draw(CELL))
        rows.append(cells)
    text = "\n".join("\t".join(r) for r in [header, *rows]) + draw(st.sampled_from(["\n", "", "\n\n", "\r\n"]))
    return text.encode()


def parsed_table(content: bytes) -> tuple[list[str], list[list[str]]] | None:
    """A TSV's header and rows, or None unless it is UTF-8 text of unique column names and rows
    of as many cells."""
    try:
        rows = [r for r in csv.reader(io.StringIO(content.decode("utf-8"), newline=""), delimiter="\t") if r]
    except (UnicodeDecodeError, csv.Error):
        return None
    if not rows or len(set(rows[0])) != len(rows[0]) or any(len(r) != len(rows[0]) for r in rows[1:]):
        return None
    return rows[0], rows[1:]


def number(cell: str, whole: bool = False) -> float | None:
    """``cell`` as a number (empty: NaN), None if it is none."""
    try:
        return int(cell) if whole else float(cell) if cell else math.nan
    except ValueError:
        return None


def expected_curve(content: bytes) -> dict[str, np.ndarray] | None:
    """The columns of a learning curve: numbers, at least one row, ``timesteps`` (finite) and
    ``success_rate`` (every cell a share from 0 to 1); a band's success (``success_far``, …) a
    share or empty."""
    table = parsed_table(content)
    if table is None or not table[1] or not {"timesteps", "success_rate"} <= set(table[0]):
        return None
    columns = {k: [number(r[i]) for r in table[1]] for i, k in enumerate(table[0])}
    if any(None in v for v in columns.values()) or not np.isfinite(columns["timesteps"]).all():
        return None
    for rate in (k for k in RATES if k in columns):
        values = np.array(columns[rate], dtype=float)
        empty_ok = rate != "success_rate"
        if ((values < 0) | (values > 1)).any() or (not empty_ok and np.isnan(values).any()):
            return None
    return {k: np.array(v) for k, v in columns.items()}


def expected_diagnostics(content: bytes) -> list[dict[str, Any]] | None:
    """The rows of a diagnostics table: the index columns whole numbers, the learner a name, numbers."""
    table = parsed_table(content)
    if table is None or not table[1] or not set(INDEX) <= set(table[0]):
        return None
    rows = [{k: v if k == "learner" else number(v, k in INDEX) for k, v in zip(table[0], r)} for r in table[1]]
    return None if any(v is None for r in rows for v in r.values()) else rows


def check_curve(path: Path, content: bytes) -> None:
    path.write_bytes(content)
    read, expected = outcome(read_curve, path), expected_curve(content)
    if expected is None:
        assert read is None, (content, read)
        return
    assert read is not None and list(read) == list(expected), content
    for column, values in expected.items():
        np.testing.assert_array_equal(read[column], values)
    area_under_curve(read)


def check_diagnostics(path: Path, content: bytes) -> None:
    path.write_bytes(content)
    read, expected = outcome(read_diagnostics, path), expected_diagnostics(content)
    if expected is None:
        assert read is None, (content, read)
        return
    assert read is not None and len(read) == len(expected), content
    for got, want in zip(read, expected):
        assert list(got) == list(want) and all(type(got[k]) is type(want[k]) for k in want)
        np.testing.assert_array_equal(*([v for k, v in r.items() if k != "learner"] for r in (got, want)))
        assert got["learner"] == want["learner"]
    mean_diagnostics([read, read])
    as_columns(read)


CURVE = "\n".join(["\t".join(CURVE_COLUMNS), "0\t0\t0\t100\t", "1024\t0.5\t0.5\t60\t12"]).encode() + b"\n"
DIAGNOSTICS = (
    "\n".join(
        ["\t".join(DIAGNOSTIC_COLUMNS), "1024\tsparse\t1024\t10\t0.01\t", "2048\tsparse\t2048\t20\t0.02\t0.5"]
    ).encode()
    + b"\n"
)
HEAD = b"timesteps\tsuccess_rate\n"
ODD_TABLES = [b"", b"\n", b"\x00" * 10, HEAD + b"0\t0\x00\n", HEAD, b"\xef\xbb\xbf" + HEAD + b"0\t0\n",
              b"timesteps\ttimesteps\tsuccess_rate\n0\t1\t0\n", HEAD + b"0\t" + b"1" * 200_000 + b"\n",
              HEAD + b'0\t"0\n', HEAD + b"\t0\n", HEAD + b"inf\t0\n"]  # fmt: skip


@fuzz(120)
@given(content=st.booleans().flatmap(lambda valid: table_text(CURVE_COLUMNS, valid)) | damaged(CURVE))
@example(content=CURVE)
def test_any_learning_curve_is_read_right_or_refused_in_one_line(tmp_path, content):
    check_curve(tmp_path / "sparse_curve.tsv", content)


@fuzz(120)
@given(content=st.booleans().flatmap(lambda valid: table_text(DIAGNOSTIC_COLUMNS, valid)) | damaged(DIAGNOSTICS))
@example(content=DIAGNOSTICS)
def test_any_diagnostics_table_is_read_right_or_refused_in_one_line(tmp_path, content):
    check_diagnostics(tmp_path / "sparse_diagnostics.tsv", content)


@pytest.mark.parametrize("content", ODD_TABLES)
def test_odd_tables_are_read_right_or_refused_in_one_line(tmp_path, content):
    check_curve(tmp_path / "sparse_curve.tsv", content)
    check_diagnostics(tmp_path / "sparse_diagnostics.tsv", content.replace(b"success_rate", b"learner"))


def test_a_missing_or_unreadable_table_is_named(tmp_path):
    for read in (read_curve, read_diagnostics):
        assert outcome(read, tmp_path / "nowhere.tsv") is None
        assert outcome(read, tmp_path) is None  # a folder


@st.composite
def edited_tsv(draw: st.DrawFn, base: bytes) -> bytes:
    """A valid TSV with cells replaced, a column or a row dropped, or a row cut short."""
    rows = [line.split("\t") for line in base.decode().splitlines()]
    for _ in range(draw(st.integers(1, 3))):
        edit, r = draw(st.sampled_from(["cell", "column", "row", "cut"])), draw(st.integers(0, len(rows) - 1))
        if edit == "cell" and rows[r]:
            rows[r][draw(st.integers(0, len(rows[r]) - 1))] = draw(CELL | st.text(max_size=3))
        elif edit == "column" and rows[0]:
            c = draw(st.integers(0, len(rows[0]) - 1))
            rows = [row[:c] + row[c + 1 :] for row in rows]
        elif edit == "row" and len(rows) > 1:
            del rows[r]
        else:
            rows[r] = rows[r][: draw(st.integers(0, len(rows[r])))]
    return "\n".join("\t".join(row) for row in rows).encode() + b"\n"


@st.composite
def edited_json(draw: st.DrawFn, base: bytes) -> bytes:
    """A valid JSON object with a few values, at any depth, removed or replaced by any JSON."""
    data = json.loads(base)
    for _ in range(draw(st.integers(1, 3))):
        node = data
        while isinstance(node, dict) and node and draw(st.booleans()):
            child = node[draw(st.sampled_from(sorted(node)))]
            if not isinstance(child, dict) or not child:
                break
            node = child
        if isinstance(node, dict) and node:
            key = draw(st.sampled_from(sorted(node)))
            if draw(st.booleans()):
                del node[key]
            else:
                node[key] = draw(JSON)
    return json.dumps(data).encode()


def contents(base: bytes, path: Path) -> st.SearchStrategy[bytes | None]:
    """Damaged contents for ``path`` (None: the file is gone)."""
    edited = edited_json(base) if path.suffix == ".json" else edited_tsv(base)
    return st.one_of(damaged(base), edited, edited, st.just(None))


COMMITTED = ROOT / "metrics" / "umaze"


class Quiet(tuple):
    """A fixture's value that Hypothesis's reports name only (its repr would print every env's params)."""

    def __repr__(self) -> str:
        return "<aggregate inputs>"


@pytest.fixture
def aggregate_inputs(tmp_path: Path) -> tuple[Any, Any, list[Path]]:
    """The aggregate stage's arguments over a copy of the default env's committed metrics, its
    params (fewer bootstrap resamples) and the input files."""
    runs = tmp_path / "ppo"
    shutil.copytree(COMMITTED / "ppo", runs)
    for name in ("cpc", "distance", "walker"):
        shutil.copyfile(COMMITTED / f"{name}.json", tmp_path / f"{name}.json")
    out = tmp_path / "out"
    args = argparse.Namespace(
        runs=str(runs), cpc_metrics=str(tmp_path / "cpc.json"), distance_metrics=str(tmp_path / "distance.json"),
        walker_metrics=str(tmp_path / "walker.json"), headline=str(out / "headline.json"),
        summary=str(out / "summary.json"), table=str(out / "summary.md"), curves=str(out / "curves"),
        diagnostics=str(out / "diagnostics"),
    )  # fmt: skip
    params = load_params(ROOT / "params.yaml")
    params = params.model_copy(update={"statistics": params.statistics.model_copy(update={"resamples": 200})})
    files = sorted(runs.glob("seed*/*")) + [tmp_path / f"{name}.json" for name in ("cpc", "distance", "walker")]
    return Quiet((args, params, files))


@fuzz(60)
@given(data=st.data())
def test_the_aggregate_stage_reads_any_damaged_metrics_file_or_names_it_in_one_line(aggregate_inputs, data):
    args, params, files = aggregate_inputs
    path = data.draw(st.sampled_from(files), label="file")
    base = path.read_bytes()
    content = data.draw(contents(base, path), label="content")
    try:
        path.unlink() if content is None else path.write_bytes(content)
        aggregate(args, params)
    except PipelineError as err:
        text = str(err)
        assert len(text.splitlines()) == 1, text
        assert str(path) in text or text.startswith(f"{args.runs}: runs missing"), (path, text)
    finally:
        path.write_bytes(base)


@pytest.mark.parametrize(
    ("name", "content"),
    [("cpc", {"accuracy_mean": "high"}), ("cpc", {"accuracy_mean": [0.4]}), ("cpc", []),
     ("distance", {"latent": {"spearman": "0.8x"}}), ("walker", {"speed": "fast"}), ("walker", {"walker": 1})],
)  # fmt: skip
def test_the_aggregate_stage_names_a_metrics_file_with_a_wrong_field(aggregate_inputs, name, content):
    args, params, _ = aggregate_inputs
    path = Path(getattr(args, f"{name}_metrics"))
    path.write_text(json.dumps(json.loads(path.read_text()) | content if isinstance(content, dict) else content))
    with pytest.raises(PipelineError) as err:
        aggregate(args, params)
    assert_one_line(err.value, path)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), 5.0, -3.0])
def test_the_aggregate_stage_refuses_a_success_rate_that_is_no_share_of_episodes(aggregate_inputs, value):
    """NaN, inf, 5 or −3 as a run's final success would reach headline.json, a DVC metric."""
    args, params, files = aggregate_inputs
    path = next(f for f in files if f.suffix == ".json" and f.parent.name.startswith("seed"))
    run = json.loads(path.read_text())
    run["final"]["success_rate"] = value
    path.write_text(json.dumps(run))  # json writes NaN and Infinity, and reads them back
    with pytest.raises(PipelineError) as err:
        aggregate(args, params)
    assert_one_line(err.value, path)
    assert not (Path(args.headline)).exists()


@pytest.mark.parametrize("cell", ["1.5", "-0.25", "", "inf"])
def test_the_aggregate_stage_refuses_a_curve_whose_success_is_no_share_of_episodes(aggregate_inputs, cell):
    args, params, files = aggregate_inputs
    path = next(f for f in files if f.name.endswith("_curve.tsv"))
    header, first, *rest = path.read_text().splitlines()
    cells = first.split("\t")
    cells[header.split("\t").index("success_rate")] = cell
    path.write_text("\n".join([header, "\t".join(cells), *rest]) + "\n")
    with pytest.raises(PipelineError) as err:
        aggregate(args, params)
    assert_one_line(err.value, path)


# 4. Checkpoints: models/<env>/cpc.pt, the texture study's autoencoder.pt ------------------------
CPC_CFG = shipped(CpcConfig, hidden_dim=16, embedding_dim=8, context_dim=16, context_length=4, predict_length=3,
                  epochs=1, batch_size=8)  # fmt: skip
FRAMES_CFG = shipped(CpcConfig, encoder="conv", hidden_dim=8, embedding_dim=6, context_length=3, predict_length=2)
SHAPES = st.sampled_from([[5, 7, 3], [5, 7], [5, 7, 4], [105], [], [0, 7, 3], [-1, 7, 3], [5.0, 7.0, 3.0], "573", None])


class Unlisted:
    """A class torch's weights-only loader refuses to build."""


@st.composite
def wrong_blob(draw: st.DrawFn, blob: dict[str, Any]) -> Any:
    """What a torch file may hold instead of ``blob`` (a checkpoint's dict): no dict at all, keys
    dropped or replaced, another obs shape or config, a state dict with a weight missing, added,
    reshaped, retyped or not finite, objects the weights-only loader refuses."""
    blob = copy.deepcopy(blob)
    state = blob["state_dict"]
    for _ in range(draw(st.integers(1, 3))):
        edit = draw(st.sampled_from(["other", "key", "shape", "config", "drop", "add", "reshape", "dtype", "nan"]))
        name = draw(st.sampled_from(sorted(state))) if state else "x"
        if edit == "other":
            return draw(st.sampled_from([{}, [blob], torch.zeros(3), "cpc", None, {"state_dict": state}, np.zeros(3),
                                         Unlisted(), {1, 2}]))  # fmt: skip
        if edit == "key":
            blob[draw(st.sampled_from(sorted(blob)))] = draw(JSON | st.just(torch.ones(2)))
        elif edit == "shape":
            blob["obs_shape"] = draw(SHAPES)
        elif edit == "config" and isinstance(blob.get("config"), dict):
            key = draw(st.sampled_from(sorted(blob["config"])))
            if draw(st.booleans()):
                del blob["config"][key]
            else:
                blob["config"][key] = draw(JSON)
        elif edit == "drop" and state:
            del state[name]
        elif edit == "add":
            state[draw(st.sampled_from(["extra.weight", "encoder.net.9.weight"]))] = torch.zeros(2)
        elif edit == "reshape" and state:
            state[name] = torch.zeros(draw(st.sampled_from([(1,), (2, 3), (0,), ()])))
        elif edit == "dtype" and state:
            state[name] = state[name].to(draw(st.sampled_from([torch.int64, torch.float64, torch.bool, torch.uint8])))
        elif edit == "nan" and state and state[name].is_floating_point() and state[name].numel():
            state[name] = state[name].clone().view(-1).index_fill(0, torch.tensor([0]), math.nan).view_as(state[name])
    return blob


def check_checkpoint(path: Path, load: Any, build: type, saved: Any) -> None:
    """``load(path)`` gives the model of class ``build`` that ``saved`` (what the file holds, None if
    it is no torch file) describes, with its weights, in eval mode, or one DataError line."""
    model = outcome(load, path)
    if model is None:
        return
    assert isinstance(model, build) and not model.training and isinstance(saved, dict)
    assert model.obs_shape == tuple(saved["obs_shape"])
    weights = model.state_dict()
    assert sorted(weights) == sorted(saved["state_dict"])
    for name, tensor in saved["state_dict"].items():
        assert torch.equal(weights[name], tensor.to(weights[name].dtype)), name
    assert all(torch.isfinite(t).all() for t in weights.values())


def saved_blob(path: Path) -> Any:
    """What a torch file holds as the loaders read it (weights only; None if they cannot)."""
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception:
        return None


def checkpoint_base(path: Path, frames: bool) -> bytes:
    """A small untrained CPC (or frames autoencoder) saved to ``path``; its bytes."""
    model = Autoencoder((16, 16, 3), FRAMES_CFG) if frames else CPC((5, 7, 3), CPC_CFG)
    save_cpc(model, FRAMES_CFG if frames else CPC_CFG, path)
    return path.read_bytes()


def loader(frames: bool) -> tuple[Any, type]:
    """The loader of a CPC checkpoint or the autoencoder's, and the class it builds."""
    return (load_autoencoder, Autoencoder) if frames else (load_cpc, CPC)


@fuzz(50)
@given(frames=st.booleans(), data=st.data())
def test_any_checkpoint_file_is_loaded_right_or_refused_in_one_line(tmp_path, frames, data):
    path = tmp_path / ("autoencoder.pt" if frames else "cpc.pt")
    base = checkpoint_base(path, frames)
    path.write_bytes(data.draw(damaged(base) | st.just(base)))
    check_checkpoint(path, *loader(frames), saved_blob(path))


@fuzz(80)
@given(frames=st.booleans(), data=st.data())
def test_a_torch_file_holding_the_wrong_things_is_refused_in_one_line(tmp_path, frames, data):
    path = tmp_path / ("autoencoder.pt" if frames else "cpc.pt")
    checkpoint_base(path, frames)
    blob = data.draw(wrong_blob(torch.load(path, weights_only=True)))
    torch.save(blob, path)
    check_checkpoint(path, *loader(frames), blob)


def test_a_missing_checkpoint_or_a_zip_of_other_files_is_named(tmp_path):
    assert outcome(load_cpc, tmp_path / "nowhere.pt") is None
    assert outcome(load_cpc, tmp_path) is None
    with zipfile.ZipFile(tmp_path / "cpc.pt", "w") as archive:
        archive.writestr("cpc/data.pkl", b"not a pickle")
        archive.writestr("notes.txt", "hello")
    assert outcome(load_cpc, tmp_path / "cpc.pt") is None


# 5. The AntMaze walker: models/<env>/walker/walker.pt (the train_walker stage) -----------------
def walker_base(folder: Path, hidden: int = 16) -> Path:
    """A small untrained walker written as train_walker writes one."""
    torch.manual_seed(0)
    policy = SimpleNamespace(
        mlp_extractor=SimpleNamespace(policy_net=nn.Sequential(nn.Linear(FEATURE_DIM, hidden), nn.Tanh())),
        action_net=nn.Linear(hidden, N_ACT),
    )
    vecnormalize = SimpleNamespace(
        norm_obs=True, obs_rms=SimpleNamespace(mean=np.zeros(FEATURE_DIM), var=np.full(FEATURE_DIM, 2.0)),
        clip_obs=10.0, epsilon=1e-8,
    )  # fmt: skip
    folder.mkdir(exist_ok=True)
    save_walker(folder / WALKER_FILE, SimpleNamespace(policy=policy), vecnormalize, {"note": "test"})
    return folder / WALKER_FILE


@st.composite
def wrong_walker(draw: st.DrawFn, blob: dict[str, Any]) -> Any:
    """A walker file's dict with layers dropped, added, reshaped or not finite, normalisation
    statistics of another shape or negative, keys dropped or replaced, or no dict at all."""
    blob = copy.deepcopy(blob)

    def layer(key: str) -> tuple[list, int] | None:
        """The list of weights or biases, and one of its indices (None if there is none)."""
        layers = blob.get(key)
        return (layers, draw(st.integers(0, len(layers) - 1))) if isinstance(layers, list) and layers else None

    for _ in range(draw(st.integers(1, 3))):
        edit = draw(st.sampled_from(["other", "key", "drop", "layer", "bias", "stats", "var", "nan", "clip", "meta"]))
        if edit == "other":
            return draw(st.sampled_from([{}, [blob], torch.zeros(3), None, {"format": "pcrl-walker-1"}, Unlisted()]))
        if edit == "key":
            blob[draw(st.sampled_from(sorted(blob)))] = draw(JSON | st.just(torch.ones(2)))
        elif edit == "drop" and (found := layer(draw(st.sampled_from(["weights", "biases"])))):
            found[0].pop(found[1])
        elif edit == "layer" and (found := layer("weights")):
            found[0][found[1]] = torch.zeros(draw(st.sampled_from([(16, 5), (5, FEATURE_DIM), (N_ACT, 5), (4,)])))
        elif edit == "bias" and (found := layer("biases")):
            found[0][found[1]] = torch.zeros(draw(st.sampled_from([(5,), (16, 1), ()])))
        elif edit == "stats":
            blob[draw(st.sampled_from(["obs_mean", "obs_var"]))] = torch.zeros(draw(st.sampled_from([5, 29, 0])))
        elif edit == "var":
            blob["obs_var"] = torch.full((FEATURE_DIM,), draw(st.sampled_from([-1.0, 0.0, math.inf])))
            blob["epsilon"] = 0.0
        elif edit == "nan" and (found := layer("weights")) and isinstance(found[0][found[1]], torch.Tensor):
            found[0][found[1]] = torch.full_like(found[0][found[1]], math.nan)
        elif edit == "clip":
            blob["clip_obs"] = draw(st.sampled_from([math.nan, -1.0, 0.0, "10", None]))
        else:
            blob["meta"] = draw(JSON)
    return blob


def check_walker(folder: Path) -> None:
    """``load_walker(folder)`` gives a walker whose actions are 8 numbers in [-1, 1] for any ant
    state, or one DataError line naming the file."""
    walker = outcome(load_walker, folder)
    if walker is None:
        return
    assert isinstance(walker, FrozenWalker)
    states = np.random.default_rng(0).normal(0, 3, (4, 29))
    states[:, 3] = 1.0  # an upright quaternion
    actions = walker.act(states, np.array([0.0, 1.0, -2.0, 3.0]))
    assert actions.shape == (4, N_ACT) and np.isfinite(actions).all() and np.abs(actions).max() <= 1.0


@fuzz(50)
@given(data=st.data())
def test_any_walker_file_is_loaded_right_or_refused_in_one_line(tmp_path, data):
    path = walker_base(tmp_path / "walker")
    base = path.read_bytes()
    path.write_bytes(data.draw(damaged(base) | st.just(base)))
    check_walker(path.parent)


@fuzz(80)
@given(data=st.data())
def test_a_walker_file_holding_the_wrong_things_is_refused_in_one_line(tmp_path, data):
    path = walker_base(tmp_path / "walker")
    torch.save(data.draw(wrong_walker(torch.load(path, weights_only=True))), path)
    check_walker(path.parent)


def test_a_missing_walker_or_a_zip_of_other_files_is_named(tmp_path):
    folder = tmp_path / "walker"
    assert outcome(load_walker, folder) is None  # no folder
    folder.mkdir()
    assert outcome(load_walker, folder) is None  # no walker.pt
    (folder / WALKER_FILE).mkdir()
    assert outcome(load_walker, folder) is None  # a folder in its place
    (folder / WALKER_FILE).rmdir()
    with zipfile.ZipFile(folder / WALKER_FILE, "w") as archive:
        archive.writestr("walker/data.pkl", b"\x80\x02}q\x00.")
        archive.writestr("walker/version", "3\n")
    assert outcome(load_walker, folder) is None
    (folder / WALKER_FILE).unlink()
    (folder / "none.json").write_text('{"walker": null}')
    assert load_walker(folder) is None  # an env without a walker: train_walker's marker


# 6. Trajectories: data/<env>/trajectories.parquet and .mcap (the collect stage) ----------------
@pytest.fixture
def trajectories(tmp_path: Path) -> tuple[Path, Path]:
    """A small data set of the tiny maze, as the collect stage writes it: (parquet, mcap)."""
    cfg = shipped(GridWorldEnv, kind="gridworld", seed=3, task=GridWorldTask(maze=TINY_MAZE, max_steps=20, spawn="all"),
                  collect=shipped(ExploreConfig, trajectories=3, steps=6))  # fmt: skip
    folder = tmp_path / "base"
    folder.mkdir()
    return collect_to(cfg, folder)


def check_trajectories(path: Path, read: Any) -> None:
    """``read(path)`` gives steps that add up (the metadata's count and shapes, the schema's types,
    numbered walks), or one DataError line naming the file."""
    data = outcome(read, path)
    if data is None:
        return
    meta, n = data.meta, len(data)
    assert n == meta["rows"] and data.obs.shape == (n, *meta["obs_shape"])
    assert data.obs.dtype == np.dtype(meta.get("obs_dtype", "float32"))
    assert data.episode.dtype == data.t.dtype == np.int32 and data.reward.dtype == np.float32
    assert data.terminated.dtype == data.truncated.dtype == bool
    expected_action = (n,) if meta["action_dim"] is None else (n, meta["action_dim"])
    assert data.action.shape == expected_action
    assert {k: str(v.dtype) for k, v in data.truth.items()} == meta["truth"]
    starts = np.flatnonzero(data.t == 0)
    assert (np.diff(data.t)[np.diff(data.episode) == 0] == 1).all()
    assert (data.episode[starts] == np.arange(len(starts))).all()


@fuzz(60)
@given(data=st.data())
def test_any_trajectory_file_is_read_right_or_refused_in_one_line(trajectories, tmp_path, data):
    source = data.draw(st.sampled_from(trajectories))
    path = tmp_path / source.name
    path.write_bytes(data.draw(damaged(source.read_bytes()) | st.just(source.read_bytes())))
    check_trajectories(path, read_mcap if path.suffix == ".mcap" else read_parquet)


def write_parquet(path: Path, table: pa.Table, rows: str | None) -> None:
    """``table`` as a trajectory Parquet file, ``rows`` its row-count record (None: none)."""
    with pq.ParquetWriter(path, table.schema) as writer:
        writer.write_table(table)
        if rows is not None:
            writer.add_key_value_metadata({"pcrl.rows": rows})


@st.composite
def wrong_table(draw: st.DrawFn, table: pa.Table) -> tuple[pa.Table, str | None]:
    """A trajectory table with columns dropped, renamed, added or of other types, nulls, rows
    dropped or reordered, and its metadata record edited; and its row-count record."""
    rows: str | None = str(table.num_rows)
    for _ in range(draw(st.integers(1, 3))):
        edit = draw(st.sampled_from(["drop", "rename", "add", "cast", "nulls", "rows", "order", "meta", "count"]))
        if not table.num_columns:
            break
        i = draw(st.integers(0, table.num_columns - 1))
        name, column = table.column_names[i], table.column(i)
        if edit == "drop":
            table = table.remove_column(i)
        elif edit == "rename":
            names = table.column_names
            table = table.rename_columns(names[:i] + [draw(st.sampled_from(["obs", "episode", "x"]))] + names[i + 1 :])
        elif edit == "add":
            table = table.append_column(draw(st.sampled_from(["extra", "row"])), pa.array(np.zeros(table.num_rows)))
        elif edit == "cast":
            kind = draw(st.sampled_from([pa.int64(), pa.float64(), pa.string(), pa.bool_(), pa.list_(pa.float64())]))
            with contextlib.suppress(pa.ArrowInvalid, pa.ArrowNotImplementedError):  # no such cast
                table = table.set_column(i, name, column.cast(kind))
        elif edit == "nulls" and table.num_rows:
            mask = pa.array(np.arange(table.num_rows) == draw(st.integers(0, table.num_rows - 1)))
            table = table.set_column(i, name, pa.compute.if_else(mask, pa.scalar(None, column.type), column))
        elif edit == "rows":
            table = table.slice(draw(st.integers(0, 3)), draw(st.integers(0, table.num_rows)))
        elif edit == "order":
            table = table.take(np.random.default_rng(draw(st.integers(0, 9))).permutation(table.num_rows))
        elif edit == "meta":
            meta = (table.schema.metadata or {}).get(b"pcrl", b"{}")
            edits = edited_json(meta) | damaged(meta) if decoded_json(meta)[0] else damaged(meta)
            table = table.replace_schema_metadata({"pcrl": draw(edits)})
        else:
            rows = draw(st.sampled_from([None, "abc", "-1", "0", str(table.num_rows + 1)]))
    return table, rows


@fuzz(80)
@given(data=st.data())
@example(data=None)
def test_a_parquet_file_holding_the_wrong_table_is_refused_in_one_line(trajectories, tmp_path, data):
    table = pq.read_table(trajectories[0])
    edited, rows = (table, str(table.num_rows)) if data is None else data.draw(wrong_table(table))
    path = tmp_path / "trajectories.parquet"
    write_parquet(path, edited, rows)
    check_trajectories(path, read_parquet)
    if data is None:  # the table itself, written again: read as it was
        assert np.array_equal(read_parquet(path).obs, read_parquet(trajectories[0]).obs)


def mcap_messages(path: Path) -> tuple[list[tuple[str, dict]], dict[str, str]]:
    """The (topic, message) pairs of a trajectory MCAP file, and its metadata record."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        messages = [(channel.topic, json.loads(message.data)) for _, channel, message in reader.iter_messages()]
        meta = next(dict(r.metadata) for r in reader.iter_metadata() if r.name == "pcrl")
    return messages, meta


def write_mcap(path: Path, messages: list[tuple[str, Any]], meta: dict[str, str] | None) -> None:
    """``messages`` as an MCAP file, a channel per topic, with the metadata record ``meta`` (None: none)."""
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        schema = writer.register_schema("step", "jsonschema", b'{"type": "object"}')
        channels: dict[str, int] = {}
        for i, (topic, message) in enumerate(messages):
            if topic not in channels:
                channels[topic] = writer.register_channel(topic, "json", schema)
            writer.add_message(channels[topic], log_time=i, data=json.dumps(message).encode(), publish_time=i)
        if meta is not None:
            writer.add_metadata("pcrl", meta)
        writer.finish()


@st.composite
def wrong_messages(draw: st.DrawFn, messages: list, meta: dict[str, str]) -> tuple[list, dict[str, str] | None]:
    """An MCAP's messages with some dropped, added on another topic, or with fields removed or
    replaced by any JSON; its metadata record edited or gone."""
    messages = copy.deepcopy(messages)
    for _ in range(draw(st.integers(1, 3))):
        edit = draw(st.sampled_from(["drop", "topic", "field", "message", "meta"]))
        i = draw(st.integers(0, len(messages) - 1))
        topic, message = messages[i]
        if edit == "drop":
            del messages[i]
        elif edit == "topic":
            messages.insert(i, (draw(st.sampled_from(["/other", "/action"])), message))
        elif edit == "field" and isinstance(message, dict) and message:
            key = draw(st.sampled_from(sorted(message)))
            if draw(st.booleans()):
                del message[key]
            else:
                message[key] = draw(JSON)
        elif edit == "message":
            messages[i] = (topic, draw(JSON))
        else:
            meta = draw(st.none() | edited_json(meta["json"].encode()).map(lambda m: {"json": m.decode()}))
            if meta is None:
                return messages, None
    return messages, meta


@fuzz(80)
@given(data=st.data())
def test_an_mcap_file_holding_the_wrong_messages_is_refused_in_one_line(trajectories, tmp_path, data):
    messages, meta = mcap_messages(trajectories[1])
    path = tmp_path / "trajectories.mcap"
    write_mcap(path, *data.draw(wrong_messages(messages, meta)))
    check_trajectories(path, read_mcap)


def test_missing_trajectory_files_are_named(tmp_path):
    for read in (read_parquet, read_mcap):
        assert outcome(read, tmp_path / "nowhere") is None
        assert outcome(read, tmp_path) is None


# The stage CLIs on damaged files: one line, exit 1, no traceback --------------------------------
def test_stages_name_a_damaged_input_in_one_line(tmp_path, trajectories):
    """Damage the fuzz found before the fixes, each given to a stage that reads it; the stages run
    one after another, forked from the warm interpreter (their time is mostly imports)."""
    params, out = tmp_path / "params.yaml", tmp_path / "out"
    params.write_text(yaml.safe_dump(shipped_params()))  # on U-Maze, whatever env the workspace is on
    clusters, walker, runs = tmp_path / "clusters.json", tmp_path / "walker", tmp_path / "ppo"
    clusters.write_bytes(b'{"cells": ' + b"[" * 100_000)  # deeper than the JSON parser recurses
    blob = torch.load(walker_base(walker), weights_only=True)
    blob["weights"][0] = torch.zeros(16, 5)  # a first layer that takes 5 features, not 28
    torch.save(blob, walker / WALKER_FILE)
    shutil.copytree(COMMITTED / "ppo", runs)
    curve = runs / "seed0" / "sparse_curve.tsv"
    curve.write_bytes(b"timesteps\tsuccess_rate\n\xff\xfe0\t1\n")  # not UTF-8
    antmaze = tmp_path / "antmaze.yaml"
    antmaze.write_text(yaml.safe_dump(yaml.safe_load(params.read_text()) | {"env": "antmaze"}))
    metrics = [a for name in ("cpc", "distance", "walker") for a in (f"--{name}-metrics", COMMITTED / f"{name}.json")]
    outputs = [f"--{flag}={out / flag}" for flag in ("headline", "summary", "table", "curves", "diagnostics")]
    commands = {  # stage: (the damaged file, its command line)
        "train_ppo": (clusters, ["--params", params, "--clusters", clusters, "--cpc", tmp_path / "unused.pt",
                                 "--models", out / "models", "--metrics", out / "metrics"]),
        "aggregate": (curve, ["--params", params, "--runs", runs, *metrics, *outputs]),
        "collect": (walker / WALKER_FILE, ["--params", antmaze, "--walker", walker, "--out", out / "data",
                                           "--metrics", out / "collect.json"]),
    }  # fmt: skip
    for stage, (damaged, args) in commands.items():
        result = run_stage([f"stages.{stage}", *args, "--no-progress"], timeout=600)
        assert_stage_error(result.returncode, result.stderr, stage, damaged)
    parquet, mcap = tmp_path / "trajectories.parquet", tmp_path / "trajectories.mcap"
    table = pq.read_table(trajectories[0])
    write_parquet(parquet, table.drop_columns(["reward"]), str(table.num_rows))
    messages, meta = mcap_messages(trajectories[1])
    write_mcap(mcap, [(topic, {k: v for k, v in m.items() if k != "t"}) for topic, m in messages], meta)
    for path in (parquet, mcap):
        result = run_stage(["pcrl.data.inspect", path], timeout=300)
        assert_stage_error(result.returncode, result.stderr, "inspect", path)
    assert not out.exists()


def assert_stage_error(code: int, stderr: str, stage: str, path: Path) -> None:
    """A stage's failure as the CLIs report it: exit 1 and one line ``<stage>: error: <path>: ...``."""
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert code == 1 and len(lines) == 1, stderr
    assert lines[0].startswith(f"{stage}: error: ") and str(path) in lines[0], lines[0]
