"""What every stage CLI shares: the ``--params`` flag and one-line errors."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from pcrl.config import ConfigError, Params, load_params
from pcrl.cpc import TrainingError
from pcrl.data import DataError
from pcrl.maze import MazeError

EXPECTED_ERRORS = (ConfigError, DataError, MazeError, TrainingError, ValueError, KeyError)


def parser(doc: str | None) -> argparse.ArgumentParser:
    """An argument parser with the stage's docstring as help and a ``--params`` flag."""
    p = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--params", default="params.yaml", help="parameters file (default: params.yaml)")
    p.add_argument("--no-progress", action="store_true", help="hide progress bars")
    return p


def run(stage: Callable[[argparse.Namespace, Params], None], args: argparse.Namespace) -> None:
    """Validates params, runs the stage; an expected failure prints one line and exits 1."""
    name = stage.__module__.rsplit(".", 1)[-1]
    try:
        stage(args, load_params(args.params))
    except EXPECTED_ERRORS as err:
        message = err.args[0] if isinstance(err, KeyError) and err.args else err
        print(f"{name}: error: {message}", file=sys.stderr)
        sys.exit(1)
