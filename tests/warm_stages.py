"""Stage CLIs run as ``python -m stages.<name>`` runs them, each in a fork of one interpreter per
test worker that has already imported what every stage imports (torch, scikit-learn,
stable-baselines3, pcrl's registries): a run skips the five or so seconds a fresh interpreter
spends on imports, which most stage tests spend more on than on the stage's work.

The fork has the stage's own process (its exit code, its stdout and stderr, the processes it
spawns, ``atexit``) and nothing of the test's, since the interpreter it forks from runs nothing
but imports. It runs only what a fresh interpreter would run the same way: a run in this checkout
with the environment the worker started with. Anything else — another working directory (a copy
whose ``pcrl`` differs), an environment of its own or changed since (the kernels' variables are
read when the libraries load), a resource limit, a signal a test sends — goes through
:func:`subprocess.run` as before. The DVC pipeline tests run every stage through DVC, in fresh
interpreters; ``test_warm_stages.py`` checks that both ways give the same bytes and lines.
"""

from __future__ import annotations

import atexit
import json
import os
import select
import signal
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SERVER = r"""
import json, os, runpy, sys, tempfile, traceback
import pcrl  # first: it pins the numeric kernels, as every stage does
import numpy, scipy.stats, sklearn.cluster, sklearn.manifold, sklearn.neighbors, pyarrow.parquet, torch
import gymnasium, stable_baselines3
import pcrl.cli, pcrl.params, pcrl.envs, pcrl.rl.rewards, pcrl.rl.ppo, pcrl.representation.cpc
import pcrl.data.trajectories, pcrl.data.exploration


def child(argv, out, err):
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    os.dup2(out.fileno(), 1)
    os.dup2(err.fileno(), 2)
    code = 0
    try:
        sys.argv = list(argv)  # runpy puts the module's file first, as `python -m` does
        runpy.run_module(argv[0], run_name="__main__", alter_sys=True)
    except SystemExit as exit:
        code = exit.code if isinstance(exit.code, int) else 0 if exit.code is None else 1
        if not isinstance(exit.code, (int, type(None))):
            print(exit.code, file=sys.stderr)
    except BaseException:
        traceback.print_exc()
        code = 1
    try:
        import atexit
        atexit._run_exitfuncs()
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)


for line in sys.stdin:
    argv = json.loads(line)
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        sys.stdout.flush()
        pid = os.fork()
        if pid == 0:
            child(argv, out, err)
        print(json.dumps({"pid": pid}), flush=True)
        _, status = os.waitpid(pid, 0)
        out.seek(0)
        err.seek(0)
        said = {"code": os.waitstatus_to_exitcode(status), "stdout": out.read().decode(errors="replace"),
                "stderr": err.read().decode(errors="replace")}
    print(json.dumps(said), flush=True)
"""
"""The warm interpreter: imports, then per line of stdin (a stage's argv as JSON) forks a child
that runs it, and answers with the child's pid, then its exit code and output."""


PER_TEST = ("PYTEST_CURRENT_TEST",)
"""Variables pytest sets per test: no stage reads them."""


def _environ() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k not in PER_TEST}


STARTED_WITH = _environ()
"""The worker's environment when it imported this module: the one the warm interpreter gets."""


class _Server:
    def __init__(self) -> None:
        self.proc = subprocess.Popen([sys.executable, "-c", SERVER], cwd=ROOT, env=STARTED_WITH, stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True, bufsize=1)  # fmt: skip

    def run(self, argv: list[str], timeout: float) -> subprocess.CompletedProcess:
        self.proc.stdin.write(json.dumps(argv) + "\n")
        self.proc.stdin.flush()
        pid = json.loads(self._line(timeout=120))["pid"]
        try:
            said = json.loads(self._line(timeout))
        except subprocess.TimeoutExpired:
            os.kill(pid, signal.SIGKILL)
            self._line(timeout=30)
            raise subprocess.TimeoutExpired([sys.executable, "-m", *argv], timeout) from None
        return subprocess.CompletedProcess([sys.executable, "-m", *argv], said["code"], said["stdout"], said["stderr"])

    def _line(self, timeout: float) -> str:
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        if not ready:
            raise subprocess.TimeoutExpired("warm stage server", timeout)
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"the warm stage server ended (exit {self.proc.wait()})")
        return line

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


_server: _Server | None = None


def run_stage(args: list[str], cwd: Path = ROOT, timeout: float = 300, **kwargs) -> subprocess.CompletedProcess:
    """``subprocess.run([python, "-m", *args], cwd=cwd, capture_output=True, text=True,
    timeout=timeout, **kwargs)``, forked from the warm interpreter when that runs it the same way
    (see the module's doc), else as a subprocess."""
    global _server
    argv = [str(a) for a in args]
    if kwargs or Path(cwd).resolve() != ROOT or _environ() != STARTED_WITH:
        return subprocess.run([sys.executable, "-m", *argv], cwd=cwd, capture_output=True, text=True,
                              timeout=timeout, **kwargs)  # fmt: skip
    if _server is None:
        _server = _Server()
        atexit.register(_server.close)
    return _server.run(argv, timeout)
