"""PPO runs under each reward scheme, evaluated on the original sparse task (paper Table A.4).

A run's reward scheme (``pcrl.rl.rewards``) decides its learners and the policy evaluated. A run
trains one or more stable-baselines3 PPO learners (the ``cluster`` scheme has two) in alternating
chunks of ``eval_every`` environment steps, whole rollouts split between the learners by their
shares (:func:`learner_steps`), so every scheme trains exactly ``timesteps``; it evaluates the
scheme's acting policy at step 0 and after each chunk: that is the learning curve. A run returns
everything it made, the policies as bytes
included, and writes nothing: where it ran (``pcrl.rl.backends``: worker processes here, or Ray tasks
on a cluster) cannot change what the stage writes.
"""

from __future__ import annotations

import io
import itertools
import json
import math
import os
import re
import signal
import time
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecEnvWrapper, VecMonitor, VecNormalize
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn
from tqdm.auto import tqdm

from pcrl.config import PpoConfig
from pcrl.envs import EnvConfig, kind_of, load_walker, start_bands, tracked_fields
from pcrl.envs.antmaze import batched_vec_env
from pcrl.envs.maze import Maze
from pcrl.errors import DataError, first_line
from pcrl.rl import rewards
from pcrl.rl.diagnostics import LEARN_KWARGS, record_diagnostics
from pcrl.rl.evaluation import evaluate
from pcrl.rl.ppo2 import PPO2
from pcrl.walker import Policy

RERUN = "re-run the cluster stage"
"""What a cluster table that does not fit the maze asks for."""
EVAL_SEED = 10_000
"""Evaluation episode i starts from ``reset(seed=EVAL_SEED + i)``: apart from training seeds."""
KILL_RUN = "PCRL_TEST_KILL_RUN"
"""Test hook: when this environment variable names a file that does not exist yet, the first run
to finish its first evaluation creates it and SIGKILLs its own process (a worker dying mid-run,
at a moment the code chooses). Never set it outside tests."""
MARK_RUN = "PCRL_TEST_MARK_RUN"
"""Test hook like :data:`KILL_RUN`, but the run only creates the file and runs on: a moment a test
can act on (e.g. press Ctrl-C), whichever backend runs it."""


@dataclass(frozen=True)
class Clusters:
    """The cluster of every free cell (from the cluster stage) and the goal's cluster."""

    cell_cluster: dict[tuple[int, int], int]
    goal_cluster: int

    @classmethod
    def read(cls, path: str | Path, maze: Maze) -> Clusters:
        """The cluster stage's ``clusters.json`` for ``maze``: a cluster for each of its free cells
        and no other, and the goal cell's cluster as ``goal_cluster``.

        Raises:
            DataError: one line naming the file and what does not fit.
        """
        try:
            data = json.loads(Path(path).read_text())
        except FileNotFoundError:
            raise DataError(f"{path}: file not found (run the cluster stage)") from None
        except (OSError, UnicodeDecodeError, ValueError, RecursionError) as err:  # RecursionError: nested too deep
            raise DataError(f"{path}: not a cluster table ({first_line(err)})") from None
        rows = data.get("cells") if isinstance(data, dict) else None
        goal = data.get("goal_cluster") if isinstance(data, dict) else None
        if not isinstance(rows, list) or not _is_int(goal):
            expected = '{"cells": [[row, col, cluster], ...], "goal_cluster": k}'
            raise DataError(f"{path}: not a cluster table (expected {expected})")
        table: dict[tuple[int, int], int] = {}
        for row in rows:
            if not (isinstance(row, list) and len(row) == 3 and all(map(_is_int, row))):
                raise DataError(f"{path}: a cell's entry {str(row)[:40]} is not [row, col, cluster] (whole numbers)")
            cell = (row[0], row[1])
            if cell in table:
                raise DataError(f"{path}: cell (row, col) {cell} is listed twice")
            if cell not in maze.index:
                raise DataError(f"{path}: cell (row, col) {cell} is no free cell of this maze ({RERUN})")
            table[cell] = row[2]
        missing = [cell for cell in maze.index if cell not in table]
        if missing:
            raise DataError(f"{path}: no cluster for cell (row, col) {missing[0]} of this maze ({RERUN})")
        if table[maze.goal] != goal:
            raise DataError(f"{path}: goal_cluster {goal} is not the goal cell's cluster ({table[maze.goal]})")
        return cls(table, goal)


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


@dataclass(frozen=True)
class RunSpec:
    """Everything one PPO run needs; picklable, so a worker process or a Ray task can run it."""

    env: EnvConfig
    ppo: PpoConfig
    scheme: str
    seed: int
    clusters: Clusters | None = None
    """The cluster table (the ``cluster`` scheme)."""
    cpc: Path | None = None
    """The CPC checkpoint (the ``embedding`` scheme)."""
    walker: Path | None = None
    """The train_walker stage's output folder (AntMaze: the frozen walker that executes actions)."""
    walks: Path | None = None
    """The collect stage's trajectories (a potential's range on a control env)."""
    progress_position: int = 0
    progress: bool = True


@dataclass
class RunResult:
    scheme: str
    seed: int
    curve: list[dict[str, Any]] = field(default_factory=list)
    """One row per evaluation: timesteps (all learners together) and the evaluation numbers."""
    learner_steps: dict[str, int] = field(default_factory=dict)
    """Environment steps each learner trained for (the ``cluster`` scheme's split)."""
    diagnostics: list[dict[str, Any]] = field(default_factory=list)
    """One row per PPO update of any learner: SB3's training diagnostics (``pcrl.rl.diagnostics``)."""
    policies: dict[str, bytes] = field(default_factory=dict)
    """Each learner's policy as a ``.zip`` archive (:func:`policy_bytes`), by learner name."""
    seconds: float = 0.0
    """Wall time of the run, training and evaluations (the one number that is not reproducible)."""

    @property
    def final(self) -> dict[str, Any]:
        return self.curve[-1]


class ProgressCallback(BaseCallback):
    """Advances a shared progress bar by the number of env steps taken."""

    def __init__(self, bar: tqdm) -> None:
        super().__init__()
        self.bar = bar

    def _on_step(self) -> bool:
        self.bar.update(self.training_env.num_envs)
        return True


class LinearDecay:
    """A learning rate falling linearly from ``initial`` over the ``budget`` environment steps one
    learner trains: the update after the rollout that starts at step ``s`` runs at
    ``initial * (1 - s / budget)``, so the first at ``initial`` and the last at ``initial / N`` of
    ``N`` rollouts. SB3's own schedules run on the progress of the current ``learn`` call (and reach
    0 at its last update), and a run calls ``learn`` once per evaluation interval;
    :class:`DecayCallback` keeps ``steps`` current."""

    def __init__(self, initial: float, budget: int) -> None:
        self.initial, self.budget, self.steps = initial, max(1, budget), 0

    def __call__(self, _progress_remaining: float) -> float:
        return self.initial * max(0.0, 1.0 - self.steps / self.budget)


class DecayCallback(BaseCallback):
    """Tells a :class:`LinearDecay` the step its learner's rollout starts at."""

    def __init__(self, schedule: LinearDecay) -> None:
        super().__init__()
        self.schedule = schedule

    def _on_rollout_start(self) -> None:
        self.schedule.steps = self.model.num_timesteps

    def _on_step(self) -> bool:
        return True


def learner_steps(run_steps: int, shares: Sequence[float], rollout: int) -> list[int]:
    """Each learner's steps once the run has trained ``run_steps`` (whole rollouts): the rollouts
    split by ``shares``, each learner's cumulative share rounded to whole rollouts, so that
    together they train exactly ``run_steps``.

    >>> learner_steps(10 * 128, [0.37, 0.63], 128)
    [512, 768]
    """
    rollouts = run_steps // rollout
    bounds = [0, *(math.floor(c * rollouts + 0.5) for c in itertools.accumulate(shares[:-1])), rollouts]
    return [(b - a) * rollout for a, b in itertools.pairwise(bounds)]


def dummy_vec_env(make: Callable[[], gym.Env], n_envs: int, seed: int) -> VecEnv:
    """SB3's ``DummyVecEnv`` of ``n_envs`` monitored copies, seeded ``seed + i``."""
    return make_vec_env(make, n_envs=n_envs, seed=seed, vec_env_cls=DummyVecEnv)


def walker_vec_env(walker: Policy) -> Callable[[Callable[[], gym.Env], int, int], VecEnv]:
    """AntMaze's vector env: one walker forward pass per low-level step for all envs together."""

    def build(make: Callable[[], gym.Env], n_envs: int, seed: int) -> VecEnv:
        venv = batched_vec_env([make() for _ in range(n_envs)], walker)
        venv.seed(seed)
        return VecMonitor(venv)

    return build


Input = Callable[[np.ndarray], np.ndarray]
"""Maps a batch of the env's observations to what the policy sees (``ppo.input``)."""


def policy_input(env: EnvConfig, cfg: PpoConfig) -> Input | None:
    """``ppo.input``: None for ``observation`` (as they are); for ``centred``, the observation less
    the kind's mean observation (GridWorld: :func:`pcrl.envs.gridworld.mean_observation`)."""
    if cfg.input == "observation":
        return None
    mean = kind_of(env).mean_observation(env).astype(np.float32)
    return lambda obs: np.asarray(obs, dtype=np.float32) - mean


class PolicyInput(VecEnvWrapper):
    """Every env's observation (and the final one of an ended episode, from which PPO bootstraps)
    becomes ``inputs(obs)``, of the same shape; rewards and episode ends unchanged. It sits after the
    reward wrappers, which see the env's own observations."""

    def __init__(self, venv: VecEnv, inputs: Input) -> None:
        shape = venv.observation_space.shape
        super().__init__(venv, observation_space=gym.spaces.Box(-np.inf, np.inf, shape, np.float32))
        self.inputs = inputs

    def reset(self) -> np.ndarray:
        return self.inputs(self.venv.reset())

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = self.inputs(infos[i]["terminal_observation"][None])[0]
        return self.inputs(obs), rewards, dones, infos


def build_ppo(
    make: Callable[[], gym.Env],
    cfg: PpoConfig,
    seed: int,
    wrap: Callable[[VecEnv], VecEnv] | None = None,
    vec_env: Callable[[Callable[[], gym.Env], int, int], VecEnv] = dummy_vec_env,
    inputs: Input | None = None,
) -> PPO:
    """PPO with Table A.4's hyper-parameters on ``cfg.n_envs`` copies of ``make()`` (stepped
    together by ``vec_env``), the batch passed through ``wrap`` (e.g. a reward-shaping wrapper),
    then ``inputs`` (:class:`PolicyInput`) and, if asked, reward normalisation; with PPO2's value
    loss under ``value_loss: ppo2``."""
    venv: VecEnv = vec_env(make, cfg.n_envs, seed)
    if wrap is not None:
        venv = wrap(venv)
    if inputs is not None:
        venv = PolicyInput(venv, inputs)
    if cfg.normalize_reward:
        venv = VecNormalize(venv, norm_obs=False, norm_reward=True, gamma=cfg.gamma)
    algorithm = PPO2 if cfg.value_loss == "ppo2" else PPO
    return algorithm(
        "MlpPolicy",
        venv,
        learning_rate=cfg.learning_rate,
        n_steps=cfg.n_steps,
        batch_size=cfg.batch_size,
        n_epochs=cfg.n_epochs,
        gamma=cfg.gamma,
        gae_lambda=cfg.gae_lambda,
        clip_range=cfg.clip_range,
        clip_range_vf=cfg.clip_range_vf,
        ent_coef=cfg.ent_coef,
        max_grad_norm=cfg.max_grad_norm,
        policy_kwargs={"net_arch": list(cfg.net_arch), "log_std_init": cfg.log_std_init},
        seed=seed,
        device="cpu",
        verbose=0,
    )


@dataclass
class RunTrainer:
    """:class:`pcrl.rl.rewards.Trainer` for one run: its params and inputs, and PPO learners built by
    :func:`build_ppo` (on AntMaze's batched walker env when the run has a walker)."""

    spec: RunSpec

    def __post_init__(self) -> None:
        self.env, self.ppo_config, self.seed = self.spec.env, self.spec.ppo, self.spec.seed
        self.clusters, self.cpc, self.walks = self.spec.clusters, self.spec.cpc, self.spec.walks
        self.walker = load_walker(self.spec.walker) if self.spec.walker is not None else None
        self.inputs = policy_input(self.env, self.ppo_config)

    def learner(self, make: Callable[[], gym.Env], seed: int, wrap: Callable[[VecEnv], VecEnv] | None = None) -> PPO:
        vec_env = walker_vec_env(self.walker) if self.walker is not None else dummy_vec_env
        return build_ppo(make, self.ppo_config, seed, wrap=wrap, vec_env=vec_env, inputs=self.inputs)

    def greedy(self, model: PPO) -> Callable[[np.ndarray], np.ndarray]:
        deterministic, inputs = self.ppo_config.eval_deterministic, self.inputs
        if inputs is None:
            return lambda obs: model.predict(obs, deterministic=deterministic)[0]
        return lambda obs: model.predict(inputs(obs), deterministic=deterministic)[0]


def train_run(spec: RunSpec) -> RunResult:
    """Trains and evaluates one (scheme, seed) run."""
    torch.set_num_threads(1)
    start = time.perf_counter()
    trainer = RunTrainer(spec)
    run = rewards.build(spec.scheme, trainer)
    learners, act, make_eval_env = run.learners, run.act, run.make_eval_env
    cfg = spec.ppo
    shares = [learner.share for learner in learners]
    result = RunResult(spec.scheme, spec.seed)

    walker = trainer.walker
    step_many = kind_of(spec.env).stepper(walker)

    def run_steps() -> int:
        return sum(int(learner.model.num_timesteps) for learner in learners)

    tracked, bands = tracked_fields(spec.env), start_bands(spec.env)

    def record() -> None:
        ev = evaluate(act, make_eval_env, cfg.eval_episodes, EVAL_SEED, step_many, tracked, bands)
        result.curve.append({"timesteps": run_steps(), **ev.as_dict()})
        bar.set_postfix(success=f"{ev.success_rate:.2f}")

    bar = tqdm(
        total=cfg.timesteps,
        desc=f"{spec.scheme} seed {spec.seed}",
        unit="step",
        position=spec.progress_position,
        disable=not spec.progress,
        leave=True,
    )
    callbacks: dict[str, BaseCallback] = {learner.name: ProgressCallback(bar) for learner in learners}
    for learner in learners:  # SB3's logger, one row per update into result.diagnostics
        run = f"{spec.scheme} seed {spec.seed}"
        dump = record_diagnostics(learner.model, learner.name, result.diagnostics, run_steps, run)
        callbacks[learner.name] = CallbackList([callbacks[learner.name], dump])
    if cfg.learning_rate_decay:
        budgets = learner_steps(cfg.timesteps, shares, cfg.rollout)
        for learner, budget in zip(learners, budgets, strict=True):
            schedule = LinearDecay(cfg.learning_rate, budget)
            learner.model.lr_schedule = schedule
            callbacks[learner.name] = CallbackList([callbacks[learner.name], DecayCallback(schedule)])
    record()
    _die_once_if_asked()
    for steps in cfg.eval_steps:
        for learner, target in zip(learners, learner_steps(steps, shares, cfg.rollout), strict=True):
            if target > learner.model.num_timesteps:  # whole rollouts: learn() trains exactly these
                learner.model.learn(
                    target - learner.model.num_timesteps,
                    callback=callbacks[learner.name],
                    reset_num_timesteps=False,
                    **LEARN_KWARGS,
                )
        record()
    bar.close()
    result.learner_steps = {learner.name: int(learner.model.num_timesteps) for learner in learners}
    result.policies = {learner.name: policy_bytes(learner.model) for learner in learners}
    result.seconds = time.perf_counter() - start
    return result


def _die_once_if_asked() -> None:
    for hook in (KILL_RUN, MARK_RUN):
        marker = os.environ.get(hook)
        if marker:
            try:
                with open(marker, "x"):
                    pass
            except FileExistsError:
                continue
            if hook == KILL_RUN:
                os.kill(os.getpid(), signal.SIGKILL)


WALL_CLOCK_FIELDS = ("start_time", "ep_info_buffer", "ep_success_buffer")
"""What SB3 stores about the clock (the start time; episode end times in the info buffers)."""
MEMORY_ADDRESS = re.compile(rb" at 0x[0-9a-f]+>")
"""SB3's ``data`` entry lists a class's members for reading, as reprs with memory addresses (which
change with every process); loading uses only the ``:serialized:`` field beside them."""
MACHINE_ENTRY = "system_info.txt"
"""SB3's record of the OS and library versions it saved on: left out, the archive is about the policy."""
ZIP_EPOCH = (1980, 1, 1, 0, 0, 0)


def policy_bytes(model: PPO) -> bytes:
    """``model.save`` as bytes that depend on the weights and settings only: without SB3's
    wall-clock fields, machine record and memory addresses, every entry dated ``ZIP_EPOCH``, so the
    same run gives the same file on any machine whose kernels are pinned (:mod:`pcrl.kernels`), and
    ``dvc.lock`` the same hash (docs/reproducibility.md, "Determinism"). ``PPO.load`` reads it as usual."""
    saved, archive = io.BytesIO(), io.BytesIO()
    model.save(saved, exclude=list(WALL_CLOCK_FIELDS))
    with zipfile.ZipFile(saved) as src, zipfile.ZipFile(archive, "w") as dst:
        for entry in src.infolist():
            if entry.filename != MACHINE_ENTRY:
                content = src.read(entry)
                if entry.filename == "data":
                    content = MEMORY_ADDRESS.sub(b">", content)
                fixed = zipfile.ZipInfo(entry.filename, date_time=ZIP_EPOCH)
                dst.writestr(fixed, content, compress_type=zipfile.ZIP_DEFLATED)
    return archive.getvalue()

