"""The pipeline stages a study runs, each as ``python -m stages.<name>`` with a params file of its own."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


class Stages:
    """The stages a study may run, by name. It runs only those it lists, so that the study's record
    (:func:`pcrl.reporting.study_provenance.record_study`) names every stage its results depend on."""

    def __init__(self, *names: str) -> None:
        self.names = names

    def run(self, name: str, params: Path, *args: str, what: str | None = None) -> None:
        """Runs stage ``name`` with ``params``; a failure exits with one line naming ``what``
        (default: the params file), the stage and its last error line."""
        if name not in self.names:
            raise ValueError(f"stage {name} is not among this study's stages ({', '.join(self.names)})")
        cmd = [sys.executable, "-m", f"stages.{name}", "--params", str(params), "--no-progress", *args]
        done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        if done.returncode != 0:
            raise SystemExit(f"{what or params}: {name} failed: {(done.stderr.strip().splitlines() or ['?'])[-1]}")
