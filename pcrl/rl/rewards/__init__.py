"""The reward schemes PPO trains under, one module each, found here by name.

| scheme | kinds | reward the learner sees |
|---|---|---|
| ``sparse`` | every env | the task's own: 1 at the goal, 0 elsewhere |
| ``cluster`` | GridWorld | §5.1's two-step policy: reach the goal's CPC cluster, then the goal |
| ``cluster_bonus`` | GridWorld | one policy: the sparse reward + a bonus on first entering the goal's cluster |
| ``cluster_potential`` | GridWorld | the sparse reward + ``γΦ(s') − Φ(s)``, Φ = the bonus inside the goal's cluster |
| ``hand`` | control envs | the env's hand-shaped reward (Appendix A.3) |
| ``raw`` | control envs | ``-‖s - s_g‖²`` (+ the sparse reward for AntMaze) |
| ``features`` | control envs | the sparse reward, the CPC embedding appended to the policy's input (§6.1) |
| ``embedding`` | every env | ``-‖z - z_g‖²`` in the CPC embedding (+ the task's control penalty) |
| ``potential`` | every env | the sparse reward + ``γΦ(s') − Φ(s)``, Φ falling with ``‖z - z_g‖`` (shaping) |
| ``oracle`` | every env | ``potential`` with Φ from the task's true distance to the goal: the ceiling |
| ``embedding_online`` | every env | ``embedding``, CPC learnt during the run: sparse until its gate opens |
| ``potential_online`` | every env | ``potential`` likewise (:mod:`pcrl.rl.rewards.online`) |

A scheme module defines ``SCHEME``, a :class:`Scheme`: its name, the env kinds it applies to, its
plot colour, and ``build``, which turns a :class:`Trainer` (what a run has: params, seed, the
cluster table, the encoder, the walker, and a way to make PPO learners) into a :class:`SchemeRun`
(the learners, the policy evaluated on the sparse task, and that task's env). Every scheme is
evaluated on the original sparse task. Adding a scheme is adding a module here (and its tests):
validation (:func:`check_schemes`), the runs, the report's columns and the plot colours all read
:data:`SCHEMES`.

Only the stages that read ``ppo.schemes`` (train_ppo, aggregate, plot) import this package; the
others neither check the schemes nor rerun when a reward changes.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecEnv

from pcrl.config import PpoConfig
from pcrl.envs import KINDS, EnvConfig
from pcrl.envs.kind import FAMILIES
from pcrl.errors import ConfigError
from pcrl.rl.evaluation import Act

Policy = Callable[[np.ndarray], np.ndarray]
"""Maps a batch of observations to a batch of actions."""


class Trainer(Protocol):
    """What a scheme gets to build its run from (``pcrl.rl.ppo`` provides it)."""

    env: EnvConfig
    ppo_config: PpoConfig
    seed: int
    clusters: Any
    """The cluster stage's cell table (``pcrl.rl.ppo.Clusters``), or None."""
    cpc: Path | None
    """The CPC checkpoint, or None."""
    walker: Any
    """AntMaze's frozen walker, or None."""
    walks: Path | None
    """The collect stage's trajectories (the potentials' range on a control env), or None."""

    def learner(self, make: Callable[[], gym.Env], seed: int, wrap: Callable[[VecEnv], VecEnv] | None = None) -> PPO:
        """A PPO learner (Table A.4) on ``ppo_config.n_envs`` copies of ``make()``, the vector env
        passed through ``wrap``."""

    def greedy(self, model: PPO) -> Policy:
        """``model``'s policy as the evaluation acts with it (``ppo.eval_deterministic``)."""


@dataclass
class Learner:
    name: str
    model: PPO
    share: float
    """Share of the run's timesteps this learner trains for."""


@dataclass
class SchemeRun:
    learners: list[Learner]
    act: Act
    """The policy evaluated on the sparse task: ``(obs, infos) -> actions``."""
    make_eval_env: Callable[[], gym.Env]
    """The sparse task as ``act`` needs to see it (rewards and termination unchanged)."""


@dataclass(frozen=True)
class Scheme:
    name: str
    families: tuple[str, ...]
    """The kind families it applies to (:data:`pcrl.envs.kind.FAMILIES`): ``maze``, ``control``."""
    colour: str
    build: Callable[[Trainer], SchemeRun]


ANY = FAMILIES
CONTROL = ("control",)
"""The kinds with a goal state s_g, a hand-shaped reward and a task distance (the distance-based schemes)."""
MAZE = ("maze",)
"""The kinds made of cells (the cluster schemes)."""


def _discover() -> dict[str, Scheme]:
    found = {}
    for module in pkgutil.iter_modules(__path__):
        scheme = getattr(importlib.import_module(f"{__name__}.{module.name}"), "SCHEME", None)
        if scheme is not None:
            found[scheme.name] = scheme
    return found


SCHEMES: dict[str, Scheme] = _discover()
"""Every scheme, by name (in module-name order)."""
ORDER = ("sparse", "cluster", "cluster_bonus", "cluster_potential", "hand", "raw", "features", "embedding")
ORDER += ("potential", "oracle", "embedding_online", "potential_online")
"""The order of the shipped schemes in tables (others follow in name order)."""
NEEDS_CPC = frozenset({"features", "embedding", "potential"})
"""The schemes that read the CPC encoder."""
NEEDS_ONLINE = frozenset({"embedding_online", "potential_online"})
"""The schemes that learn CPC during the run: they read the env's ``cpc`` and ``online`` blocks."""
NEEDS_CLUSTERS = frozenset({"cluster", "cluster_bonus", "cluster_potential"})
"""The schemes that read the cluster stage's table."""
NEEDS_WALKS = frozenset({"potential", "oracle", "raw_potential"})
"""The schemes that read the collected walks on a control kind: their potential's range is the
farthest state the walks reached (:func:`pcrl.rl.rewards.potential.reference_states`; a maze lists
its every state instead)."""


def reads_walks(scheme: str, kind: str) -> bool:
    """Whether a run of ``scheme`` on an env of ``kind`` reads the collected walks."""
    return scheme in NEEDS_WALKS and KINDS[kind].family == "control"


def in_table_order(names: Iterable[str]) -> list[str]:
    """Scheme names in the tables' order (:data:`ORDER`, others after in name order)."""
    return sorted(names, key=lambda n: (ORDER.index(n) if n in ORDER else len(ORDER), n))


def schemes_for(kind: str) -> list[str]:
    """The schemes an env ``kind`` can train under, in table order."""
    family = KINDS[kind].family
    return in_table_order(s.name for s in SCHEMES.values() if family in s.families)


def colours() -> dict[str, str]:
    return {s.name: s.colour for s in SCHEMES.values()}


def check_schemes(env: str, cfg: EnvConfig) -> None:
    """Raises a one-line ConfigError naming ``envs.<env>.ppo.schemes`` if a scheme is unknown or does
    not apply to the env's kind."""
    key = f"envs.{env}.ppo.schemes"
    unknown = [s for s in cfg.ppo.schemes if s not in SCHEMES]
    if unknown:
        raise ConfigError(f"{key}: unknown reward scheme {', '.join(unknown)} (known: {', '.join(SCHEMES)})")
    wrong = [s for s in cfg.ppo.schemes if KINDS[cfg.kind].family not in SCHEMES[s].families]
    if wrong:
        raise ConfigError(
            f"{key}: {', '.join(wrong)} not available for kind {cfg.kind!r}"
            f" (choose from {', '.join(schemes_for(cfg.kind))})"
        )
    if cfg.online is None and NEEDS_ONLINE & set(cfg.ppo.schemes):
        online = ", ".join(sorted(NEEDS_ONLINE & set(cfg.ppo.schemes)))
        raise ConfigError(f"envs.{env}.online: {online} needs an online block (every, steps, episodes, held_out)")
    if len(set(cfg.ppo.schemes)) != len(cfg.ppo.schemes):
        raise ConfigError(f"{key}: a scheme is listed twice")
    if cfg.ppo.input == "centred" and KINDS[cfg.kind].family != "maze":
        raise ConfigError(f"envs.{env}.ppo.input: centred is for maze kinds (their map); kind {cfg.kind!r} has none")


def build(name: str, trainer: Trainer) -> SchemeRun:
    """The run of scheme ``name`` (checked by :func:`check_schemes` before)."""
    return SCHEMES[name].build(trainer)
