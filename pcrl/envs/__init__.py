"""The env kinds, found by themselves: every module here that defines ``KIND`` (:mod:`pcrl.envs.kind`).

| kind | module | based on |
|---|---|---|
| ``gridworld`` | :mod:`~pcrl.envs.gridworld` | an ASCII maze (:mod:`pcrl.envs.maze`) |
| ``pendulum`` | :mod:`~pcrl.envs.pendulum` | Gymnasium ``Pendulum-v1`` |
| ``reacher`` | :mod:`~pcrl.envs.reacher` | Gymnasium ``Reacher-v5`` |
| ``halfcheetah`` | :mod:`~pcrl.envs.halfcheetah` | Gymnasium ``HalfCheetah-v5``, x kept in the observation |
| ``antmaze`` | :mod:`~pcrl.envs.antmaze` | Gymnasium's Ant in a maze with a thin wall, driven by a frozen walker |

A new kind is a new module beside these (docs/extending.md); the stages reach it through the
functions below and never name a kind. ``GridWorld`` is also registered with Gymnasium as
``pcrl/GridWorld-v0`` (``gym.make("pcrl/GridWorld-v0", maze=Maze.parse(text))``).
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, Union

import gymnasium as gym
import numpy as np
from pydantic import Field

from pcrl.config import EnvBlock
from pcrl.data.trajectories import StepSchema
from pcrl.envs.kind import THIRDS, Kind, band_of, check_kind
from pcrl.errors import ConfigError, DataError, first_line

gym.register("pcrl/GridWorld-v0", entry_point="pcrl.envs.gridworld:GridWorld")


def _discover() -> tuple[dict[str, Kind], list[str]]:
    kinds: dict[str, Kind] = {}
    broken = []
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        name = f"{__name__}.{info.name}"
        try:
            module = importlib.import_module(name)
        except Exception as err:  # noqa: BLE001 - any error in a kind's module is reported as one line
            broken.append(f"{name}: cannot import it ({type(err).__name__}: {first_line(err)})")
            continue
        kind = getattr(module, "KIND", None)
        if kind is None:
            continue
        try:
            check_kind(kind, name)
            if kind.name in kinds:
                raise ValueError(f"{name}: kind {kind.name!r} is already defined by another module")
        except ValueError as err:
            broken.append(str(err))
            continue
        kinds[kind.name] = kind
    return kinds, broken


KINDS, BROKEN = _discover()
"""Every kind, by name; and one line per kind module that is not a complete kind (the params
check, :func:`pcrl.params.load_params`, refuses to go on while there is one)."""
_CONFIGS = tuple(kind.config for kind in KINDS.values()) or (EnvBlock,)
EnvConfig = Annotated[Union[_CONFIGS], Field(discriminator="kind")]  # noqa: UP007
"""One env block of ``params.yaml``; its ``kind`` picks the kind and so the schema of ``task``."""

from pcrl.walker import WALKER_FILE  # noqa: E402  (re-exported: stages and tests name it here)


def kind_of(cfg: EnvBlock) -> Kind:
    """The kind of env block ``cfg``."""
    return KINDS[cfg.kind]  # type: ignore[attr-defined]


def make_env(cfg: EnvBlock, walker: Any = None, **overrides: Any) -> Any:
    """The task environment of ``cfg`` (:meth:`Kind.make_env`)."""
    return kind_of(cfg).make_env(cfg, walker, **overrides)


def step_schema(cfg: EnvBlock) -> StepSchema:
    return kind_of(cfg).step_schema(cfg)


def ground_truth(cfg: EnvBlock) -> Callable[[dict[str, Any]], dict[str, Any]]:
    return kind_of(cfg).ground_truth(cfg)


def tracked_fields(cfg: EnvBlock) -> tuple[str, ...]:
    return kind_of(cfg).tracked_fields(cfg)


def start_bands(cfg: EnvBlock) -> tuple[tuple[str, ...], Callable[[np.ndarray], np.ndarray]] | None:
    """The thirds of the largest distance to the goal (:data:`pcrl.envs.kind.THIRDS`) and a map from
    start observations to the third each lies in, for a kind with a largest distance
    (:meth:`Kind.largest_goal_distance`); None for the others."""
    largest = kind_of(cfg).largest_goal_distance(cfg)
    if largest is None:
        return None
    distance = make_env(cfg).goal_distance
    return THIRDS, lambda obs: band_of(distance(obs), largest)


def load_walker(folder: str | Path) -> Any:
    """The frozen walker the train_walker stage left in ``folder``; None for an env without one."""
    from pcrl.walker import FrozenWalker

    folder = Path(folder)
    if (folder / "none.json").is_file():
        return None
    return FrozenWalker(folder / WALKER_FILE)


def walker_for(cfg: EnvBlock, folder: str | Path | None) -> Any:
    """The walker an env steps with: from ``folder`` for a kind that needs one, None otherwise.

    Raises:
        ConfigError: a kind that needs a walker, without a walker folder.
        DataError: a missing or damaged walker file.
    """
    kind = kind_of(cfg)
    if not kind.needs_walker:
        return None
    if folder is None:
        raise ConfigError(f"{kind.name} needs its walker: pass --walker models/<env>/walker (the train_walker stage)")
    walker = load_walker(folder)
    if walker is None:
        raise DataError(f"{folder}: holds no walker (train_walker ran for an env without one)")
    return walker
