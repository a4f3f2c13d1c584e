"""Throughput benchmarks (``python -m bench.<name>``; bench/README.md has the figures).

pcrl is imported first, so that it pins the numeric kernels (:mod:`pcrl.kernels`) before a bench
loads numpy or torch.
"""

import pcrl  # noqa: F401
