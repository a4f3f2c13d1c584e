"""pcrl.kernels: every library's switch set to the AVX2 path, in every process that imports pcrl,
whatever the environment said before; the machine's own OpenBLAS choice kept; the Ray workers told."""

import os
import subprocess
import sys
import warnings

import pytest
from conftest import ROOT
from test_stages import SMALL, collect_args, params_with, train_cpc_args

from pcrl import kernels
from pcrl.rl import backends

HOSTILE = {
    "ATEN_CPU_CAPABILITY": "default",
    "MKL_CBWR": "COMPATIBLE",
    "ONEDNN_MAX_CPU_ISA": "SSE41",
    "NPY_DISABLE_CPU_FEATURES": "X86_V3",
}
"""Each switch at a path other than the pinned one, as another CPU's own choice would be (on this
machine these lower paths change CPC's bytes: docs/reproducibility.md)."""


def test_pin_sets_every_switch_and_returns_what_it_changed():
    environ: dict[str, str] = {"ATEN_CPU_CAPABILITY": "avx2"}
    changed = kernels.pin(environ, loaded=frozenset())
    assert environ == kernels.PINNED
    assert changed == [var for var in kernels.PINNED if var != "ATEN_CPU_CAPABILITY"]


def test_pin_overrides_other_paths_but_keeps_the_machines_own_openblas_setting():
    environ = {**HOSTILE, "OPENBLAS_CORETYPE": "Zen"}
    kernels.pin(environ, loaded=frozenset())
    assert environ == {**kernels.PINNED, "OPENBLAS_CORETYPE": "Zen"}


def test_native_pins_nothing():
    environ = {kernels.NATIVE: "1", **HOSTILE}
    assert kernels.pin(environ, loaded=frozenset()) == []
    assert environ == {kernels.NATIVE: "1", **HOSTILE}


def test_pinning_after_numpy_loaded_warns_and_pinning_that_is_already_in_place_does_not():
    with pytest.warns(RuntimeWarning, match="imported after numpy, torch.*import pcrl first"):
        kernels.pin({}, loaded=frozenset({"numpy", "torch", "json"}))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        kernels.pin(dict(kernels.PINNED), loaded=frozenset({"numpy", "torch"}))  # a child of a pinned process


def test_a_stage_computes_the_pinned_bytes_whatever_the_environment_says(tmp_path):
    """train_cpc started under other paths' switches writes the bytes it writes in a clean
    environment, while the same switches with pinning off write other bytes (so the check can fail)."""
    params = params_with(tmp_path, **SMALL, envs__umaze__cpc__min_accuracy_ratio=0.001,
                         envs__umaze__cpc__geodesic=None)  # bytes, not quality: the paper's CPC alone
    data = tmp_path / "data"
    clean = {k: v for k, v in os.environ.items() if k not in kernels.PINNED and k != kernels.NATIVE}
    assert subprocess.run([sys.executable, "-m", *collect_args(params, data), "--no-progress"], cwd=ROOT,
                          env=clean, capture_output=True).returncode == 0  # fmt: skip

    def train(name: str, environ: dict[str, str]) -> bytes:
        out = tmp_path / name
        done = subprocess.run([sys.executable, "-m", *train_cpc_args(params, data, out)], cwd=ROOT, env=environ,
                              capture_output=True, text=True, timeout=300)  # fmt: skip
        assert done.returncode == 0, done.stderr
        assert "import pcrl first" not in done.stderr  # pinned before numpy and torch loaded (stages/__init__.py)
        return (out / "models" / "cpc.pt").read_bytes() + (out / "cpc.json").read_bytes()

    pinned = train("clean", clean)
    assert train("hostile", {**clean, **HOSTILE}) == pinned
    assert train("native", {**clean, **HOSTILE, kernels.NATIVE: "1"}) != pinned


class FakeRay:
    def __init__(self) -> None:
        self.calls: list[dict] = []

    def init(self, **kwargs) -> None:
        self.calls.append(kwargs)


@pytest.mark.parametrize("address", [None, "127.0.0.1:6379"])
def test_ray_workers_are_given_the_pinned_switches(monkeypatch, address):
    monkeypatch.setattr(backends, "reachable", lambda address: None)
    ray = FakeRay()
    backends.connect(ray, address, 2)
    (call,) = ray.calls
    env_vars = call["runtime_env"]["env_vars"]
    assert {var: env_vars.get(var) for var in kernels.PINNED} == {var: os.environ[var] for var in kernels.PINNED}
    assert env_vars["ATEN_CPU_CAPABILITY"] == "avx2" and env_vars["MKL_CBWR"] == "AVX2,STRICT"
