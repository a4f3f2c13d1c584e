"""One code path for the numeric libraries on every x86-64 CPU, so that a seed gives the same bytes
on any machine.

torch, MKL (torch's BLAS), oneDNN (torch's convolutions), numpy's SIMD loops and OpenBLAS (numpy's,
scipy's and scikit-learn's BLAS) each pick their kernels by the CPU's instruction set when they
load: on an AVX-512 CPU they take other code than on an AVX2 one, and the last bits of a CPC fit or
a PPO update differ, so the runs diverge as another seed would. :func:`pin` sets the variable each
of them reads to the AVX2 path, which every x86-64 CPU since about 2015 has (Intel Haswell, AMD
Zen), and OpenMP to one thread, since scikit-learn's k-means rounds by its number of
threads. ``pcrl/__init__.py`` calls it, so every process that imports pcrl before those libraries —
every stage (``stages/__init__.py``), study, bench and test (``tests/conftest.py``), and the Ray
workers (:mod:`pcrl.rl.backends` passes :func:`pinned_environment` to them) — takes the same path.

``PCRL_NATIVE_KERNELS=1`` leaves the libraries to choose, for speed comparisons
(``bench/kernel_pinning.py``); results then match the committed ones only on a CPU of the type
that produced them. ``python -m pcrl.reporting.machine`` prints what is in effect and checks this
machine's bytes against the committed ones. What each variable is for and what was measured:
docs/reproducibility.md.
"""

from __future__ import annotations

import os
import sys
import warnings
from collections.abc import MutableMapping

PINNED: dict[str, str] = {
    "ATEN_CPU_CAPABILITY": "avx2",  # torch's own vectorised CPU kernels (default / avx2 / avx512)
    "MKL_CBWR": "AVX2,STRICT",  # MKL's branch; STRICT: reductions in a fixed order whatever the alignment
    "ONEDNN_MAX_CPU_ISA": "AVX2",  # oneDNN's JIT kernels (torch's convolutions: the frames encoder)
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR",  # numpy's dispatch targets above AVX2
    "OPENBLAS_CORETYPE": "Haswell",  # OpenBLAS's kernels (numpy, scipy, scikit-learn's k-means)
    "OMP_NUM_THREADS": "1",  # OpenMP threads: k-means sums its chunks per thread, so their number moves its bits
}
"""Each library's switch, set to its AVX2 path (and one thread where the thread count moves bits)."""

MACHINE_SET = ("OPENBLAS_CORETYPE",)
"""Variables a machine may set itself (some set OPENBLAS_CORETYPE so that old OpenBLAS builds run
correctly on their CPU): its value is kept, and :mod:`pcrl.reporting.machine` says that it differs."""

NATIVE = "PCRL_NATIVE_KERNELS"
"""Set to ``1``: pin nothing, let every library choose its kernels by the CPU."""

GOVERNED = ("numpy", "torch", "scipy", "sklearn")
"""Libraries that read the variables once, when they load (or at their first call)."""


def native(environ: MutableMapping[str, str] = os.environ) -> bool:
    return environ.get(NATIVE, "") == "1"


def pin(environ: MutableMapping[str, str] = os.environ, loaded: frozenset[str] | None = None) -> list[str]:
    """Sets every variable of :data:`PINNED` in ``environ`` (but those of :data:`MACHINE_SET` that
    the machine already set); returns the ones it changed. Warns when a library that reads one was
    loaded before: its kernels are then the CPU's choice, not the pinned path."""
    if native(environ):
        return []
    changed = [var for var, value in PINNED.items()
               if environ.get(var) != value and not (var in MACHINE_SET and environ.get(var))]  # fmt: skip
    late = sorted(set(GOVERNED) & (loaded if loaded is not None else set(sys.modules)))
    if changed and late:
        warnings.warn(
            f"pcrl was imported after {', '.join(late)}: {', '.join(changed)} cannot pin their kernels in this "
            "process, so its results may differ from the committed ones on another CPU type; import pcrl first",
            RuntimeWarning,
            stacklevel=3,
        )
    for var in changed:
        environ[var] = PINNED[var]
    return changed


def pinned_environment(environ: MutableMapping[str, str] = os.environ) -> dict[str, str]:
    """The variables a worker process on another machine needs to take this process's path."""
    names = [*PINNED, NATIVE]
    return {var: environ[var] for var in names if var in environ}
