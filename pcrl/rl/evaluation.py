"""Evaluation on the original sparse task: every reward scheme is judged by the same numbers.

Success is what the environment says on each step as ``info["is_success"]``: the sparse goal was
reached (GridWorld: the agent stepped on the goal within the horizon). Termination alone is not
success: an env may end an episode for other reasons (a robot that fell over). Episode ``i``
starts from ``env.reset(seed=seed + i)``, so every scheme, seed and checkpoint faces the same
start states. Where the env's kind splits starts by their distance to the goal (mazes:
``Kind.largest_goal_distance``), success is also counted per third of it: near, middle, far.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from pcrl.envs.kind import StepMany, step_each

Act = Callable[[np.ndarray, Sequence[dict[str, Any]]], np.ndarray]
"""Maps a batch of observations and their infos to a batch of actions."""


@dataclass(frozen=True)
class Evaluation:
    success_rate: float
    """Share of episodes that reached the goal."""
    sparse_return: float
    """Mean undiscounted return under the environment's own (sparse) reward."""
    mean_steps: float
    """Mean episode length; a failed episode counts its whole horizon."""
    steps_to_goal: float | None
    """Mean number of steps until the goal was first reached, over the successful episodes (None
    if there were none); the episode length when the goal ends the episode."""
    at_end: dict[str, float] = field(default_factory=dict)
    """Mean over episodes of each tracked truth field where the episode ended (``evaluate``'s
    ``tracked``), e.g. HalfCheetah's x."""
    by_start: dict[str, float | None] = field(default_factory=dict)
    """Success rate of the episodes that started in each band (``evaluate``'s ``bands``), None
    for a band no episode started in."""

    def as_dict(self) -> dict[str, float | None]:
        """The numbers as one curve row: the tracked fields as ``end_<field>``, the bands as
        ``success_<band>``."""
        numbers = asdict(self)
        at_end, by_start = numbers.pop("at_end"), numbers.pop("by_start")
        return (
            numbers
            | {f"end_{name}": value for name, value in at_end.items()}
            | {f"success_{band}": value for band, value in by_start.items()}
        )


Bands = tuple[tuple[str, ...], Callable[[np.ndarray], np.ndarray]]
"""The bands' names and a map from start observations ``(N, ...)`` to each one's band index."""


def evaluate(
    act: Act,
    make_env: Callable[[], gym.Env],
    episodes: int,
    seed: int,
    step_many: StepMany = step_each,
    tracked: Sequence[str] = (),
    bands: Bands | None = None,
) -> Evaluation:
    """Runs ``episodes`` episodes in lock step, one batched ``act`` and one ``step_many`` call per
    step; records the ``tracked`` fields of the last step's ``info`` of each episode and, with
    ``bands``, success by the band of each episode's start."""
    envs = [make_env() for _ in range(episodes)]
    step_many.prepare(envs)
    obs, infos = map(list, zip(*(env.reset(seed=seed + i) for i, env in enumerate(envs))))
    band = bands[1](np.stack(obs)) if bands is not None else None
    returns = np.zeros(episodes)
    lengths = np.zeros(episodes, dtype=np.int64)
    success = np.zeros(episodes, dtype=bool)
    goal_step = np.zeros(episodes, dtype=np.int64)  # the step the goal was first reached
    active = np.ones(episodes, dtype=bool)
    at_end = np.zeros((len(tracked), episodes))
    while active.any():
        idx = np.flatnonzero(active)
        actions = act(np.stack([obs[i] for i in idx]), [infos[i] for i in idx])
        results = step_many([envs[i] for i in idx], actions)
        for i, (obs[i], reward, terminated, truncated, infos[i]) in zip(idx, results, strict=True):
            returns[i] += reward
            lengths[i] += 1
            if reached_goal(infos[i], envs[i]) and not success[i]:
                success[i], goal_step[i] = True, lengths[i]
            if terminated or truncated:
                active[i] = False
                at_end[:, i] = [infos[i][name] for name in tracked]
    for env in envs:
        env.close()
    return Evaluation(
        success_rate=float(success.mean()),
        sparse_return=float(returns.mean()),
        mean_steps=float(lengths.mean()),
        steps_to_goal=float(goal_step[success].mean()) if success.any() else None,
        at_end={name: float(values.mean()) for name, values in zip(tracked, at_end, strict=True)},
        by_start={}
        if bands is None
        else {name: float(success[band == i].mean()) if (band == i).any() else None for i, name in enumerate(bands[0])},
    )


def reached_goal(info: dict[str, Any], env: gym.Env) -> bool:
    """The env's own word on this step: ``info["is_success"]``.

    Raises:
        KeyError: the env does not report ``is_success`` (every task env must, on every step).
    """
    try:
        return bool(info["is_success"])
    except KeyError:
        raise KeyError(f"{type(env).__name__} does not report info['is_success']; evaluation needs it") from None
