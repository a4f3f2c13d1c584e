"""The pipeline's stages, one short CLI each (``python -m stages.<name>``), run by DVC from dvc.yaml.

pcrl is imported first, so that it pins the numeric kernels (:mod:`pcrl.kernels`) before a stage
loads numpy or torch. Before that, Ctrl-C and SIGTERM get a handler: while a stage is still
importing its libraries (a second or more), either ends it with one line and exit code 130, as
:func:`pcrl.cli.run` does once the stage runs.
"""

import os
import signal
import sys

SIGNAL_AT_START = "PCRL_TEST_SIGNAL_AT_START"
"""Tests only: a signal name (``SIGINT``, ``SIGTERM``) the stage sends itself right after its
handlers are set, so that it arrives while the stage's modules are still importing."""


def _stage_name() -> str:
    argv = getattr(sys, "orig_argv", sys.argv)
    module = argv[argv.index("-m") + 1] if "-m" in argv[:-1] else argv[0]
    return module.rpartition(".")[2].removesuffix(".py")


def _interrupted_while_starting(signum: int, frame: object) -> None:
    print(f"{_stage_name()}: interrupted while starting (nothing was written: run it again)", file=sys.stderr)
    os._exit(130)


for _signal in (signal.SIGINT, signal.SIGTERM):
    signal.signal(_signal, _interrupted_while_starting)
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # past the file-size limit a write fails (an OSError), not the process
if os.environ.get(SIGNAL_AT_START):
    os.kill(os.getpid(), getattr(signal, os.environ[SIGNAL_AT_START]))

import pcrl  # noqa: E402, F401
