"""A potential's range (pcrl.rl.rewards.potential): on every shipped control env, Φ from each
distance the potential schemes read varies over the states a random policy visits and over those
of policies that hold one action (they go where random walks do not: a pendulum spun at full
torque, a cheetah pushing one way), with ``D`` from the env's collected walks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import shipped_params

from pcrl.data.exploration import random_exploration
from pcrl.data.trajectories import write_trajectories
from pcrl.envs import KINDS, ground_truth, kind_of, make_env, step_schema
from pcrl.errors import DataError
from pcrl.params import Params
from pcrl.rl.rewards.potential import env_potential, linear_potential, reference_states
from pcrl.rl.rewards.raw_potential import raw_distance

SCALE = 10.0
WALKS, WALK_STEPS = 6, 120
"""A small collection, as the collect stage walks (each kind's exploration settings)."""
EPISODE_STEPS = 150


def control_envs() -> list[str]:
    """One shipped env per control kind."""
    params = Params.model_validate(shipped_params())
    seen: dict[str, str] = {}
    for name, cfg in params.envs.items():
        if KINDS[cfg.kind].family == "control":
            seen.setdefault(cfg.kind, name)
    return sorted(seen.values())


def stand_in_walker(state: np.ndarray, command: np.ndarray) -> np.ndarray:
    """Deterministic joint targets in place of AntMaze's trained walker (enough to move the ant)."""
    return np.tanh(state[:, 7:15] + np.cos(command)[:, None])


def env_config(name: str):
    return Params.model_validate(shipped_params()).envs[name]


def walker_of(cfg):
    return stand_in_walker if kind_of(cfg).needs_walker else None


def collect_walks(cfg, folder: Path) -> Path:
    walker = walker_of(cfg)
    explore = kind_of(cfg).explore_overrides(cfg)
    env = make_env(cfg, walker, max_steps=WALK_STEPS, goal_terminates=False, **explore)
    parquet = folder / "walks.parquet"
    with write_trajectories(parquet, folder / "walks.mcap", step_schema(cfg), {"env": "test"}) as writer:
        random_exploration(env, writer, WALKS, WALK_STEPS, cfg.seed, ground_truth(cfg), progress=False)
    return parquet


def rollout(env, act, seed: int) -> np.ndarray:
    obs, _ = env.reset(seed=seed)
    states = [obs]
    for t in range(EPISODE_STEPS):
        obs, _, terminated, truncated, _ = env.step(act(t))
        states.append(obs)
        if terminated or truncated:
            break
    return np.array(states)


def behaviours(env) -> dict[str, object]:
    """A random policy and policies that hold one action."""
    space = env.action_space
    space.seed(123)
    out: dict[str, object] = {"random": lambda t: space.sample()}
    if hasattr(space, "n"):
        out |= {f"hold {a}": (lambda t, a=a: a) for a in range(space.n)}
    else:
        out |= {"hold high": lambda t: space.high.copy(), "hold low": lambda t: space.low.copy()}
    return out


def distances(cfg, task) -> dict[str, object]:
    """The distances of the potential schemes that read no learned model, as their modules take them."""
    found = {"oracle": task.goal_distance}
    if "raw_potential" in cfg.ppo.schemes:
        found["raw_potential"] = raw_distance(task)
    return found


@pytest.mark.parametrize("name", control_envs())
def test_the_potential_varies_over_the_states_policies_visit(name, tmp_path):
    cfg = env_config(name)
    walks = collect_walks(cfg, tmp_path)
    env = make_env(cfg, walker_of(cfg))
    for scheme, distance in distances(cfg, make_env(cfg)).items():
        phi = env_potential(distance, make_env(cfg), walks, SCALE)
        for label, act in behaviours(env).items():
            states = rollout(env, act, seed=1000)
            d, values = np.asarray(distance(states), dtype=np.float64), phi(states)
            where = f"{name} {scheme}, {label} policy"
            order = np.argsort(d, kind="stable")
            farther = np.diff(d[order]) > 1e-9 * max(1.0, d.max())
            assert (np.diff(values[order])[farther] < 0).all(), f"{where}: Φ is flat where the distance grows"
            assert (values <= SCALE).all() and (values > -SCALE).all(), where
            if label == "random":
                assert np.ptp(values) >= 0.02 * SCALE, f"{where}: Φ spans only {np.ptp(values):.4f}"


@pytest.mark.parametrize("name", control_envs())
def test_over_the_walks_the_potential_runs_from_zero_at_the_farthest_state(name, tmp_path):
    cfg = env_config(name)
    walks = collect_walks(cfg, tmp_path)
    task = make_env(cfg)
    states = reference_states(task, walks)
    for scheme, distance in distances(cfg, task).items():
        values = env_potential(distance, task, walks, SCALE)(states)
        assert values.min() == pytest.approx(0.0, abs=1e-9), f"{name} {scheme}: Φ below 0 on a walk state"
        assert np.ptp(values) >= 0.05 * SCALE, f"{name} {scheme}: Φ spans only {np.ptp(values):.4f} over the walks"


def test_beyond_the_farthest_walk_the_potential_keeps_falling_with_the_same_slope():
    phi = linear_potential(lambda s: s[:, 0], largest=2.0, scale=SCALE)
    d = np.linspace(0.0, 50.0, 2001)[:, None]
    values = phi(d)
    assert (np.diff(values) < 0).all() and values[-1] > -SCALE
    left, right = phi(np.array([[2.0 - 1e-6], [2.0]])), phi(np.array([[2.0], [2.0 + 1e-6]]))
    assert np.diff(left)[0] == pytest.approx(np.diff(right)[0], rel=1e-3)  # no kink at D


def test_a_control_env_without_walks_is_refused():
    with pytest.raises(DataError, match="needs the collected walks"):
        reference_states(make_env(env_config("pendulum")), None)
