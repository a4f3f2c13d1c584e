"""Pendulum swing-up with a sparse goal: Gymnasium ``Pendulum-v1`` (paper §5.2).

## Observation
``Box((3,))``: ``cos θ, sin θ, ω`` (θ = 0 is upright), as in Pendulum-v1.

## Action
``Box(-2, 2, (1,))``: the torque.

## Reward (sparse)
1 once |θ| ≤ ``goal_angle`` (0.1) has held for ``hold_steps`` (5) consecutive steps, 0 otherwise.

## Start state
Pendulum-v1's: θ uniform in [-π, π], ω uniform in [-1, 1].

## Episode end
Terminated on reaching the goal; truncated after ``max_steps`` (200).

## Goal state s_g
Upright at rest: ``(1, 0, 0)``.

## Hand-shaped reward (Appendix A.3)
``-(θ² + α|ω| + β|a|)`` at the state reached, α = ``hand_alpha``, β = ``hand_beta``.

>>> env = Pendulum(max_steps=200)
>>> _ = env.reset(seed=0)
>>> env.unwrapped.state = np.array([0.05, 0.0])
>>> [env.step(np.zeros(1))[1] for _ in range(5)]
[0.0, 0.0, 0.0, 0.0, 1.0]
"""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import Field

from pcrl.config import Block, EnvBlock, PositiveFloat, PositiveInt, TexturesConfig
from pcrl.envs.task import ControlKind, SparseGoalTask, angle_of


class Pendulum(SparseGoalTask):
    env_id = "Pendulum-v1"
    truth_fields = ("theta", "omega")

    def __init__(
        self,
        max_steps: int = 200,
        goal_terminates: bool = True,
        goal_angle: float = 0.1,
        hold_steps: int = 5,
        hand_alpha: float = 0.1,
        hand_beta: float = 0.001,
    ) -> None:
        super().__init__(max_steps, goal_terminates)
        self.goal_angle, self.hold_steps = goal_angle, hold_steps
        self.hand_alpha, self.hand_beta = hand_alpha, hand_beta
        self.held = 0

    def _on_reset(self) -> None:
        self.held = 0

    def at_goal(self, obs: np.ndarray) -> bool:
        self.held = self.held + 1 if abs(angle_of(obs[0], obs[1])) <= self.goal_angle else 0
        return self.held >= self.hold_steps

    def truth(self, obs: np.ndarray) -> dict[str, float]:
        return {"theta": float(angle_of(obs[0], obs[1])), "omega": float(obs[2])}

    def goal_states(self, obs: np.ndarray) -> np.ndarray:
        return np.broadcast_to(np.array([1.0, 0.0, 0.0], dtype=np.float32), (len(obs), 1, 3)).copy()

    def hand_reward(self, obs: np.ndarray, action: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        return pendulum_hand_reward(
            angle_of(next_obs[:, 0], next_obs[:, 1]), next_obs[:, 2], action, self.hand_alpha, self.hand_beta
        )

    def goal_distance(self, obs: np.ndarray) -> np.ndarray:
        return np.abs(angle_of(obs[:, 0], obs[:, 1]))


def pendulum_hand_reward(
    theta: np.ndarray, omega: np.ndarray, action: np.ndarray, alpha: float, beta: float
) -> np.ndarray:
    """``-(θ² + α|ω| + β‖a‖)`` per transition.

    >>> pendulum_hand_reward(np.array([0.5]), np.array([-2.0]), np.array([[1.0]]), 0.1, 0.01)
    array([-0.46])
    """
    return -(theta**2 + alpha * np.abs(omega) + beta * np.linalg.norm(action, axis=-1))


# The kind -------------------------------------------------------------------------------------
class PendulumTask(Block):
    max_steps: PositiveInt
    """Task horizon (Table A.1: 200)."""
    goal_angle: PositiveFloat
    """The goal: |θ| at most this (radians, 0 = upright; Appendix A.1: 0.1) ..."""
    hold_steps: PositiveInt
    """... for this many consecutive steps (§5.2: 5)."""
    hand_alpha: Annotated[float, Field(ge=0)]
    """α of the hand-shaped reward -(θ² + α|ω| + β|a|): Pendulum-v1's own weight on ω."""
    hand_beta: Annotated[float, Field(ge=0)]
    """β of the hand-shaped reward: Pendulum-v1's own weight on the torque."""


class PendulumEnv(EnvBlock):
    HAS_TEXTURES: ClassVar[bool] = True
    kind: Literal["pendulum"]
    task: PendulumTask
    textures: TexturesConfig | None
    """§6.2's texture study (the collect_frames, train_frames and texture stages)."""


class PendulumKind(ControlKind):
    name, config, env_class = "pendulum", PendulumEnv, Pendulum
    distance_label = "true distance to the goal (|θ|, radians)"


KIND = PendulumKind()
