"""What a reader sees: figures (``plotting``), the generated results tables of README.md and docs/
(``report``, the command; ``sections``, the named sections and their markers; ``tables``,
``verdicts`` and ``checks``, what they hold), the metrics diff for a pull request
(``metrics_diff``) and which committed results HEAD would change (``provenance``)."""
