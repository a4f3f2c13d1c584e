"""The stages' worker pools (:mod:`pcrl.workers`): a dead worker is an error, not a hang; leaving
early stops the workers; a worker stopped by a signal says nothing in the stage's name."""

import os
import subprocess
import sys
import textwrap
import time

import pytest
from conftest import ROOT

from pcrl.errors import PipelineError
from pcrl.workers import worker_pool


def _die(_: int) -> None:
    os._exit(3)  # as the OOM killer would end it: no exception, no result


def _sleep(seconds: float) -> int:
    time.sleep(seconds)
    return os.getpid()


@pytest.mark.timeout(120)
def test_a_worker_that_dies_is_one_error_not_a_hang():
    with pytest.raises(PipelineError, match="a worker process died"), worker_pool(2) as pool:
        list(pool.map(_die, range(4)))


@pytest.mark.timeout(120)
def test_leaving_the_block_early_kills_the_workers_at_once():
    def results():
        with worker_pool(2) as pool:
            yield from pool.map(_sleep, [0.0, 0.0, 300.0, 300.0])

    walks = results()
    first = next(walks)
    started = time.monotonic()
    walks.close()  # the stage stops consuming (an error downstream): the 300 s tasks must not run on
    assert time.monotonic() - started < 30
    with pytest.raises(ProcessLookupError):
        os.kill(first, 0)


@pytest.mark.timeout(120)
def test_a_worker_ended_by_sigterm_prints_nothing_in_the_stages_name(tmp_path):
    """A stage's module installs the stages' starting handler (it prints the stage's line), and a
    spawned worker imports that module again: the worker must take SIGTERM's default back."""
    script = tmp_path / "stage.py"
    script.write_text(textwrap.dedent("""
        import os, signal, sys
        import stages  # noqa: F401  (installs the stages' handlers, in the workers too)
        from pcrl.errors import PipelineError
        from pcrl.workers import worker_pool

        def terminate(_):
            os.kill(os.getpid(), signal.SIGTERM)

        if __name__ == "__main__":
            try:
                with worker_pool(1) as pool:
                    list(pool.map(terminate, [0]))
            except PipelineError as err:
                sys.exit(f"stage: error: {err}")
    """))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, str(script)], cwd=ROOT, env=env, capture_output=True, text=True, timeout=100)
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert done.returncode == 1 and len(lines) == 1 and "a worker process died" in lines[0], done.stderr
