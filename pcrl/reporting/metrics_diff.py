"""The markdown of a metrics comparison that always fits a pull-request comment.

    python -m pcrl.reporting.metrics_diff --base main [--title "..."] [--note "..."] [--out comment.md]

Runs ``dvc metrics diff --all --json <base>`` (the working tree against ``base``) and builds a
summary: one table of the metrics that changed, env by env, then the unchanged ones folded under a
``<details>`` tag. GitHub rejects a comment over 65,536 characters, so the text is cut to
``limit``: unchanged rows go first, then changed rows from the end, and a last line says how many
were left out and how to see them all. ``make report`` prints the same text.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pcrl.atomic import write_text
from pcrl.reporting import console

GITHUB_COMMENT_LIMIT = 65_536
"""Characters a GitHub issue or pull-request comment can hold."""

HEADER = "| env | metric | base | this | Δ |\n|---|---|---|---|---|\n"


@dataclass(frozen=True)
class Row:
    env: str
    metric: str
    old: Any
    new: Any

    @property
    def changed(self) -> bool:
        return self.old != self.new

    def markdown(self) -> str:
        delta = self.new - self.old if _is_number(self.old) and _is_number(self.new) else None
        cells = [self.env, f"`{self.metric}`", _fmt(self.old), _fmt(self.new), _fmt(delta, signed=True)]
        return "| " + " | ".join(cells) + " |\n"


def rows_of(diff: dict[str, dict[str, dict[str, Any]]]) -> list[Row]:
    """The rows of ``dvc metrics diff --json``: ``{file: {metric: {"old", "new", ...}}}``. The env
    is the file's folder under ``metrics/`` (the file's path for any other metrics file)."""
    rows = []
    for path, metrics in diff.items():
        env = _env_of(path)
        for metric, values in metrics.items():
            rows.append(Row(env, metric, values.get("old"), values.get("new")))
    return rows


def comment_markdown(rows: list[Row], title: str, note: str = "", limit: int = GITHUB_COMMENT_LIMIT) -> str:
    """The comment: ``title``, the changed rows, the unchanged ones folded (each sorted by env
    and metric), ``note``; at most ``limit`` characters whatever the number of rows."""
    rows = sorted(rows, key=lambda r: (r.env, r.metric))
    changed = [r for r in rows if r.changed]
    unchanged = [r for r in rows if not r.changed]
    head = f"## {title}\n\n"
    tail = f"\n{note}\n" if note else ""

    def build(n_changed: int, n_unchanged: int) -> str:
        parts = [head]
        if changed:
            parts += [f"**{len(changed)} changed**\n\n", HEADER, *(r.markdown() for r in changed[:n_changed])]
        else:
            parts.append("No metric changed.\n")
        if n_unchanged:
            parts += [
                f"\n<details><summary>{len(unchanged)} unchanged</summary>\n\n",
                HEADER,
                *(r.markdown() for r in unchanged[:n_unchanged]),
                "\n</details>\n",
            ]
        left_out = len(changed) - n_changed + len(unchanged) - n_unchanged
        if left_out:
            parts.append(f"\n_{left_out} more rows left out to fit a comment; `make report` prints them all._\n")
        return "".join(parts) + tail

    n_changed, n_unchanged = len(changed), len(unchanged)
    text = build(n_changed, n_unchanged)
    while len(text) > limit and n_unchanged:  # unchanged rows are the first to go
        n_unchanged = _shrink(n_unchanged, len(text), limit)
        text = build(n_changed, n_unchanged)
    while len(text) > limit and n_changed:
        n_changed = _shrink(n_changed, len(text), limit)
        text = build(n_changed, n_unchanged)
    return text[:limit]  # a title or note longer than the limit on its own


def _shrink(n: int, length: int, limit: int) -> int:
    """Fewer rows, in proportion to the excess (at least one fewer)."""
    return max(0, min(n - 1, int(n * limit / length)))


def _env_of(path: str) -> str:
    parts = Path(path).parts
    return parts[1] if len(parts) >= 3 and parts[0] == "metrics" else path


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _fmt(value: Any, signed: bool = False) -> str:
    if value is None:
        return "—"
    if _is_number(value):
        if signed and value == 0:
            return "0"
        return f"{value:+.4g}" if signed else f"{value:.4g}"
    return str(value).replace("|", "\\|").replace("\n", " ")


def dvc_metrics_diff(base: str) -> dict[str, dict[str, dict[str, Any]]]:
    """``dvc metrics diff --all --json base``: every metric of the working tree against ``base``."""
    result = subprocess.run(["dvc", "metrics", "diff", "--all", "--json", base], capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(result.stderr.strip().splitlines()[-1] if result.stderr.strip() else "dvc failed")
    return json.loads(result.stdout or "{}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--base", default="main", help="git revision to compare the working tree with")
    p.add_argument("--title", default=None, help="heading of the comment")
    p.add_argument("--note", default="", help="a closing line (e.g. the budgets of the run)")
    p.add_argument("--limit", type=int, default=GITHUB_COMMENT_LIMIT, help="maximum characters")
    p.add_argument("--out", default=None, help="write here instead of standard output")
    args = p.parse_args()
    try:
        diff = dvc_metrics_diff(args.base)
    except (RuntimeError, ValueError, OSError) as err:
        print(f"metrics_diff: error: dvc metrics diff {args.base}: {err}", file=sys.stderr)
        sys.exit(1)
    text = comment_markdown(rows_of(diff), args.title or f"Metrics against `{args.base}`", args.note, args.limit)
    if args.out:
        write_text(args.out, text)
    else:
        sys.stdout.write(text)


if __name__ == "__main__":
    console.run(main)
