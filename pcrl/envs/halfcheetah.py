"""HalfCheetah running to a sparse goal: Gymnasium ``HalfCheetah-v5`` (paper Appendix A.1, A.5).

## Observation
``Box((18,))``: HalfCheetah-v5 with the x position kept (``exclude_current_positions_from_observation
=False``): ``x``, the other 8 joint positions, the 9 joint velocities.

## Action
``Box(-1, 1, (6,))``: the torques on the six leg joints.

## Reward (sparse)
1 on the step x first reaches ``goal_x`` (10), 0 otherwise.

## Start state
HalfCheetah-v5's: the rest pose at x = 0 with small noise.

## Episode end
Terminated on reaching the goal; truncated after ``max_steps`` (1000).

## Tracked
Evaluation records the mean x where its episodes end (``end_x``), at every evaluation.

## Goal state s_g
The rest pose moved to x = ``goal_x``, at rest.

## Hand-shaped reward (Appendix A.3)
``(x_{t+1} - x_t) - α‖a_t‖``, α = ``hand_alpha``. The default 0.01 keeps the full-torque penalty
(0.0245) below the progress of running at 1 m/s (0.05 per 0.05 s step). The ``embedding`` scheme
adds the same control penalty (paper §5.2).
"""

from __future__ import annotations

import warnings
from typing import Annotated, Literal

import mujoco
import numpy as np
from pydantic import Field

from pcrl.config import Block, EnvBlock, PositiveFloat, PositiveInt
from pcrl.envs.task import ControlKind, SparseGoalTask

KNOWN_MODEL_WARNING = "compiler attribute 'settotalmass' is deprecated"
"""HalfCheetah-v5's model file still uses ``settotalmass``; MuJoCo prints this (and appends it to
``MUJOCO_LOG.TXT`` in the working directory) every time the model is compiled, i.e. per env."""


def _mujoco_warning(message: str) -> None:
    if KNOWN_MODEL_WARNING not in message:
        warnings.warn(f"MuJoCo: {message}", RuntimeWarning, stacklevel=2)


class HalfCheetah(SparseGoalTask):
    env_id = "HalfCheetah-v5"
    env_kwargs = {"exclude_current_positions_from_observation": False}
    truth_fields = ("x", "z")
    tracked = ("x",)  # where the cheetahs that miss the goal end up

    def __init__(
        self, max_steps: int = 1000, goal_terminates: bool = True, goal_x: float = 10.0, hand_alpha: float = 0.01
    ) -> None:
        mujoco.set_mju_user_warning(_mujoco_warning)  # other MuJoCo warnings become Python warnings
        super().__init__(max_steps, goal_terminates)
        self.goal_x, self.hand_alpha = goal_x, hand_alpha
        rest = self.unwrapped.init_qpos.copy()
        rest[0] = goal_x
        self.goal_state = np.concatenate([rest, np.zeros(self.unwrapped.model.nv)]).astype(np.float32)

    def at_goal(self, obs: np.ndarray) -> bool:
        return bool(obs[0] >= self.goal_x)

    def truth(self, obs: np.ndarray) -> dict[str, float]:
        return {"x": float(obs[0]), "z": float(obs[1])}

    def goal_states(self, obs: np.ndarray) -> np.ndarray:
        return np.broadcast_to(self.goal_state, (len(obs), 1, len(self.goal_state))).copy()

    def hand_reward(self, obs: np.ndarray, action: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        return halfcheetah_hand_reward(obs[:, 0], next_obs[:, 0], action, self.hand_alpha)

    def goal_distance(self, obs: np.ndarray) -> np.ndarray:
        return np.maximum(self.goal_x - obs[:, 0], 0.0)

    def action_penalty(self, action: np.ndarray) -> np.ndarray:
        return -self.hand_alpha * np.linalg.norm(action, axis=-1)


def halfcheetah_hand_reward(x: np.ndarray, next_x: np.ndarray, action: np.ndarray, alpha: float) -> np.ndarray:
    """``(x_{t+1} - x_t) - α‖a_t‖`` per transition.

    >>> halfcheetah_hand_reward(np.array([1.0]), np.array([1.5]), np.array([[0.6, 0.8]]), 0.1)
    array([0.4])
    """
    return next_x - x - alpha * np.linalg.norm(action, axis=-1)


# The kind -------------------------------------------------------------------------------------
class HalfCheetahTask(Block):
    max_steps: PositiveInt
    """Task horizon (Table A.1: 1000)."""
    goal_x: PositiveFloat
    """The goal: x position at least this (Appendix A.1: 10)."""
    hand_alpha: Annotated[float, Field(ge=0)]
    """α of the hand-shaped reward (x_{t+1} - x_t) - α‖a‖, and of the embedding scheme's control
    penalty (docs/design.md)."""


class HalfCheetahEnv(EnvBlock):
    kind: Literal["halfcheetah"]
    task: HalfCheetahTask


class HalfCheetahKind(ControlKind):
    name, config, env_class = "halfcheetah", HalfCheetahEnv, HalfCheetah
    distance_label = "true distance to the goal (goal_x - x)"


KIND = HalfCheetahKind()
