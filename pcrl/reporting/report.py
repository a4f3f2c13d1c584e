"""The results tables of the README and docs/, from the committed metrics of every env.

    python -m pcrl.reporting.report [--metrics metrics] [--section NAME ...]   # print them
    python -m pcrl.reporting.report --write [FILE ...]    # fill the tables into the files
    python -m pcrl.reporting.report --check [FILE ...]    # exit 1 if a table there is stale

Every table is a named section (``pcrl.reporting.sections.SECTIONS``). In a markdown file a section
sits between the markers ``<!-- report:NAME -->`` and ``<!-- /report:NAME -->``. ``--write`` puts
there what the report prints; ``--check`` prints one line per section whose text differs, naming
the file and the section, and exits 1. ``FILE`` defaults to README.md and docs/*.md. Without either
the report prints every section (``make paper`` keeps that as ``metrics/report.md``).

The tables are built in ``pcrl.reporting.tables`` (one module per family of results); every score
is a mean over seeds with its 95 % bootstrap interval (``pcrl.analysis.statistics``). The
``verdicts`` section sets each claim of the paper (``pcrl.reporting.verdicts.CLAIMS``) against the
metrics by the rules of ``pcrl.reporting.checks``: ``reproduced`` when every check holds,
``partly`` when some do, ``not reproduced`` when none does.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from pcrl.errors import PipelineError
from pcrl.reporting import console
from pcrl.reporting.sections import SECTIONS, block, check, doc_files, render, write


def _parser() -> argparse.ArgumentParser:
    """The command line's options (module docstring)."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--metrics", default="metrics", help="folder with one subfolder per env")
    p.add_argument("--section", action="append", choices=list(SECTIONS), help="print only this section (repeatable)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--write", nargs="*", metavar="FILE", help="fill the sections between markers in FILE")
    mode.add_argument("--check", nargs="*", metavar="FILE", help="exit 1 if a section in FILE is stale")
    return p


def _write_and_check(names: Sequence[str], folder: Path, *, write_first: bool) -> None:
    """``--check`` of the files ``names`` (:func:`doc_files`), after filling them when ``write_first``
    (``--write``); exits 1 when a section there is still stale, unknown or unclosed."""
    paths = doc_files(names)
    if write_first:
        for path in write(paths, folder):
            print(f"wrote {path}")
    lines = check(paths, folder)
    if lines:
        print("\n".join(lines))
        raise SystemExit(1)


def main(argv: Sequence[str] | None = None) -> None:
    """The command line (module docstring); exits 1 when ``--write`` or ``--check`` leaves a problem."""
    args = _parser().parse_args(argv)
    try:
        _run(args)
    except PipelineError as err:
        print(f"report: error: {err}", file=sys.stderr)
        raise SystemExit(1) from None


def _run(args: argparse.Namespace) -> None:
    folder = Path(args.metrics)
    if args.write is not None:
        _write_and_check(args.write, folder, write_first=True)
    elif args.check is not None:
        _write_and_check(args.check, folder, write_first=False)
    elif args.section:
        print(*render(folder, args.section).values(), sep="\n\n")
    else:
        print(*(f"## {name}\n\n{block(name, body)}\n" for name, body in render(folder).items()), sep="\n")


if __name__ == "__main__":
    console.run(main)
