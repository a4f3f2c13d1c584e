"""The sparse-goal task shared by the continuous-control environments (paper §5.2, Appendix A.1).

A :class:`SparseGoalTask` wraps a Gymnasium control env and replaces its dense reward with the
sparse one: 1 on the step the goal is reached, 0 otherwise, and the episode terminates there
(unless ``goal_terminates=False``, as in random exploration for CPC, where the goal is an ordinary
state). It also states what the reward schemes need, as pure batched functions of observations,
so that a vectorised wrapper can shape the rewards of all parallel envs at once:

- :meth:`goal_states` — the goal states s_g each observation's episode aims at (one for Pendulum
  and HalfCheetah; Reacher's two arm poses that put the fingertip on the target); a distance to
  the goal is the distance to the nearest of them;
- :meth:`goal_key` — the entries of an observation its goal states depend on (none where the goal
  is fixed; Reacher's target), so that goal states can be computed once per episode;
- :meth:`hand_reward` — the hand-shaped reward of Appendix A.3;
- :meth:`goal_distance` — the task's true distance to the goal (what the distance check ranks by).
- :attr:`tracked` — truth fields evaluation follows over training (HalfCheetah's ``x``).

``info`` carries the ground truth (e.g. ``theta``, ``omega``) and ``is_success``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from pcrl.envs.kind import Kind


class SparseGoalTask(gym.Wrapper):
    env_id: ClassVar[str]
    """The Gymnasium env this task wraps."""
    env_kwargs: ClassVar[dict[str, Any]] = {}
    truth_fields: ClassVar[tuple[str, ...]]
    """Ground-truth fields written with every collected step; the first two are the axes of the
    cluster figure."""
    tracked: ClassVar[tuple[str, ...]] = ()
    """Truth fields each evaluation records where its episodes end (mean over episodes, the
    ``end_<field>`` columns of a learning curve): what a run that never reaches the goal did."""

    def __init__(self, max_steps: int, goal_terminates: bool = True) -> None:
        super().__init__(
            gym.make(self.env_id, max_episode_steps=max_steps, disable_env_checker=True, **self.env_kwargs)
        )
        self.goal_terminates = goal_terminates
        space = self.env.observation_space  # MuJoCo's are float64; states are stored as float32
        self.observation_space = gym.spaces.Box(
            space.low.astype(np.float32), space.high.astype(np.float32), space.shape, np.float32
        )

    # What a subclass defines -------------------------------------------------------------------
    def at_goal(self, obs: np.ndarray) -> bool:
        """Whether this step reaches the goal (may keep state, e.g. a hold counter)."""
        raise NotImplementedError

    def truth(self, obs: np.ndarray) -> dict[str, float]:
        raise NotImplementedError

    def goal_states(self, obs: np.ndarray) -> np.ndarray:
        """The goal states for a batch of observations ``(N, D)`` -> ``(N, G, D)``."""
        raise NotImplementedError

    def goal_key(self, obs: np.ndarray) -> np.ndarray:
        """``(N, K)``: the entries of each observation that :meth:`goal_states` depends on. Equal
        keys give equal goal states. By default none (K = 0): the goal is the same for every state."""
        return np.zeros((len(obs), 0), dtype=np.float32)

    def hand_reward(self, obs: np.ndarray, action: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        """Appendix A.3's reward for a batch of transitions ``s_t, a_t -> s_{t+1}`` -> ``(N,)``."""
        raise NotImplementedError

    def goal_distance(self, obs: np.ndarray) -> np.ndarray:
        """The true distance of each observation to its goal ``(N,)``."""
        raise NotImplementedError

    def action_penalty(self, action: np.ndarray) -> np.ndarray:
        """Added to the embedding reward (HalfCheetah's control penalty); 0 by default."""
        return np.zeros(len(action))

    # The task ----------------------------------------------------------------------------------
    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._on_reset()
        return obs.astype(np.float32), {**info, **self.truth(obs), "is_success": False}

    def _on_reset(self) -> None:
        """Clears per-episode state."""

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, _, terminated, truncated, info = self.env.step(action)
        reached = self.at_goal(obs)
        terminated = terminated or (reached and self.goal_terminates)
        info = {**info, **self.truth(obs), "is_success": reached}
        return obs.astype(np.float32), float(reached), terminated, truncated and not terminated, info


def angle_of(cos: np.ndarray, sin: np.ndarray) -> np.ndarray:
    """The angle in (-π, π] from its cosine and sine."""
    return np.arctan2(sin, cos)


TASK_METHODS = ("at_goal", "truth", "goal_states", "hand_reward", "goal_distance")
"""What a :class:`SparseGoalTask` subclass must define (the base raises NotImplementedError)."""


class ControlKind(Kind):
    """A kind whose env is a :class:`SparseGoalTask` built from its task block's settings."""

    family = "control"
    env_class: ClassVar[type[SparseGoalTask]]

    def missing(self) -> list[str]:
        """The env class, and what of a :class:`SparseGoalTask` it leaves undefined."""
        env = getattr(self, "env_class", None)
        if not (isinstance(env, type) and issubclass(env, SparseGoalTask)):
            return ["the hook 'env_class' (a SparseGoalTask subclass; see pcrl/envs/task.py)"]
        lacks = [f"env_class.{name}" for name in ("env_id", "truth_fields") if not hasattr(env, name)]
        lacks += [
            f"env_class.{name}()" for name in TASK_METHODS if getattr(env, name) is getattr(SparseGoalTask, name)
        ]
        return lacks

    def make_env(self, cfg: Any, walker: Any = None, **overrides: Any) -> SparseGoalTask:
        return self.env_class(**{**cfg.task.model_dump(), **overrides})

    def tracked_fields(self, cfg: Any) -> tuple[str, ...]:
        return self.env_class.tracked

    def ground_truth(self, cfg: Any) -> Callable[[dict[str, Any]], dict[str, Any]]:
        fields = self.env_class.truth_fields
        return lambda info: {name: info[name] for name in fields}
