"""``embedding``: ``-‖z_{t+1} - z_g‖²`` with ``z = g_enc(s)`` the frozen CPC encoder's output and
``z_g = g_enc(s_g)`` (§5.2), plus the task's control penalty (HalfCheetah's; 0 elsewhere); the
nearest goal state counts where an env has several. States and goal states of the whole batch go
through the numpy encoder (:mod:`pcrl.representation.frozen`); a goal state is embedded once per episode."""

from __future__ import annotations

import numpy as np

from pcrl.envs import make_env
from pcrl.envs.task import SparseGoalTask
from pcrl.errors import DataError
from pcrl.representation.cpc import CPC, embed, load_cpc, usable_embeddings
from pcrl.representation.frozen import Embed, fastest_embedding
from pcrl.rl.rewards import ANY, Scheme, SchemeRun, Trainer
from pcrl.rl.rewards.shaped import TransitionReward, dense_run


class GoalEmbeddings:
    """The embeddings ``(N, G, E)`` of each env's goal states, computed again only for the envs
    whose goal changed (:meth:`SparseGoalTask.goal_key`): Reacher's target changes when an episode
    does, the other envs' goal never, so goal states are found and embedded once per episode."""

    def __init__(self, task: SparseGoalTask, embed: Embed) -> None:
        self.task, self.embed = task, embed
        self.keys: np.ndarray | None = None
        self.z: np.ndarray | None = None

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        keys = self.task.goal_key(obs)
        if self.keys is None or self.keys.shape != keys.shape:
            self.keys, self.z = keys.copy(), self.embed_goals(obs)
        elif keys.shape[1]:  # a goal that can move: embed again where it did
            changed = np.flatnonzero((self.keys != keys).any(axis=1))
            if len(changed):
                self.keys[changed] = keys[changed]
                self.z[changed] = self.embed_goals(obs[changed])
        return self.z

    def embed_goals(self, obs: np.ndarray) -> np.ndarray:
        goals = self.task.goal_states(obs)  # (N, G, D)
        n, g = goals.shape[:2]
        return self.embed(goals.reshape(n * g, *goals.shape[2:])).reshape(n, g, -1)


def embedding_distance_reward(task: SparseGoalTask, cpc: CPC) -> TransitionReward:
    """``-‖g_enc(s_{t+1}) - g_enc(s_g)‖²`` plus the task's control penalty, for a batch: the
    encoder in numpy (:func:`pcrl.representation.frozen.fastest_embedding`), goal states embedded once per
    episode (:class:`GoalEmbeddings`)."""
    embed = fastest_embedding(cpc)
    goal_embeddings = GoalEmbeddings(task, embed)

    def reward(obs: np.ndarray, action: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        z_goal = goal_embeddings(next_obs)
        z = embed(next_obs)
        return task.action_penalty(action) - np.square(z[:, None] - z_goal).sum(axis=-1).min(axis=1)

    return reward


PROBE_STATES = 16
"""Start states embedded before training: an encoder that maps them all to one point is refused."""


def build(trainer: Trainer) -> SchemeRun:
    if trainer.cpc is None:
        raise DataError("the embedding scheme needs the train_cpc stage's output (models/<env>/cpc.pt)")
    task, cpc = make_env(trainer.env), load_cpc(trainer.cpc)
    starts = np.stack([task.reset(seed=i)[0] for i in range(PROBE_STATES)])
    usable_embeddings(embed(cpc, starts), str(trainer.cpc))  # a collapsed encoder would pay a constant
    return dense_run(trainer, "embedding", embedding_distance_reward(task, cpc))


SCHEME = Scheme("embedding", families=ANY, colour="#ff7f0e", build=build)
