"""Experiments outside the DAG, committed under metrics/ (``python -m studies.<name>``).

pcrl is imported first, so that it pins the numeric kernels (:mod:`pcrl.kernels`) before a study
loads numpy or torch.
"""

import pcrl  # noqa: F401
