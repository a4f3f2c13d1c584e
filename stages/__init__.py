"""The pipeline's stages, one short CLI each (``python -m stages.<name>``), run by DVC from dvc.yaml."""
