"""``potential``: the sparse reward plus potential-based shaping from the learned distance to the goal.

Shaping (Ng, Harada & Russell 1999) adds ``F = γ Φ(s') − Φ(s)`` to the task's reward on every
step, with γ PPO's own ``gamma``; it leaves the optimal policy unchanged, and the agent is paid at
once for every step that brings it closer to the goal. Here

    Φ(s) = ppo.potential_scale · (1 − d(s) / D)        (d ≤ D),

``d`` a distance to the goal and ``D`` its largest value over the states the env visits
(:func:`reference_states`: a maze's every free cell; a control env's collected walks and the
starts of :data:`PROBE_STATES` episodes): Φ is the scale at the goal and falls linearly to 0 at
the farthest state the walks reached. ``potential`` takes ``d`` from the CPC embedding every later
stage sees (``‖g(s) − g(s_g)‖``, the geodesic head where the env has one); ``oracle``
(:mod:`pcrl.rl.rewards.oracle`) from the task's true distance, the ceiling.

**Why the walks.** A control env's walks are the random exploration every learned distance is
trained on, so over them Φ spans its whole range. ``D`` from a few start states alone was too
small wherever an episode moves away from its start: every state a HalfCheetah visits is farther
in raw distance than any start, so Φ was 0 on all of them and ``raw_potential`` was the sparse
reward. A maze lists its states, so its ``D`` is exact and no state lies beyond it.

**Beyond D** (a state farther than any walk went, e.g. a cheetah running faster than a random one
ever does) Φ = ``scale · (D / d − 1)``: it keeps falling, with the slope it had at ``D``, towards
``−scale``, so the shaping still points to the goal there and stays bounded.

**Why Φ ≥ 0 where the walks went.** With Φ = −d (≤ 0) and γ < 1, a step that stays put (a move
into a wall) would pay ``(1 − γ)|Φ| > 0``, and an agent can learn to stand still far from the goal.
With Φ ≥ 0 staying put pays ``(γ − 1) Φ ≤ 0``: no shaping reward for standing still. Only beyond
every walk can Φ be negative, and standing still there earns less than ``(1 − γ) · scale``.

**Episode ends** (:class:`PotentialShaping`), so that the guarantee holds exactly:

- *termination*: the final state is absorbing and its Φ a constant: the goal's, ``potential_scale``,
  when the episode reached the goal (``info["is_success"]``), 0 otherwise. The shaped discounted
  return of a terminated episode is then ``(1 + γ · scale) · R_sparse − Φ(s_0)``: a positive
  multiple of the sparse return less a constant of the start, so every policy ranks as before;
- *truncation* (the time limit) is no end of the task: the shaping uses Φ of the real last state
  (SB3's ``terminal_observation``), and PPO bootstraps its value from the same state;
- *auto-reset*: SB3's VecEnv has already reset an ended env when the step returns; Φ(s') comes from
  ``terminal_observation``, and the next step's Φ(s) from the first state of the new episode.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from pcrl.data.trajectories import read_parquet
from pcrl.envs import make_env
from pcrl.errors import DataError
from pcrl.representation.cpc import embed, load_cpc, usable_embeddings
from pcrl.representation.frozen import fastest_embedding
from pcrl.rl.rewards import ANY, Learner, Scheme, SchemeRun, Trainer
from pcrl.rl.rewards.embedding import PROBE_STATES, GoalEmbeddings

Distance = Callable[[np.ndarray], np.ndarray]
"""Maps a batch of observations ``(N, ...)`` to their distances to the goal ``(N,)``."""


def linear_potential(distance: Distance, largest: float, scale: float) -> Distance:
    """Φ = ``scale · (1 − d / largest)`` up to ``largest``, ``scale · (largest / d − 1)`` beyond:
    ``scale`` at the goal, 0 at ``largest``, and past it still falling, with the same slope at
    ``largest``, towards ``−scale`` (module doc).

    >>> phi = linear_potential(lambda s: s[:, 0], largest=4.0, scale=10.0)
    >>> phi(np.array([[0.0], [1.0], [4.0], [8.0], [40.0]])).tolist()
    [10.0, 7.5, 0.0, -5.0, -9.0]
    """
    if not largest > 0:
        raise DataError(f"the distance to the goal is {largest} at every reference state: no potential to shape with")

    def potential(obs: np.ndarray) -> np.ndarray:
        ratio = np.asarray(distance(obs), dtype=np.float64) / largest
        return scale * np.where(ratio <= 1.0, 1.0 - ratio, 1.0 / np.maximum(ratio, 1.0) - 1.0)

    return potential


class PotentialShaping(VecEnvWrapper):
    """Adds ``γ Φ(s') − Φ(s)`` to every env's reward, Φ of the whole batch in one call; episode
    ends as the module doc says (``goal_potential`` for a terminated episode that reached the goal,
    0 for another terminated one). The task's reward stays in ``info["sparse_reward"]``.

    >>> from stable_baselines3.common.vec_env import DummyVecEnv
    >>> from pcrl.envs.maze import Maze
    >>> from pcrl.envs.gridworld import GridWorld
    >>> maze = Maze.parse("#####\\n#..G#\\n#####")
    >>> venv = DummyVecEnv([lambda: GridWorld(maze, spawn_cells=[(1, 1)])])
    >>> phi = lambda obs: 10.0 - 2 * GridWorld(maze).goal_distance(obs)  # 6 at the start, 8 next to the goal
    >>> shaped = PotentialShaping(venv, phi, gamma=0.875, goal_potential=10.0)
    >>> _ = shaped.reset()
    >>> [float(shaped.step(np.array([a]))[1][0]) for a in (3, 1, 1)]  # into the wall, closer, the goal
    [-0.75, 1.0, 1.75]
    """

    def __init__(self, venv: VecEnv, potential: Distance, gamma: float, goal_potential: float) -> None:
        super().__init__(venv)
        self.potential, self.gamma, self.goal_potential = potential, gamma, goal_potential
        self.phi: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        self.phi = np.asarray(self.potential(obs), dtype=np.float64)
        return obs

    def step_wait(self) -> VecEnvStepReturn:
        if self.phi is None:
            raise RuntimeError("PotentialShaping: call reset() before step()")
        obs, rewards, dones, infos = self.venv.step_wait()
        ended = np.flatnonzero(dones)
        finals = np.stack([infos[i]["terminal_observation"] for i in ended]) if len(ended) else obs[:0]
        phi = np.asarray(self.potential(np.concatenate([obs, finals])), dtype=np.float64)
        phi_next, phi_final = phi[: len(obs)].copy(), phi[len(obs) :]
        phi_now = phi_next.copy()  # Φ(s) of the next step: the new episode's first state where one began
        for i, final in zip(ended, phi_final, strict=True):
            truncated = bool(infos[i].get("TimeLimit.truncated", False))
            phi_next[i] = final if truncated else (self.goal_potential if infos[i].get("is_success") else 0.0)
        shaped = rewards + self.gamma * phi_next - self.phi
        for info, r in zip(infos, rewards.tolist()):
            info["sparse_reward"] = r
        self.phi = phi_now
        return obs, shaped.astype(np.float32), dones, infos


CHUNK = 65_536
"""States whose distance is computed at once when measuring ``D``."""


def start_states(env) -> np.ndarray:
    """The first states of :data:`PROBE_STATES` episodes."""
    return np.stack([env.reset(seed=i)[0] for i in range(PROBE_STATES)])


def reference_states(env, walks: Path | None) -> np.ndarray:
    """The states ``D`` is the largest distance over: a maze's every free cell (``every_state``),
    else every state of the collected ``walks`` and the starts of :data:`PROBE_STATES` episodes.

    Raises:
        DataError: an env that cannot list its states and no walks (or a damaged walks file).
    """
    if hasattr(env, "every_state"):
        return env.every_state()
    if walks is None:
        raise DataError("a potential on an env that cannot list its states needs the collected walks (--walks)")
    return np.concatenate([read_parquet(walks).obs, start_states(env)])


def largest_distance(distance: Distance, states: np.ndarray) -> float:
    """``max d(s)`` over ``states``, :data:`CHUNK` at a time."""
    return max(float(np.max(distance(states[i : i + CHUNK]))) for i in range(0, len(states), CHUNK))


def env_potential(distance: Distance, task, walks: Path | None, scale: float) -> Distance:
    """Φ from ``distance`` with ``D`` its largest value over the env's :func:`reference_states`."""
    return linear_potential(distance, largest_distance(distance, reference_states(task, walks)), scale)


def potential_run(trainer: Trainer, name: str, distance: Distance, task) -> SchemeRun:
    """One learner on the sparse reward shaped by Φ from ``distance`` (module doc), evaluated on the
    sparse task."""
    cfg, walker, ppo = trainer.env, trainer.walker, trainer.ppo_config
    potential = env_potential(distance, task, trainer.walks, ppo.potential_scale)

    def wrap(venv: VecEnv) -> VecEnv:
        return PotentialShaping(venv, potential, ppo.gamma, ppo.potential_scale)

    model = trainer.learner(lambda: make_env(cfg, walker), trainer.seed, wrap=wrap)
    act = trainer.greedy(model)
    return SchemeRun([Learner(name, model, 1.0)], lambda obs, infos: act(obs), lambda: make_env(cfg, walker))


def embedding_distance(task, cpc) -> Distance:
    """``min_g ‖g_enc(s) − g_enc(s_g)‖`` over the goal states of each observation's episode."""
    embed_fn = fastest_embedding(cpc)
    goals = GoalEmbeddings(task, embed_fn)

    def distance(obs: np.ndarray) -> np.ndarray:
        z_goal, z = goals(obs), embed_fn(obs)
        return np.sqrt(np.square(z[:, None] - z_goal).sum(axis=-1)).min(axis=1)

    return distance


def build(trainer: Trainer) -> SchemeRun:
    if trainer.cpc is None:
        raise DataError("the potential scheme needs the train_cpc stage's output (models/<env>/cpc.pt)")
    task, cpc = make_env(trainer.env), load_cpc(trainer.cpc)
    probe = task.every_state() if hasattr(task, "every_state") else start_states(task)
    usable_embeddings(embed(cpc, probe), str(trainer.cpc))  # a collapsed encoder: no potential
    return potential_run(trainer, "potential", embedding_distance(task, cpc), task)


SCHEME = Scheme("potential", families=ANY, colour="#d62728", build=build)
