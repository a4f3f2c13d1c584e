"""What the paper reports, for the tables and verdicts to set our numbers beside."""

from __future__ import annotations

PAPER_SUCCESS: dict[str, tuple[float, float] | None] = {  # paper, Table "Success Rate in GridWorld
    # Environments": (without, with) clustering; None: a maze of ours, not in the paper
    "umaze": (0.61, 0.98),
    "four_rooms": (0.71, 0.98),
    "block_maze": (0.98, 1.00),
    "serpentine": None,
}


PAPER_CLAIMS = {  # paper §5.2, Appendix A.5, A.6 (learning-curve figures; no numbers are given)
    "pendulum": "embedding converges fastest, faster than hand; raw sub-optimal",
    "reacher": "embedding near-perfect by 750k steps, steadier than hand",
    "halfcheetah": "embedding, raw and hand similar",
    "antmaze": "embedding on par with hand, similar variance",
}
