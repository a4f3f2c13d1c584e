"""README.md and docs/: a short README, generated tables that match the committed metrics, a check
that catches a number edited by hand, links and paths that resolve, and no release history in them
(CHANGELOG.md holds it)."""

from __future__ import annotations

import functools
import io
import re
import shutil
import subprocess
import tarfile
import tempfile
from pathlib import Path

import pytest

from pcrl.reporting import report, sections
from pcrl.reporting.tables.online import WALL

ROOT = Path(__file__).resolve().parents[1]
METRICS = ROOT / "metrics"
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
"""The files whose tables the report generates and checks."""
LINKED = [*DOCS, ROOT / "CHANGELOG.md"]
README_LIMIT = 15_000
"""Bytes: a README a newcomer reads in a minute; the details live in docs/."""

CODE = re.compile(r"```.*?```", re.S)
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
HEADING = re.compile(r"^#{1,6}\s+(.+?)\s*$", re.M)
PROJECT_PATH = re.compile(r"`((?:pcrl|stages|studies|bench|tests)/[\w./-]*)`")



FIX = " (python -m pcrl.reporting.report --write fills it)"
"""What a stale section's line says to do."""

def test_readme_is_short():
    assert (ROOT / "README.md").stat().st_size < README_LIMIT


def test_every_section_of_the_report_sits_in_a_file():
    placed = {m["name"] for path in DOCS for m in sections.BLOCK.finditer(path.read_text())}
    assert placed == set(sections.SECTIONS)


@functools.cache
def docs_metrics() -> Path:
    """The metrics the docs are generated from: the workspace's, or, where a re-run here left other
    bytes than the committed ones (another CPU type), HEAD's committed metrics."""
    if not sections.check(DOCS, METRICS):
        return METRICS
    archive = subprocess.run(["git", "archive", "HEAD", "metrics"], cwd=ROOT, capture_output=True, check=False)
    if archive.returncode != 0:  # not a checkout: the workspace's are all there is
        return METRICS
    folder = Path(tempfile.mkdtemp(prefix="pcrl-committed-"))
    with tarfile.open(fileobj=io.BytesIO(archive.stdout)) as tar:
        tar.extractall(folder, filter="data")
    _beside(folder)  # the provenance line checks the records against this code and params
    return folder / "metrics"


def _beside(folder: Path) -> None:
    """The code, ``dvc.yaml`` and ``params.yaml`` that the provenance line checks the records against,
    and the bench's wall times the online table reads beside the metrics."""
    for package in ("pcrl", "stages", "studies"):
        shutil.copytree(ROOT / package, folder / package, ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("dvc.yaml", "params.yaml"):
        shutil.copy(ROOT / name, folder / name)
    if (ROOT / WALL).is_file():  # none until the bench kept a measurement
        (folder / WALL).parent.mkdir(exist_ok=True)
        shutil.copy(ROOT / WALL, folder / WALL)


def test_generated_sections_are_what_the_report_prints():
    """From the workspace's metrics, or from the committed ones: after a ``make repro`` that
    reproduced other bytes, the docs still say what the committed results are."""
    assert sections.check(DOCS, docs_metrics()) == []


def _copy(tmp_path: Path) -> list[Path]:
    """README.md, docs/ and what the report reads under ``tmp_path``: the metrics, and for the
    provenance line the code, ``dvc.yaml`` and ``params.yaml`` it checks the records against."""
    shutil.copytree(docs_metrics(), tmp_path / "metrics")
    _beside(tmp_path)
    (tmp_path / "docs").mkdir()
    for path in DOCS:
        shutil.copy(path, tmp_path / path.relative_to(ROOT))
    return [tmp_path / path.relative_to(ROOT) for path in DOCS]


def _edit_a_number(path: Path, name: str) -> None:
    """Changes one digit of the first two-decimal number in the rows of section ``name`` of ``path``."""
    text = path.read_text()
    section = next(m for m in sections.BLOCK.finditer(text) if m["name"] == name)
    header = section["body"].index("\n", section["body"].index("\n") + 1)  # the header and the rule
    number = re.compile(r"\d\.\d\d").search(section["body"], header)
    assert number is not None, f"{name} has no two-decimal number to edit"
    at = section.start("body") + number.end() - 1
    path.write_text(text[:at] + str((int(text[at]) + 1) % 10) + text[at + 1 :])


EDITED = [("README.md", "verdicts"), ("docs/results.md", "control"), ("docs/latent-geometry.md", "latent")]
"""A section per file of different kinds of table, each given a number edited by hand."""


def test_check_names_each_file_and_section_edited_by_hand_and_write_puts_them_back(tmp_path, capsys):
    """``--check`` on the copy: silent and exit 0 while current; after one number of each of
    :data:`EDITED` is edited, exit 1 with one line per file and section; ``--write`` restores them."""
    files = _copy(tmp_path)
    current = {file: (tmp_path / file).read_text() for file, _ in EDITED}
    args = ["--metrics", str(tmp_path / "metrics"), "--check", *map(str, files)]
    report.main(args)  # current: exit 0, silent
    assert capsys.readouterr().out == ""
    for file, name in EDITED:
        _edit_a_number(tmp_path / file, name)
    with pytest.raises(SystemExit) as exit_:
        report.main(args)
    assert exit_.value.code == 1
    lines = capsys.readouterr().out.splitlines()
    assert sorted(lines) == sorted(f"{tmp_path / file}: section {name} is stale{FIX}" for file, name in EDITED)
    assert sorted(sections.write(files, tmp_path / "metrics")) == sorted(tmp_path / file for file, _ in EDITED)
    assert {file: (tmp_path / file).read_text() for file, _ in EDITED} == current


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("<!-- report:nope -->\n| a |\n<!-- /report:nope -->\n", "x.md: section nope: not a report section"),
        ("<!-- report:verdicts -->\n| a |\n", "x.md: section verdicts: no closing marker"),
    ],
)
def test_check_reports_unknown_and_unclosed_sections(text, problem):
    lines = sections.problems(Path("x.md"), text, {"verdicts": "| a |"})
    assert len(lines) == 1 and lines[0].startswith(problem)


def test_a_marker_mentioned_in_prose_is_not_a_section():
    text = "Sections sit between `<!-- report:NAME -->` markers.\n"
    assert sections.problems(Path("x.md"), text, {}) == []


def _slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces as hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.lower()).replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    return {_slug(m[1]) for m in HEADING.finditer(CODE.sub("", path.read_text()))}


@pytest.mark.parametrize("path", LINKED, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_point_to_existing_files_and_headings(path):
    broken = []
    for link in LINK.findall(CODE.sub("", path.read_text())):
        if re.match(r"[a-z]+:", link):  # https:, mailto:
            continue
        target, _, anchor = link.partition("#")
        file = (path.parent / target).resolve() if target else path
        if not file.exists():
            broken.append(f"{link}: no such file")
        elif anchor and file.suffix == ".md" and anchor not in _anchors(file):
            broken.append(f"{link}: no such heading")
    assert broken == []


@pytest.mark.parametrize("path", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_project_paths_in_backticks_exist(path):
    """Module paths named in the docs are the current ones (the code moves; the docs must follow)."""
    missing = [p for p in PROJECT_PATH.findall(path.read_text()) if not (ROOT / p).exists()]
    assert missing == []


@pytest.mark.parametrize("path", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_release_history_outside_the_changelog(path):
    assert not re.search(r"\b(this|previous) release\b", path.read_text(), re.I)
