"""The reporting commands into a pipe whose reader has gone (``… | head``): exit 141, no traceback."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from conftest import ROOT

LONG = "from pcrl.reporting import console; console.run(lambda: print('row\\n' * 100_000) or 3)"


def into_a_closed_pipe(*args: str) -> subprocess.CompletedProcess:
    """Runs ``python args`` with its stdout a pipe whose read end is closed before it starts, so
    that its first write that reaches the pipe fails, whatever the timing."""
    read, write = os.pipe()
    os.close(read)
    try:
        return subprocess.run([sys.executable, *args], stdout=write, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    finally:
        os.close(write)


@pytest.mark.parametrize(
    "args",
    [["-c", LONG], ["-m", "pcrl.reporting.provenance", "umaze"], ["-m", "studies", "--dry-run"]],
    ids=["console.run", "provenance", "studies"],
)
def test_a_closed_pipe_ends_the_command_quietly_with_141(args):
    done = into_a_closed_pipe(*args)
    assert (done.returncode, done.stderr) == (141, "")


def test_the_commands_exit_code_is_kept_when_the_output_is_read():
    done = subprocess.run([sys.executable, "-c", LONG], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 3 and done.stdout.count("row\n") == 100_000 and done.stderr == ""
