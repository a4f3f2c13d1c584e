"""The named sections of the report and the marked regions of markdown files that hold them.

Every table is a section (:data:`SECTIONS`). In a markdown file a section sits between the markers
``<!-- report:NAME -->`` and ``<!-- /report:NAME -->``, each on a line of its own: :func:`write`
puts there what the report prints, :func:`check` names each one whose text differs.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path

from pcrl.errors import DataError, first_line
from pcrl.reporting.tables.antmaze import antmaze_measures, antmaze_profile, antmaze_runs
from pcrl.reporting.tables.attribution import attribution_summary, attribution_table
from pcrl.reporting.tables.control import control_runs, control_table, episode_end_table, raw_reward_table
from pcrl.reporting.tables.encoders import cpc_table, features_inputs, features_runs, texture_table
from pcrl.reporting.tables.gridworld import (
    cluster_entry_table,
    gridworld_runs,
    gridworld_schemes,
    matched_budget_table,
    results_table,
)
from pcrl.reporting.tables.latent import (
    latent_antmaze,
    latent_mazes,
    latent_mazes_reading,
    latent_variants,
    latent_variants_reading,
)
from pcrl.reporting.tables.online import online_table
from pcrl.reporting.tables.provenance import provenance_line, studies_table
from pcrl.reporting.tables.shaping import shaping_table
from pcrl.reporting.verdicts import verdict_table

SECTIONS: dict[str, Callable[[Path], str]] = {
    "verdicts": verdict_table,
    "gridworld": results_table,
    "matched_budget": matched_budget_table,
    "gridworld_runs": gridworld_runs,
    "gridworld_schemes": gridworld_schemes,
    "cluster_entry": cluster_entry_table,
    "shaping": shaping_table,
    "attribution": attribution_table,
    "attribution_summary": attribution_summary,
    "control": control_table,
    "control_runs": control_runs,
    "halfcheetah_end": episode_end_table,
    "halfcheetah_raw": raw_reward_table,
    "antmaze": antmaze_runs,
    "antmaze_measures": antmaze_measures,
    "antmaze_profile": antmaze_profile,
    "features": features_runs,
    "features_inputs": features_inputs,
    "textures": texture_table,
    "online": online_table,
    "latent": latent_mazes,
    "latent_reading": latent_mazes_reading,
    "latent_variants": latent_variants,
    "latent_variants_reading": latent_variants_reading,
    "latent_antmaze": latent_antmaze,
    "cpc": cpc_table,
    "provenance": provenance_line,
    "studies": studies_table,
}
"""Every table the report prints, by the name its markers use."""

BLOCK = re.compile(r"^<!-- report:(?P<name>[\w-]+) -->\n(?P<body>.*?)^<!-- /report:(?P=name) -->$", re.S | re.M)
"""A section in a markdown file: each marker on a line of its own."""
OPENING = re.compile(r"^<!-- report:(?P<name>[\w-]+) -->$", re.M)
"""A section's opening marker, closed or not."""
DOC_FILES = ("README.md", "docs/*.md")
"""The files ``--write`` and ``--check`` read when given none (globs, from the working directory)."""


def section(name: str, folder: Path) -> str:
    """Section ``name`` from the metrics in ``folder``; a note instead when a file it reads is missing.

    Raises:
        DataError: a file it reads is damaged: no JSON (names it), or JSON of another shape.
    """
    try:
        return SECTIONS[name](folder)
    except (KeyError, TypeError, IndexError, AttributeError) as err:  # JSON, but not what the table reads
        raise DataError(f"section {name}: a metrics file under {folder} it reads is damaged "
                        f"({type(err).__name__}: {first_line(err)})") from None  # fmt: skip
    except FileNotFoundError as err:
        missing = Path(err.filename)
        if missing.is_relative_to(folder):  # named as the docs see it, wherever the metrics lie
            missing = Path(folder.name) / missing.relative_to(folder)
        return f"_Not run: `{missing}` is missing._"


def render(folder: Path, names: Iterable[str] | None = None) -> dict[str, str]:
    """The sections ``names`` (every one by default) as the report prints them."""
    return {name: section(name, folder) for name in (SECTIONS if names is None else names)}


def block(name: str, body: str) -> str:
    """Section ``name`` between its markers, as a markdown file holds it."""
    return f"<!-- report:{name} -->\n{body}\n<!-- /report:{name} -->"


def fill(text: str, sections: Mapping[str, str]) -> str:
    """``text`` with every section between markers replaced by ``sections[name]`` (unknown ones kept)."""
    return BLOCK.sub(lambda m: block(m["name"], sections[m["name"]]) if m["name"] in sections else m[0], text)


def problems(path: Path, text: str, sections: Mapping[str, str]) -> list[str]:
    """One line per section of ``text`` (the contents of ``path``) that is not what the report
    prints: stale, not a section of the report, or without its closing marker."""
    lines, closed = [], set()
    for m in BLOCK.finditer(text):
        closed.add(m.start())
        if m["name"] not in sections:
            lines.append(f"{path}: section {m['name']}: not a report section (known: {', '.join(SECTIONS)})")
        elif m["body"] != sections[m["name"]] + "\n":
            lines.append(f"{path}: section {m['name']} is stale (python -m pcrl.reporting.report --write fills it)")
    lines += [
        f"{path}: section {m['name']}: no closing marker <!-- /report:{m['name']} -->"
        for m in OPENING.finditer(text)
        if m.start() not in closed
    ]
    return lines


def _wanted(texts: Iterable[str]) -> list[str]:
    """The report's sections that ``texts`` hold between markers."""
    return sorted({m["name"] for text in texts for m in BLOCK.finditer(text) if m["name"] in SECTIONS})


def check(paths: Sequence[Path], folder: Path) -> list[str]:
    """One line per stale, unknown or unclosed section in ``paths`` (empty when all are current).

    Args:
        paths: markdown files with sections between markers.
        folder: the metrics folder the report reads.

    Returns:
        The lines of :func:`problems`, file by file.
    """
    texts = {path: path.read_text() for path in paths}
    sections = render(folder, _wanted(texts.values()))
    return [line for path, text in texts.items() for line in problems(path, text, sections)]


def write(paths: Sequence[Path], folder: Path) -> list[Path]:
    """Fills every section between markers in ``paths``; returns the files that changed."""
    texts = {path: path.read_text() for path in paths}
    sections = render(folder, _wanted(texts.values()))
    changed = [path for path, text in texts.items() if fill(text, sections) != text]
    for path in changed:
        path.write_text(fill(texts[path], sections))
    return changed


def doc_files(names: Sequence[str], root: Path = Path()) -> list[Path]:
    """``names`` as paths, or README.md and docs/*.md under ``root`` when there are none."""
    if names:
        return [Path(name) for name in names]
    return [path for pattern in DOC_FILES for path in sorted(root.glob(pattern))]
