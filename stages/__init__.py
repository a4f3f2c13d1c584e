"""The pipeline's stages, one short CLI each (``python -m stages.<name>``), run by DVC from dvc.yaml.

pcrl is imported first, so that it pins the numeric kernels (:mod:`pcrl.kernels`) before a stage
loads numpy or torch.
"""

import pcrl  # noqa: F401
