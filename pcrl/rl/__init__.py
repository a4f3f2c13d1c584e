"""PPO under each reward scheme: the run (``ppo``), the schemes (``rewards``, a registry),
evaluation on the sparse task, training diagnostics, the sweep over (scheme, seed) runs
(``sweep``), where runs execute (``backends``) and which runs still stand (``receipts``)."""
