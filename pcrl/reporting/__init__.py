"""What a reader sees: figures (``plotting``), the generated results tables (``report``), the
metrics diff for a pull request (``metrics_diff``) and which committed results HEAD would change
(``provenance``)."""
