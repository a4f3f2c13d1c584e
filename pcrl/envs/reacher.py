"""Reacher with a sparse goal: Gymnasium ``Reacher-v5`` (paper Appendix A.1, A.6).

## Observation
``Box((10,))``, as in Reacher-v5: ``cos q1, cos q2, sin q1, sin q2`` (shoulder and elbow angles),
the target's ``x, y``, the two joint velocities, and ``fingertip - target`` in ``x, y``.

## Action
``Box(-1, 1, (2,))``: the torques on the two joints.

## Reward (sparse)
1 on the step the fingertip comes within ``goal_radius`` of the target, 0 otherwise. The default
0.02 is the sum of the fingertip's (0.01) and the target's (0.009) sphere radii, rounded up: the
two touch.

## Start state
Reacher-v5's: joint angles within ±0.1 of stretched out, the target uniform in the disc of radius 0.2.

## Episode end
Terminated on reaching the goal; truncated after ``max_steps`` (50).

## Goal states s_g
The arm placed on the target by inverse kinematics, at rest; the target stays where it is. Two
poses do it, the elbow bent either way (mirror images about the shoulder-target line), and
random exploration visits both halves of the elbow's range equally: both are goal states, and
the distance to the goal is the distance to the nearer one. They differ per episode, so they are
computed from each observation.

## Hand-shaped reward (Appendix A.3)
``-(‖p - p_g‖ + α‖a‖)``, fingertip ``p`` and target ``p_g``, α = ``hand_alpha``.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from pcrl.config import Block, EnvBlock, PositiveFloat, PositiveInt
from pcrl.envs.task import ControlKind, SparseGoalTask, angle_of

UPPER_ARM, FOREARM = 0.1, 0.11
"""Shoulder to elbow and elbow to fingertip, from Reacher-v5's model (``reacher.xml``)."""


class Reacher(SparseGoalTask):
    env_id = "Reacher-v5"
    truth_fields = ("shoulder", "elbow", "tip_distance")

    def __init__(
        self,
        max_steps: int = 50,
        goal_terminates: bool = True,
        goal_radius: float = 0.02,
        hand_alpha: float = 0.1,
    ) -> None:
        super().__init__(max_steps, goal_terminates)
        self.goal_radius, self.hand_alpha = goal_radius, hand_alpha

    def at_goal(self, obs: np.ndarray) -> bool:
        return bool(np.linalg.norm(obs[8:10]) <= self.goal_radius)

    def truth(self, obs: np.ndarray) -> dict[str, float]:
        return {
            "shoulder": float(angle_of(obs[0], obs[2])),
            "elbow": float(angle_of(obs[1], obs[3])),
            "tip_distance": float(np.linalg.norm(obs[8:10])),
        }

    def goal_states(self, obs: np.ndarray) -> np.ndarray:
        target = obs[:, 4:6]
        zeros = np.zeros((len(obs), 4))
        poses = []
        for elbow_sign in (1.0, -1.0):
            q1, q2 = inverse_kinematics(target, elbow_sign)
            poses.append(np.column_stack([np.cos(q1), np.cos(q2), np.sin(q1), np.sin(q2), target, zeros]))
        return np.stack(poses, axis=1).astype(np.float32)

    def goal_key(self, obs: np.ndarray) -> np.ndarray:
        return obs[:, 4:6]  # the target

    def hand_reward(self, obs: np.ndarray, action: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        return reacher_hand_reward(next_obs[:, 8:10], action, self.hand_alpha)

    def goal_distance(self, obs: np.ndarray) -> np.ndarray:
        return np.linalg.norm(obs[:, 8:10], axis=-1)


def inverse_kinematics(target: np.ndarray, elbow_sign: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Shoulder and elbow angles ``(N,), (N,)`` that put the fingertip on ``target`` ``(N, 2)``.

    ``elbow_sign`` picks the solution with the elbow angle of that sign; a target nearer than the
    arm can fold (0.01) or farther than it reaches (0.21) gets the closest pose.

    >>> q1, q2 = inverse_kinematics(np.array([[0.0, 0.21], [0.1, 0.11]]))
    >>> np.round(np.degrees(np.column_stack([q1, q2])), 3)
    array([[90.,  0.],
           [ 0., 90.]])
    """
    x, y = target[:, 0], target[:, 1]
    cos_elbow = (x**2 + y**2 - UPPER_ARM**2 - FOREARM**2) / (2 * UPPER_ARM * FOREARM)
    elbow = elbow_sign * np.arccos(np.clip(cos_elbow, -1.0, 1.0))
    shoulder = np.arctan2(y, x) - np.arctan2(FOREARM * np.sin(elbow), UPPER_ARM + FOREARM * np.cos(elbow))
    return shoulder, elbow


def fingertip(shoulder: np.ndarray, elbow: np.ndarray) -> np.ndarray:
    """Forward kinematics: the fingertip's ``(N, 2)`` position for the joint angles."""
    return np.column_stack(
        [
            UPPER_ARM * np.cos(shoulder) + FOREARM * np.cos(shoulder + elbow),
            UPPER_ARM * np.sin(shoulder) + FOREARM * np.sin(shoulder + elbow),
        ]
    )


def reacher_hand_reward(tip_to_target: np.ndarray, action: np.ndarray, alpha: float) -> np.ndarray:
    """``-(‖p - p_g‖ + α‖a‖)`` per transition, from ``p - p_g`` ``(N, 2)``.

    >>> reacher_hand_reward(np.array([[0.03, 0.04]]), np.array([[0.6, 0.8]]), 0.1)
    array([-0.15])
    """
    return -(np.linalg.norm(tip_to_target, axis=-1) + alpha * np.linalg.norm(action, axis=-1))


# The kind -------------------------------------------------------------------------------------
class ReacherTask(Block):
    max_steps: PositiveInt
    """Task horizon (Table A.1: 50)."""
    goal_radius: PositiveFloat
    """The goal: fingertip within this distance of the target (the two spheres touch)."""
    hand_alpha: Annotated[float, Field(ge=0)]
    """α of the hand-shaped reward -(‖p - p_g‖ + α‖a‖): Reacher-v5's own control weight."""


class ReacherEnv(EnvBlock):
    kind: Literal["reacher"]
    task: ReacherTask


class ReacherKind(ControlKind):
    name, config, env_class = "reacher", ReacherEnv, Reacher
    distance_label = "true distance to the goal (fingertip to target)"


KIND = ReacherKind()
