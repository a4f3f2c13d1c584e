"""What every stage CLI shares: the ``--params`` flag and one-line errors."""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pcrl.errors import PipelineError, first_line
from pcrl.params_trace import traced


def parser(doc: str | None) -> argparse.ArgumentParser:
    """An argument parser with the stage's docstring as help and a ``--params`` flag."""
    p = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--params", default="params.yaml", help="parameters file (default: params.yaml)")
    p.add_argument("--no-progress", action="store_true", help="hide progress bars")
    return p


def run(stage: Callable[[argparse.Namespace, Any], None], args: argparse.Namespace, load: Callable[[str], Any]) -> None:
    """Reads params with ``load`` (``pcrl.params.load_params``, or a stage's own narrower reader),
    runs the stage; an expected failure or a failed write prints one line and exits 1, an interrupt
    (Ctrl-C, SIGTERM) one line and exits 130."""
    name = Path(sys.argv[0]).stem  # under `python -m stages.collect`, argv[0] is that module's file
    params = None
    signal.signal(signal.SIGINT, signal.default_int_handler)  # the starting handler's work is done
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        params = load(args.params)
        stage(args, traced(params, name))  # traced: only under the deps test
    except PipelineError as err:
        print(f"{name}: error: {qualified(str(err), params)}", file=sys.stderr)
        sys.exit(1)
    except KeyboardInterrupt:
        print(f"{name}: interrupted (outputs are written whole or not at all: run it again to go on)", file=sys.stderr)
        sys.exit(130)
    except OSError as err:  # a failed write: a read-only folder, a full disk, the file-size limit
        print(f"{name}: error: {err.filename or 'an output'}: {err.strerror or first_line(err)}", file=sys.stderr)
        sys.exit(1)


def qualified(message: str, params: Any) -> str:
    """A message that starts with a key of the env's block (``cpc.held_out: ...``), written by
    code that knows the block, not the env, with the key's whole path (``envs.umaze.cpc.held_out``)."""
    key = message.partition(":")[0]
    if params is not None and key.partition(".")[0] in type(params.active).model_fields and " " not in key:
        return f"envs.{params.env}.{message}"
    return message


def _interrupt(signum: int, _frame: object) -> None:
    raise KeyboardInterrupt
