"""Collected experience: random exploration (``exploration``), the trajectory files it writes and
reads, MCAP and Parquet (``trajectories``), and a checker for them (``inspect``)."""
