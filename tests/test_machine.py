"""pcrl.reporting.machine: the kernels in effect, and this machine's fingerprint against the committed one."""

import json
import os

import pytest

from pcrl import kernels
from pcrl.errors import PipelineError
from pcrl.reporting import machine

PINNED_EFFECT = {"native": False, "torch": "AVX2", "numpy": ["X86_V3"], "blas": ["openblas Haswell"],
                 "environment": dict(kernels.PINNED)}  # fmt: skip


@pytest.mark.skipif(not {"avx2", "fma"} <= machine.cpu_flags(), reason="this CPU cannot take the pinned AVX2 path")
def test_this_machine_computes_the_committed_fingerprint():
    """The bytes of each numeric path on this CPU are those of the CPU that recorded
    metrics/fingerprint.json: what makes a re-run here reproduce the committed results."""
    recorded = machine.read_record()
    assert recorded is not None, "no metrics/fingerprint.json: python -m pcrl.reporting.machine --write"
    blocks = recorded["blocks"]
    same, lines = machine.compare(recorded, machine.inputs_digest(blocks), machine.fingerprint(blocks))
    assert same, f"{machine.cpu()}: {lines[0]}"


def test_the_process_takes_the_pinned_path():
    problems = machine.path_problems(machine.in_effect(), {"avx2", "fma"})
    kept = [f"{var} is {os.environ[var]!r}" for var in kernels.MACHINE_SET if os.environ[var] != kernels.PINNED[var]]
    assert [p for p in problems if not p.startswith(tuple(kept))] == []  # but the machine's own OpenBLAS choice


@pytest.mark.parametrize(
    ("change", "fragment"),
    [
        ({"torch": "AVX512"}, "torch dispatches to AVX512"),
        ({"numpy": ["X86_V3", "X86_V4"]}, "numpy dispatches to X86_V4"),
        ({"native": True}, "PCRL_NATIVE_KERNELS=1"),
        ({"environment": {**kernels.PINNED, "MKL_CBWR": None}}, "MKL_CBWR is None"),
    ],
)
def test_path_problems_name_each_departure_from_the_pinned_path(change, fragment):
    (problem,) = machine.path_problems({**PINNED_EFFECT, **change}, {"avx2", "fma"})
    assert fragment in problem
    assert machine.path_problems(PINNED_EFFECT, {"sse4_2"}) == ["this CPU has no AVX2 and FMA: it cannot take the "
                                                                 "pinned path"]  # fmt: skip


def test_compare_tells_other_code_from_other_bytes():
    record = {"cpu": "X", "inputs": "abc", "digests": {"cpc": "1", "ppo": "2"}}
    assert machine.compare(record, "abc", {"cpc": "1", "ppo": "2"})[0]
    assert machine.compare(record, "new", {"cpc": "1", "ppo": "2"})[0]  # other code, the same bytes
    same, lines = machine.compare(record, "abc", {"cpc": "1", "ppo": "3"})
    assert not same and "will not match" in lines[0] and "ppo" in lines[0] and "cpc" not in lines[0].split("in:")[1]
    same, lines = machine.compare(record, "new", {"cpc": "1", "ppo": "3"})
    assert not same and "other code" in lines[0] and "--write" in lines[0]
    assert not machine.compare(None, "abc", {})[0]


def test_the_check_runs_on_the_recorded_params_not_on_params_yaml(tmp_path, monkeypatch):
    """A user's edit of params.yaml's U-Maze block leaves the check alone; a record whose blocks
    no longer fit the schema asks to be recorded again, on one line."""
    seen = []
    monkeypatch.setattr(machine, "RECORD", tmp_path / "fingerprint.json")
    monkeypatch.setattr(machine, "fingerprint", lambda blocks: seen.append(blocks) or {"cpc": "1"})
    assert machine.main(["--write"], out=lambda line: None) == 0
    recorded = json.loads(machine.RECORD.read_text())
    assert recorded["blocks"] == machine.shipped_blocks()
    edited = {**recorded["blocks"]["umaze"], "seed": 12345}
    monkeypatch.setattr(machine, "shipped_blocks", lambda: {**recorded["blocks"], "umaze": edited})
    assert machine.main([], out=lambda line: None) == 0
    assert seen[-1] == recorded["blocks"]
    with pytest.raises(PipelineError, match="no longer fit the schema.*--write"):
        machine._tiny_configs({"umaze": {"kind": "gridworld"}, "pendulum": recorded["blocks"]["pendulum"]})


@pytest.mark.parametrize("content", ["{not json", json.dumps({"cpu": "X", "digests": {}}), "[]"])
def test_a_damaged_record_is_one_line_naming_the_file(tmp_path, content, capsys, monkeypatch):
    path = tmp_path / "fingerprint.json"
    path.write_text(content)
    with pytest.raises(PipelineError, match="fingerprint.json: not a fingerprint record"):
        machine.read_record(path)
    monkeypatch.setattr(machine, "RECORD", path)
    monkeypatch.setattr(machine, "fingerprint", lambda blocks: {"cpc": "1"})
    assert machine.main([], out=lambda line: None) == 1
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("machine: error:") and str(path) in line
