"""Random exploration with resets (paper §4.1): the trajectories CPC learns from."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
from tqdm.auto import tqdm

from pcrl.data.trajectories import TrajectoryWriter


def random_exploration(
    env: gym.Env,
    writer: TrajectoryWriter,
    trajectories: int,
    steps: int,
    seed: int,
    ground_truth: Callable[[dict[str, Any]], dict[str, Any]],
    progress: bool = True,
    hold_steps: int = 1,
) -> int:
    """Writes ``trajectories`` episodes of uniformly random actions, each at most ``steps`` long,
    each action held for ``hold_steps`` steps.

    The env is seeded once, so the whole data set follows from ``seed``. A trajectory ends early
    when the env terminates (e.g. the agent steps on the goal). Returns the number of steps written.
    """
    env.action_space.seed(seed)
    obs, info = env.reset(seed=seed)
    for episode in tqdm(range(trajectories), desc="collect", unit="traj", disable=not progress):
        if episode:
            obs, info = env.reset()
        for t in range(steps):
            if t % hold_steps == 0:
                action = env.action_space.sample()
            next_obs, reward, terminated, truncated, next_info = env.step(action)
            truncated = (truncated or t == steps - 1) and not terminated
            writer.add(episode, t, obs, action, reward, terminated, truncated, ground_truth(info))
            obs, info = next_obs, next_info
            if terminated or truncated:
                break
    return writer.n_rows
