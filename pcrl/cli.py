"""What every stage CLI shares: the ``--params`` flag and one-line errors."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from pcrl.errors import PipelineError
from pcrl.params import Params, load_params
from pcrl.params_trace import traced


def parser(doc: str | None) -> argparse.ArgumentParser:
    """An argument parser with the stage's docstring as help and a ``--params`` flag."""
    p = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--params", default="params.yaml", help="parameters file (default: params.yaml)")
    p.add_argument("--no-progress", action="store_true", help="hide progress bars")
    return p


def run(stage: Callable[[argparse.Namespace, Params], None], args: argparse.Namespace) -> None:
    """Validates params, runs the stage; an expected failure prints one line and exits 1."""
    name = Path(sys.argv[0]).stem  # under `python -m stages.collect`, argv[0] is that module's file
    try:
        stage(args, traced(load_params(args.params), name))  # traced: only under the deps test
    except PipelineError as err:
        print(f"{name}: error: {err}", file=sys.stderr)
        sys.exit(1)
