"""A direction-conditioned Ant walking policy, pre-trained once and frozen (paper Appendix A.1).

The paper's AntMaze agent does not learn to walk: "we pre-train a simple direction-conditioned
walking policy and learn to navigate". This module trains that policy with PPO on an open floor
and freezes it; :mod:`pcrl.envs.antmaze` executes a high-level direction with it.

## The simulator
:class:`AntSim` steps ``N`` ants of one MuJoCo model in one batched C call (``mujoco.batch``: the
same bytes as a loop of raw ``mujoco.mj_step`` over one ``MjData`` per ant), as Gymnasium's
``Ant-v5`` steps one: its ``ant.xml``, frame skip 5 so ``dt`` = 0.05 s, its reset noise
(qpos + U(±0.1), qvel + 0.1·N(0, 1)). Only the integrator is ours to choose (``walker.integrator``;
``ant.xml`` sets RK4). The walker trains on the same raw simulator the maze runs, so the dynamics
it was trained on and the ones it is used on are identical, and no Gymnasium env is nested.

## The state and the walker's observation
The *state* of an ant is ``qpos (15) ‖ qvel (14)`` — x, y included — what the maze observation
starts with (:data:`STATE_DIM` = 29). The walker sees a yaw-invariant view of it
(:func:`walker_features`, :data:`FEATURE_DIM` = 28):

| features | dim |
|---|---|
| torso height z | 1 |
| world "up" in the torso frame (roll/pitch, no yaw) | 3 |
| joint angles | 8 |
| torso linear velocity in the heading frame (rotated by −yaw) | 3 |
| torso angular velocity (MuJoCo's, already in the torso frame) | 3 |
| joint velocities | 8 |
| cos, sin of (commanded direction φ − torso yaw) | 2 |

x, y and the yaw itself are left out, so a walk in direction φ is the same problem at every
position and heading. Contact forces are left out (Ant-v4's default; Ant-v5's 78 contact-force
entries are mostly zero and noisy, and are not needed to walk on flat ground).

## Reward (per step, :class:`DirectionWalkEnv`)
``v_xy · (cos φ, sin φ) − ctrl_cost·‖a‖² + healthy_reward``, ``v_xy`` the torso's displacement over
the step / ``dt`` (PEARL's ant-dir reward without its contact cost).

## Episode end
Terminated when the ant falls (:func:`is_healthy`): the torso's z leaves ``healthy_z`` (0.2, 1.0),
Ant-v5's test, **or** the torso's up axis tilts past ``min_up`` (its world z component; 0 = lying
on its side). Ant-v5's z test alone misses a flipped ant, whose torso rests at z ≈ 0.27, so
training would never see flips as failures (the falls with and without the tilt test:
docs/design.md, AntMaze; :func:`switching_falls` counts them). Truncated after ``episode_steps``.
φ is redrawn uniformly in [−π, π) every ``command_every`` steps from ``self.np_random``: a
command held too briefly pays too little for starting to walk (docs/design.md).

>>> sim = AntSim(n=2)
>>> sim.reset(np.random.default_rng(0))
>>> walker_features(sim.state(), np.zeros(2)).shape
(2, 28)
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from copy import deepcopy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from pcrl.atomic import torch_save
from pcrl.config import WalkerSettings
from pcrl.errors import DataError, first_line

ANT_XML = Path(gym.__file__).parent / "envs" / "mujoco" / "assets" / "ant.xml"
"""Gymnasium's Ant model, the one ``Ant-v5`` loads."""
WALKER_FILE = "walker.pt"
"""The frozen walker inside the train_walker stage's output folder."""
FRAME_SKIP = 5
"""MuJoCo steps per env step, as in Ant-v5 (timestep 0.01 s, so dt = 0.05 s)."""
N_QPOS, N_QVEL, N_ACT = 15, 14, 8
STATE_DIM = N_QPOS + N_QVEL
FEATURE_DIM = 28

Policy = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""A walking policy: ``(state (N, ≥29), command (N,)) -> action (N, 8)``; the command is a world
angle in radians."""


# The simulator ---------------------------------------------------------------------------------
INTEGRATORS = ("rk4", "euler", "implicit", "implicitfast")
"""MuJoCo's integrators by their MJCF names: Ant-v5's ``ant.xml`` sets ``RK4``."""


class AntSim:
    """``n`` ants of one MuJoCo model, stepped together in C (Ant-v5's frame skip and reset).

    The ants are the simulations of one persistent ``mujoco.batch.Batch`` on one thread: a step
    writes every ant's controls and advances them all in one call, bit-identical to a loop of
    ``mj_step`` over one ``MjData`` per ant (``tests/test_walker.py`` checks it against that loop).
    ``ids`` (a step, a state read, a reset) restricts a call to some of the ants.

    Args:
        n: number of independent ants.
        xml: MJCF text; Gymnasium's ``ant.xml`` when None. Must keep the Ant's joint layout.
        frame_skip: ``mj_step`` calls per :meth:`step`.
        reset_noise: half-width of Ant-v5's uniform qpos noise (and scale of its qvel noise).
        integrator: one of :data:`INTEGRATORS`; None keeps the model's own (RK4 for ``ant.xml``).
    """

    def __init__(
        self,
        n: int,
        xml: str | None = None,
        frame_skip: int = FRAME_SKIP,
        reset_noise: float = 0.1,
        integrator: str | None = None,
    ) -> None:
        from mujoco import batch

        self.model = mujoco.MjModel.from_xml_string(xml if xml is not None else ANT_XML.read_text())
        if self.model.nq != N_QPOS or self.model.nu != N_ACT:
            raise ValueError(f"not an Ant model: nq={self.model.nq}, nu={self.model.nu}")
        if integrator is not None:
            if integrator not in INTEGRATORS:
                raise ValueError(f"integrator {integrator!r}: not one of {', '.join(INTEGRATORS)}")
            self.model.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
        self.batch = batch.Batch(self.model, n, nthread=1, persistent=True)
        self.qpos, self.qvel, self.ctrl = (self.batch.bind(name) for name in ("qpos", "qvel", "ctrl"))
        self.frame_skip, self.reset_noise = frame_skip, reset_noise
        self.init_qpos = self.model.qpos0.copy()
        self.dt = self.model.opt.timestep * frame_skip
        self._scratch = mujoco.MjData(self.model)

    @property
    def n(self) -> int:
        return self.batch.nsim

    def reset(self, rng: np.random.Generator, xy: np.ndarray | None = None, index: int | None = None) -> None:
        """Resets every ant (or only ``index``) with Ant-v5's noise, optionally placed at ``xy``.

        Args:
            rng: the noise source (per ant: the qpos noise, then the qvel noise).
            xy: ``(n, 2)`` (or ``(2,)`` with ``index``) torso positions added to the noisy qpos.
            index: reset only this ant.
        """
        ids = list(range(self.n)) if index is None else [index]
        xy = None if xy is None else np.asarray(xy, dtype=float).reshape(len(ids), 2)
        self.batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)
        for k, i in enumerate(ids):
            self.qpos[i] = self.init_qpos + rng.uniform(-self.reset_noise, self.reset_noise, N_QPOS)
            self.qvel[i] = self.reset_noise * rng.standard_normal(N_QVEL)
            if xy is not None:
                self.qpos[i, :2] += xy[k]
        self.batch.forward(ids)

    def step(self, action: np.ndarray, ids: Sequence[int] | None = None) -> None:
        """Applies ``action (len(ids), 8)`` (clipped to ±1) for ``frame_skip`` MuJoCo steps on the
        ants ``ids`` (every ant when None), in one call."""
        action = np.clip(action, -1.0, 1.0)
        if ids is None:
            self.ctrl[:] = action
        else:
            ids = list(ids)
            self.ctrl[ids] = action
        self.batch.step(ids, nstep=self.frame_skip)

    def state(self, ids: Sequence[int] | None = None) -> np.ndarray:
        """``(len(ids), 29)``: each ant's ``qpos ‖ qvel`` (every ant when ``ids`` is None)."""
        if ids is None:
            return np.concatenate([self.qpos, self.qvel], axis=1)
        ids = list(ids)
        return np.concatenate([self.qpos[ids], self.qvel[ids]], axis=1)

    def data(self, index: int) -> mujoco.MjData:
        """A copy of ant ``index``'s whole ``MjData`` (derived fields of its last call)."""
        return self.batch.get_data(index)

    def contact_forces(self, ids: Sequence[int] | None = None) -> np.ndarray:
        """``(len(ids), 6·(nbody−1))``: Ant-v5's clipped ``cfrc_ext`` of every body but the world.

        ``mj_step`` leaves ``cfrc_ext`` stale; like Gymnasium's MuJoCo envs, this runs
        ``mj_rnePostConstraint`` first (on a copy of each ant's data, which the batch keeps).
        """
        rows = []
        for i in range(self.n) if ids is None else ids:
            d = self.batch.get_data(int(i), self._scratch)
            mujoco.mj_rnePostConstraint(self.model, d)
            rows.append(np.clip(d.cfrc_ext[1:], -1.0, 1.0).ravel())
        return np.stack(rows)


def torso_yaw(state: np.ndarray) -> np.ndarray:
    """The heading of the torso's x axis in the world plane, ``(N,)`` radians, from ``(N, ≥7)``."""
    w, x, y, z = state[:, 3], state[:, 4], state[:, 5], state[:, 6]
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def up_z(state: np.ndarray) -> np.ndarray:
    """The world z component of the torso's up axis, ``(N,)``: 1 upright, 0 on its side, −1 on its back."""
    x, y = state[:, 4], state[:, 5]
    return 1 - 2 * (x * x + y * y)


def is_healthy(state: np.ndarray, healthy_z: tuple[float, float], min_up: float) -> np.ndarray:
    """Whether each ant ``(N, ≥7)`` stands: torso z within ``healthy_z`` and :func:`up_z` ≥ ``min_up``."""
    z = state[:, 2]
    return (healthy_z[0] <= z) & (z <= healthy_z[1]) & (up_z(state) >= min_up)


def walker_features(state: np.ndarray, command: np.ndarray) -> np.ndarray:
    """The walker's yaw-invariant observation (see the module doc) ``(N, 28)`` float32.

    Args:
        state: ``(N, ≥29)`` states, ``qpos ‖ qvel`` first (extra columns are ignored).
        command: ``(N,)`` commanded world directions, radians.
    """
    qpos, qvel = state[:, :N_QPOS], state[:, N_QPOS:STATE_DIM]
    w, x, y, z = qpos[:, 3], qpos[:, 4], qpos[:, 5], qpos[:, 6]
    up = np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=1)
    yaw = torso_yaw(state)
    c, s = np.cos(yaw), np.sin(yaw)
    vx, vy = qvel[:, 0], qvel[:, 1]
    v = np.stack([c * vx + s * vy, -s * vx + c * vy, qvel[:, 2]], axis=1)
    rel = np.asarray(command) - yaw
    return np.concatenate(
        [qpos[:, 2:3], up, qpos[:, 7:], v, qvel[:, 3:6], qvel[:, 6:], np.cos(rel)[:, None], np.sin(rel)[:, None]],
        axis=1,
    ).astype(np.float32)


# The training env ------------------------------------------------------------------------------
class DirectionWalkEnv(gym.Env):
    """Walk in a commanded direction on an open floor (Ant-v5's model, raw MuJoCo).

    Observation ``Box((28,))`` (:func:`walker_features`), action ``Box(-1, 1, (8,))``; reward,
    termination and commands as in the module doc. ``info["command"]`` is φ.

    Args:
        episode_steps: truncation length.
        command_every: steps between redraws of φ.
        ctrl_cost: weight of ``‖a‖²``.
        healthy_reward: paid every step the ant is healthy.
        healthy_z: the torso heights ``(low, high)`` that count as healthy.
        min_up: the least :func:`up_z` that counts as healthy.
        integrator: the simulator's (:class:`AntSim`).
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        episode_steps: int = 1000,
        command_every: int = 50,
        ctrl_cost: float = 0.5,
        healthy_reward: float = 1.0,
        healthy_z: tuple[float, float] = (0.2, 1.0),
        min_up: float = 0.0,
        integrator: str | None = None,
    ) -> None:
        self.integrator = integrator
        self.sim, self.index = AntSim(1, integrator=integrator), 0
        self.episode_steps, self.command_every = episode_steps, command_every
        self.ctrl_cost, self.healthy_reward, self.healthy_z = ctrl_cost, healthy_reward, healthy_z
        self.min_up = min_up
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (FEATURE_DIM,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (N_ACT,), np.float32)
        self.command, self.t = 0.0, 0

    def _obs(self) -> np.ndarray:
        return walker_features(self.sim.state([self.index]), np.array([self.command]))[0]

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.sim.reset(self.np_random, index=self.index)
        self.command, self.t = float(self.np_random.uniform(-math.pi, math.pi)), 0
        return self._obs(), {"command": self.command}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        action, before = self.begin(action)
        self.sim.step(action[None], [self.index])
        return self.finish(action, before)

    def begin(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Before the simulator steps: the clipped action and the torso's xy."""
        return np.clip(np.asarray(action, dtype=float), -1.0, 1.0), self.sim.qpos[self.index, :2].copy()

    def finish(self, action: np.ndarray, before: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """After the simulator stepped: Gymnasium's step return."""
        v = (self.sim.qpos[self.index, :2] - before) / self.sim.dt
        forward = float(v[0] * math.cos(self.command) + v[1] * math.sin(self.command))
        healthy = bool(is_healthy(self.sim.state([self.index]), self.healthy_z, self.min_up)[0])
        reward = forward - self.ctrl_cost * float(action @ action) + (self.healthy_reward if healthy else 0.0)
        self.t += 1
        info = {"command": self.command, "forward_velocity": forward}
        if self.t % self.command_every == 0:
            self.command = float(self.np_random.uniform(-math.pi, math.pi))
        return self._obs(), reward, not healthy, self.t >= self.episode_steps and healthy, info


# Training --------------------------------------------------------------------------------------
def walk_vec_env(envs: list[DirectionWalkEnv]) -> Any:
    """An SB3 ``DummyVecEnv`` over ``envs`` whose ants share one :class:`AntSim`, stepped in one
    call; each env keeps its own RNG, so training is the same bytes as on separate simulators.
    It auto-resets like ``DummyVecEnv`` (``terminal_observation``, ``TimeLimit.truncated``)."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    sim = AntSim(len(envs), integrator=envs[0].integrator)
    for i, env in enumerate(envs):
        env.sim, env.index = sim, i

    class BatchedWalk(DummyVecEnv):
        def step_wait(self) -> Any:
            begun = [env.begin(a) for env, a in zip(envs, self.actions, strict=True)]
            sim.step(np.stack([a for a, _ in begun]))
            for i, (env, (action, before)) in enumerate(zip(envs, begun, strict=True)):
                obs, rew, terminated, truncated, info = env.finish(action, before)
                self.buf_rews[i], self.buf_dones[i], self.buf_infos[i] = rew, terminated or truncated, info
                info["TimeLimit.truncated"] = truncated and not terminated
                if self.buf_dones[i]:
                    info["terminal_observation"] = obs
                    obs, self.reset_infos[i] = env.reset()
                self._save_obs(i, obs)
            return self._obs_from_buf(), np.copy(self.buf_rews), np.copy(self.buf_dones), deepcopy(self.buf_infos)

    return BatchedWalk([lambda e=e: e for e in envs])


def train_walker(
    cfg: WalkerSettings, progress_bar: bool = False, callback: Callable[[Any, Any], None] | None = None
) -> tuple[Any, Any]:
    """Trains the direction-conditioned walker with PPO; deterministic for ``cfg.seed``.

    Args:
        cfg: all hyperparameters (``envs.<env>.walker`` of ``params.yaml``).
        progress_bar: SB3's tqdm progress bar.
        callback: called as ``callback(model, vecnormalize)`` after every rollout/update cycle
            (e.g. to save checkpoints); it must not draw from the training RNGs.

    Returns:
        ``(model, vecnormalize)``: the SB3 ``PPO`` and its ``VecNormalize`` (whose ``obs_rms`` is
        what :func:`save_walker` keeps).
    """
    from stable_baselines3 import PPO
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize
    from torch import nn

    set_random_seed(cfg.seed)

    def make() -> gym.Env:
        return DirectionWalkEnv(
            cfg.episode_steps,
            cfg.command_every,
            cfg.ctrl_cost,
            cfg.healthy_reward,
            cfg.healthy_z,
            cfg.min_up,
            cfg.integrator,
        )

    venv = VecNormalize(
        VecMonitor(walk_vec_env([make() for _ in range(cfg.n_envs)])),
        norm_obs=cfg.norm_obs,
        norm_reward=cfg.norm_reward,
        clip_obs=cfg.clip_obs,
        gamma=cfg.gamma,
    )
    venv.seed(cfg.seed)
    model = PPO(
        "MlpPolicy",
        venv,
        learning_rate=cfg.learning_rate,
        n_steps=cfg.n_steps,
        batch_size=cfg.batch_size,
        n_epochs=cfg.n_epochs,
        gamma=cfg.gamma,
        gae_lambda=cfg.gae_lambda,
        clip_range=cfg.clip_range,
        ent_coef=cfg.ent_coef,
        max_grad_norm=cfg.max_grad_norm,
        policy_kwargs={
            "net_arch": {"pi": list(cfg.net_arch), "vf": list(cfg.net_arch)},
            "activation_fn": nn.Tanh,
            "log_std_init": cfg.log_std_init,
        },
        seed=cfg.seed,
        device="cpu",
        verbose=0,
    )
    model.learn(
        cfg.timesteps, progress_bar=progress_bar, callback=_rollout_callback(callback, venv) if callback else None
    )
    return model, venv


def _rollout_callback(callback: Callable[[Any, Any], None], venv: Any) -> Any:
    """An SB3 callback calling ``callback(model, venv)`` before each rollout."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Each(BaseCallback):
        def _on_step(self) -> bool:
            return True

        def _on_rollout_start(self) -> None:
            callback(self.model, venv)

    return Each()


# Saving and the frozen walker ------------------------------------------------------------------
def save_walker(path: str | Path, model: Any, vecnormalize: Any, meta: dict[str, Any] | None = None) -> None:
    """Writes the actor's weights and the obs-normalisation statistics to one ``.pt`` file.

    Args:
        path: the file; written atomically (a temp file renamed into place).
        model: the trained SB3 ``PPO``.
        vecnormalize: its ``VecNormalize`` (or None if obs were not normalised).
        meta: extra JSON-able facts to keep (config, wall time, quality).
    """
    import torch
    from torch import nn

    policy = model.policy
    layers = [m for m in policy.mlp_extractor.policy_net if isinstance(m, nn.Linear)] + [policy.action_net]
    norm = vecnormalize is not None and vecnormalize.norm_obs
    blob = {
        "format": "pcrl-walker-1",
        "weights": [layer.weight.detach().clone() for layer in layers],
        "biases": [layer.bias.detach().clone() for layer in layers],
        "obs_mean": torch.as_tensor(vecnormalize.obs_rms.mean if norm else np.zeros(FEATURE_DIM)),
        "obs_var": torch.as_tensor(vecnormalize.obs_rms.var if norm else np.ones(FEATURE_DIM)),
        "clip_obs": float(vecnormalize.clip_obs) if norm else float("inf"),
        "epsilon": float(vecnormalize.epsilon) if norm else 0.0,
        "meta": meta or {},
    }
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    torch_save(blob, tmp)
    os.replace(tmp, path)


class FrozenWalker:
    """The saved walker as a batched, deterministic numpy policy (tanh MLP, mean action).

    Plain float64 numpy matrix products: for the small batches of a few envs they are several
    times cheaper than torch's per-call overhead, and need no inference mode or thread setting.

    Args:
        path: a file written by :func:`save_walker`.

    Attributes:
        integrator: the one it was trained with (its metadata's ``walker.integrator``; None: the
            model's own, RK4), which the maze then simulates with.

    Raises:
        DataError: the file is missing, truncated or not a walker; the message names it.
    """

    def __init__(self, path: str | Path) -> None:
        import torch

        path = Path(path)
        if not path.is_file():
            raise DataError(f"{path}: walker file not found (train it first)")
        try:
            blob = torch.load(path, map_location="cpu", weights_only=True)
            if not isinstance(blob, dict) or blob.get("format") != "pcrl-walker-1":
                raise ValueError("not a pcrl walker file")
            self.weights = [w.double().numpy().T.copy() for w in blob["weights"]]  # (in, out)
            self.biases = [b.double().numpy() for b in blob["biases"]]
            self.obs_mean = torch.as_tensor(blob["obs_mean"]).double().numpy()
            self.obs_std = np.sqrt(torch.as_tensor(blob["obs_var"]).double().numpy() + blob["epsilon"])
            self.clip_obs = float(blob["clip_obs"])
            self.meta: dict[str, Any] = dict(blob.get("meta", {}))
            settings = self.meta.get("walker", {})
            self.integrator: str | None = settings.get("integrator") if isinstance(settings, dict) else None
            if self.integrator is not None and self.integrator not in INTEGRATORS:
                raise ValueError(f"trained with integrator {self.integrator!r}, not one of {', '.join(INTEGRATORS)}")
            shapes, bias_shapes = [w.shape for w in self.weights], [b.shape for b in self.biases]
            sizes = [FEATURE_DIM, *(s[-1] for s in shapes[:-1]), N_ACT]  # each layer's inputs, then the actions
            if shapes != list(zip(sizes, sizes[1:])) or bias_shapes != [(n,) for n in sizes[1:]]:
                raise ValueError(f"layer shapes {shapes}, bias shapes {bias_shapes}")
            if self.obs_mean.shape != (FEATURE_DIM,) or self.obs_std.shape != (FEATURE_DIM,):
                raise ValueError(f"obs statistics of shapes {self.obs_mean.shape}, {self.obs_std.shape}")
            numbers = [*self.weights, *self.biases, self.obs_mean, self.obs_std]
            if not all(np.isfinite(a).all() for a in numbers) or not (self.obs_std > 0).all() or not self.clip_obs > 0:
                raise ValueError("weights or obs statistics not finite, or a std or clip_obs not above 0")
        except Exception as err:  # torch raises many types for a damaged zip/pickle
            raise DataError(f"{path}: damaged walker file ({type(err).__name__}: {first_line(err, 120)})") from err

    def act(self, obs_batch: np.ndarray, command_batch: np.ndarray) -> np.ndarray:
        """One forward pass for a batch of ants.

        Args:
            obs_batch: ``(N, ≥29)`` states, ``qpos ‖ qvel`` first (an AntMaze observation works).
            command_batch: ``(N,)`` world directions in radians.

        Returns:
            ``(N, 8)`` actions in [−1, 1].
        """
        h = walker_features(np.asarray(obs_batch, dtype=float), command_batch).astype(float)
        h = np.clip((h - self.obs_mean) / self.obs_std, -self.clip_obs, self.clip_obs)
        for w, b in zip(self.weights[:-1], self.biases[:-1], strict=True):
            h = np.tanh(h @ w + b)
        return np.clip(h @ self.weights[-1] + self.biases[-1], -1.0, 1.0)

    __call__ = act


# Quality ---------------------------------------------------------------------------------------
@dataclass
class Trajectory:
    """A rollout of ants each holding one command: what :func:`trajectory_quality` measures.

    Attributes:
        xy: ``(N, T+1, 2)`` torso positions (after a fall, the ant is reset where it fell).
        command: ``(N,)`` the commanded direction, radians.
        fell: ``(N, T)`` True on the steps the ant became unhealthy (its displacement is dropped).
        dt: seconds per step.
    """

    xy: np.ndarray
    command: np.ndarray
    fell: np.ndarray
    dt: float
    extra: dict[str, Any] = field(default_factory=dict)


def rollout_directions(
    policy: Policy,
    directions: int = 8,
    steps: int = 1000,
    seed: int = 0,
    healthy_z: tuple[float, float] = (0.2, 1.0),
    min_up: float = 0.0,
    integrator: str | None = None,
) -> Trajectory:
    """Runs ``directions`` ants on an open floor, ant k commanded to ``2πk/directions`` throughout.

    An ant that falls (:func:`is_healthy`) counts a fall and is reset (Ant-v5 noise) where it is.
    """
    rng = np.random.default_rng(seed)
    sim = AntSim(directions, integrator=integrator)
    sim.reset(rng)
    command = 2 * np.pi * np.arange(directions) / directions
    xy = np.empty((directions, steps + 1, 2))
    fell = np.zeros((directions, steps), dtype=bool)
    xy[:, 0] = sim.state()[:, :2]
    for t in range(steps):
        sim.step(policy(sim.state(), command))
        state = sim.state()
        xy[:, t + 1] = state[:, :2]
        for i in np.flatnonzero(~is_healthy(state, healthy_z, min_up)):
            fell[i, t] = True
            sim.reset(rng, xy=state[i, :2], index=int(i))
    return Trajectory(xy, command, fell, sim.dt)


def trajectory_quality(traj: Trajectory, window: int = 20) -> dict[str, Any]:
    """Speed along the command, heading error and falls of a :class:`Trajectory`.

    Args:
        traj: the rollout.
        window: steps per displacement used for the heading error (one step's displacement
            wobbles with the gait); windows containing a fall are skipped.

    Returns:
        ``{"speed": m/s, "heading_error_deg": mean |angle(displacement) − command|,
        "falls_per_1000": …, "per_direction": [{"direction_deg", "speed", "heading_error_deg",
        "falls_per_1000"}, …]}``; the top-level values are means over directions.

    >>> t = np.arange(101)[:, None] * 0.05
    >>> xy = np.stack([np.hstack([t * 0.5, 0 * t]), np.hstack([0 * t, t])])  # 0.5 m/s along x, 1 m/s along y
    >>> q = trajectory_quality(Trajectory(xy, np.array([0.0, np.pi / 4]), np.zeros((2, 100), bool), 0.05))
    >>> [(round(d["speed"], 3), round(d["heading_error_deg"], 1)) for d in q["per_direction"]]
    [(0.5, 0.0), (0.707, 45.0)]
    """
    n, steps = traj.fell.shape
    rows = []
    for i in range(n):
        u = np.array([math.cos(traj.command[i]), math.sin(traj.command[i])])
        d = np.diff(traj.xy[i], axis=0)
        ok = ~traj.fell[i]
        speed = float((d[ok] @ u).sum() / max(ok.sum(), 1) / traj.dt)
        errors = []
        for s in range(0, steps - window + 1, window):
            if traj.fell[i, s : s + window].any():
                continue
            disp = d[s : s + window].sum(axis=0)
            if np.hypot(*disp) < 1e-9:
                errors.append(180.0)  # not moving: no heading, count as worst
                continue
            diff = math.atan2(disp[1], disp[0]) - traj.command[i]
            errors.append(abs(math.degrees(math.atan2(math.sin(diff), math.cos(diff)))))
        rows.append(
            {
                "direction_deg": float(np.degrees(traj.command[i])),
                "speed": speed,
                "heading_error_deg": float(np.mean(errors)) if errors else 180.0,
                "falls_per_1000": 1000.0 * float(traj.fell[i].sum()) / steps,
            }
        )
    return {
        "speed": float(np.mean([r["speed"] for r in rows])),
        "heading_error_deg": float(np.mean([r["heading_error_deg"] for r in rows])),
        "falls_per_1000": float(np.mean([r["falls_per_1000"] for r in rows])),
        "per_direction": rows,
    }


def switching_falls(
    policy: Policy,
    ants: int = 8,
    steps: int = 1000,
    command_every: int = 10,
    seed: int = 0,
    min_up: float = 0.0,
    integrator: str | None = None,
) -> float:
    """Falls per 1000 steps when each ant's command is redrawn uniformly every ``command_every`` steps.

    What a walker meets under a high-level policy that changes direction often (random exploration
    in the maze); a fallen ant counts once and is reset where it is.
    """
    rng = np.random.default_rng(seed)
    sim = AntSim(ants, integrator=integrator)
    sim.reset(rng)
    falls = 0
    for t in range(steps):
        if t % command_every == 0:
            command = rng.uniform(-np.pi, np.pi, ants)
        sim.step(policy(sim.state(), command))
        state = sim.state()
        for i in np.flatnonzero(~is_healthy(state, (0.2, 1.0), min_up)):
            falls += 1
            sim.reset(rng, xy=state[i, :2], index=int(i))
    return 1000.0 * falls / (ants * steps)


def walker_quality(
    policy: Policy,
    directions: int = 8,
    steps: int = 1000,
    seed: int = 0,
    window: int = 20,
    switch_every: int | None = 10,
    min_up: float = 0.0,
    integrator: str | None = None,
) -> dict[str, Any]:
    """How well a policy walks: any :data:`Policy` works (a scripted one, a :class:`FrozenWalker`).

    Args:
        policy: the walker.
        directions: ants, one per direction ``2πk/directions``, each holding it for ``steps``.
        steps: Ant steps (0.05 s) per rollout.
        seed: reset noise.
        window: steps per displacement for the heading error.
        switch_every: also measure :func:`switching_falls` with commands redrawn this often
            (``switching_falls_per_1000``); None skips it.
        min_up: the tilt that counts as a fall (:func:`is_healthy`).
        integrator: the simulator's (:class:`AntSim`); the walker's own.

    Returns:
        :func:`trajectory_quality`'s dict of :func:`rollout_directions`, plus
        ``switching_falls_per_1000``.
    """
    traj = rollout_directions(policy, directions, steps, seed, min_up=min_up, integrator=integrator)
    quality = trajectory_quality(traj, window)
    if switch_every is not None:
        quality["switching_falls_per_1000"] = switching_falls(
            policy, directions, steps, switch_every, seed, min_up, integrator
        )
    return quality
