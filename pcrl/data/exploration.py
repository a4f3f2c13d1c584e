"""Random exploration with resets (paper §4.1): the trajectories CPC learns from.

Trajectory ``i`` is walked from its own seed (:func:`trajectory_seed`: the env's reset and the
action space's draws), so it depends on ``seed`` and ``i`` alone. Trajectories are walked in fixed
groups of ``lockstep``, each group's envs stepped together by the kind's stepper (AntMaze: one
walker pass and one simulator call per step for the whole group), and the groups are shared out
among ``workers`` processes: the data set is the same bytes whatever the number of workers.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

from pcrl.data.trajectories import TrajectoryWriter
from pcrl.envs.kind import StepMany, step_each
from pcrl.workers import worker_pool

GroundTruth = Callable[[dict[str, Any]], dict[str, Any]]


def trajectory_seed(seed: int, index: int) -> int:
    """Trajectory ``index``'s own seed, from the data set's ``seed``.

    >>> trajectory_seed(0, 1) == trajectory_seed(0, 1) != trajectory_seed(1, 0)
    True
    """
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


@dataclass
class Walk:
    """One trajectory's rows, in step order (``infos``: each row's step info, before the step)."""

    obs: list[np.ndarray]
    actions: list[Any]
    rewards: list[float]
    terminated: list[bool]
    truncated: list[bool]
    infos: list[dict[str, Any]]


def walk_group(
    envs: list[gym.Env],
    first: int,
    count: int,
    steps: int,
    seed: int,
    hold_steps: int,
    step_many: StepMany = step_each,
) -> list[Walk]:
    """Walks trajectories ``first … first + count − 1`` in lock step, trajectory ``first + j`` on
    ``envs[j]`` (``envs`` already prepared by ``step_many``), each random action held for
    ``hold_steps`` steps; a trajectory ends after ``steps`` steps or when its env terminates."""
    envs = envs[:count]
    obs, infos, actions = [], [], [None] * count
    for j, env in enumerate(envs):
        s = trajectory_seed(seed, first + j)
        env.action_space.seed(s)
        o, info = env.reset(seed=s)
        obs.append(o)
        infos.append(info)
    walks = [Walk([], [], [], [], [], []) for _ in envs]
    live = list(range(count))
    for t in range(steps):
        if t % hold_steps == 0:
            for j in live:
                actions[j] = envs[j].action_space.sample()
        results = step_many([envs[j] for j in live], np.stack([np.asarray(actions[j]) for j in live]))
        still = []
        for j, (next_obs, reward, terminated, truncated, next_info) in zip(live, results, strict=True):
            truncated = (truncated or t == steps - 1) and not terminated
            w = walks[j]
            w.obs.append(obs[j])
            w.actions.append(actions[j])
            w.rewards.append(float(reward))
            w.terminated.append(bool(terminated))
            w.truncated.append(bool(truncated))
            w.infos.append(infos[j])
            obs[j], infos[j] = next_obs, next_info
            if not (terminated or truncated):
                still.append(j)
        live = still
        if not live:
            break
    return walks


class _Explorer:
    """A process's envs for :func:`walk_group`, built once (the worker's initializer or in-process)."""

    current: _Explorer | None = None

    def __init__(
        self,
        make_env: Callable[[], gym.Env],
        stepper: Callable[[gym.Env], StepMany],
        lockstep: int,
        walk: dict[str, Any],
    ) -> None:
        self.envs = [make_env() for _ in range(lockstep)]
        self.step_many = stepper(self.envs[0])
        self.step_many.prepare(self.envs)
        self.walk = walk

    def __call__(self, group: tuple[int, int]) -> list[Walk]:
        first, count = group
        return walk_group(self.envs, first, count, step_many=self.step_many, **self.walk)


_WORKER: dict[str, Any] = {}


def _init_worker(*args: Any) -> None:
    """A worker keeps what builds its envs."""
    _WORKER["args"] = args


def _walk_in_worker(group: tuple[int, int]) -> list[Walk]:
    """Builds the worker's envs on its first group (an error there reaches the main process as
    the error it is), then walks the group."""
    if "explorer" not in _WORKER:
        _WORKER["explorer"] = _Explorer(*_WORKER["args"])
    return _WORKER["explorer"](group)


def _each_step(env: gym.Env) -> StepMany:
    return step_each


def random_exploration(
    env: gym.Env | Callable[[], gym.Env],
    writer: TrajectoryWriter,
    trajectories: int,
    steps: int,
    seed: int,
    ground_truth: GroundTruth,
    progress: bool = True,
    hold_steps: int = 1,
    lockstep: int = 1,
    workers: int = 1,
    stepper: Callable[[gym.Env], StepMany] = _each_step,
) -> int:
    """Writes ``trajectories`` episodes of uniformly random actions, each at most ``steps`` long,
    each action held for ``hold_steps`` steps (module doc: seeds, groups, workers).

    Args:
        env: an env (one trajectory at a time, in this process), or a picklable function making
            one (required for ``lockstep`` > 1 or ``workers`` > 1).
        writer: where the rows go, trajectory by trajectory in index order.
        trajectories, steps, seed, hold_steps: the data set.
        ground_truth: the row's truth fields from a step's info.
        progress: a tqdm bar over trajectories.
        lockstep: trajectories walked together (the groups' size; it may change the bytes of a
            kind whose stepper batches, so it is a setting of the data set).
        workers: processes walking groups at once (never changes the bytes).
        stepper: picklable; gives the kind's stepper for an env of the group
            (``Kind.stepper``); one step after another by default.

    Returns:
        The number of steps written.
    """
    if isinstance(env, gym.Env):
        if lockstep != 1 or workers != 1:
            raise ValueError("lockstep and workers need a function that makes the env, not an env")
        instance = env
        env = lambda: instance  # noqa: E731
    walk = {"steps": steps, "seed": seed, "hold_steps": hold_steps}
    groups = [(first, min(lockstep, trajectories - first)) for first in range(0, trajectories, lockstep)]
    in_process = workers == 1 or len(groups) == 1
    here = _Explorer(env, stepper, lockstep if in_process else 1, walk)  # a bad env or walker fails before any work
    walks_of = map(here, groups) if in_process else _from_workers(env, stepper, lockstep, walk, groups, workers)
    bar = tqdm(total=trajectories, desc="collect", unit="traj", disable=not progress)
    with bar:
        for first, walks in zip((g[0] for g in groups), walks_of):
            for j, w in enumerate(walks):
                rows = zip(w.obs, w.actions, w.rewards, w.terminated, w.truncated, w.infos, strict=True)
                for t, (*row, info) in enumerate(rows):
                    writer.add(first + j, t, *row, ground_truth(info))
            bar.update(len(walks))
    return writer.n_rows


def _from_workers(
    make_env: Callable[[], gym.Env],
    stepper: Callable[[gym.Env], StepMany],
    lockstep: int,
    walk: dict[str, Any],
    groups: list[tuple[int, int]],
    workers: int,
) -> Iterator[list[Walk]]:
    """Each group's walks, in group order, from ``workers`` processes (:mod:`pcrl.workers`)."""
    with worker_pool(min(workers, len(groups)), _init_worker, (make_env, stepper, lockstep, walk)) as pool:
        yield from pool.map(_walk_in_worker, groups)
