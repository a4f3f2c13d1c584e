"""The schema of ``params.yaml``: every key typed, bounded and documented.

``load_params`` validates the whole file before a stage does any work and turns every problem
into one :class:`ConfigError` line naming the key, e.g.
``params.yaml: envs.umaze.collect.trajectories: must be greater than 0 (got -5)``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from pcrl.errors import ConfigError, MazeError, first_line
from pcrl.maze import Maze

PositiveInt = Annotated[int, Field(gt=0)]
PositiveFloat = Annotated[float, Field(gt=0)]
Probability = Annotated[float, Field(ge=0, le=1)]


class Block(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class GridWorldConfig(Block):
    maze: str
    """The ASCII layout: ``#`` wall, ``.`` free, ``G`` goal (see ``pcrl.maze``)."""
    max_steps: PositiveInt = 100
    """Task horizon: an episode is truncated after this many steps (paper Table A.1: 100)."""

    @model_validator(mode="after")
    def _maze_is_valid(self) -> GridWorldConfig:
        try:
            Maze.parse(self.maze)
        except MazeError as err:
            raise ValueError(str(err)) from None
        return self


class CollectConfig(Block):
    trajectories: PositiveInt = 200
    """Random-exploration trajectories, each started from a fresh reset (Table A.2)."""
    steps: PositiveInt = 100
    """Steps per trajectory (Table A.2). Exploration walks through the goal: it does not end them."""


class CpcConfig(Block):
    encoder: Literal["mlp"] = "mlp"
    """Encoder type: ``mlp`` = 2 fully connected layers (Table A.2, GridWorld)."""
    hidden_dim: PositiveInt = 64
    embedding_dim: PositiveInt = 64
    """Size of z, the encoder output (Table A.2: 64)."""
    normalize_embedding: bool = True
    """Put z on the unit sphere. The bilinear score z^T W_k c can then express -||z - u||^2 up to a
    constant, so distances between embeddings follow the dynamics; without it the score can use
    the norm of z and L2 distances lose their meaning (see README, 'Design choices')."""
    context_dim: PositiveInt = 256
    """Size of the GRU context c_t (Table A.2: 256)."""
    context_length: PositiveInt = 10
    """n: steps summarised by the GRU (Table A.2)."""
    predict_length: PositiveInt = 10
    """K: future steps predicted from c_t, one W_k each (Table A.2)."""
    epochs: PositiveInt = 2
    """Passes over every window start of the data set (Table A.2)."""
    batch_size: Annotated[int, Field(ge=2)] = 32
    """Windows per batch; the other windows of the batch are the negatives."""
    learning_rate: PositiveFloat = 1e-3


class ClusterConfig(Block):
    k: Annotated[int, Field(ge=2)] = 4
    """Number of k-means clusters (the paper's figures show 4)."""
    tsne_perplexity: PositiveFloat = 30.0


class DistanceConfig(Block):
    pairs: PositiveInt = 2000
    """Random pairs of distinct free cells compared."""


class PpoConfig(Block):
    schemes: Annotated[list[Literal["sparse", "cluster"]], Field(min_length=1)]
    """Reward schemes trained, one PPO run per scheme and seed."""
    timesteps: PositiveInt
    """Environment steps per run (the ``cluster`` scheme splits them between its two policies)."""
    eval_every: PositiveInt
    """Environment steps between evaluations on the sparse task (the learning curve); a value above
    ``timesteps`` (e.g. a smoke run that only lowers ``timesteps``) evaluates at the start and the end."""

    @property
    def n_evals(self) -> int:
        """Evaluations after the one at step 0."""
        return max(1, self.timesteps // self.eval_every)
    eval_episodes: PositiveInt = 100
    """Episodes per evaluation, from a fixed set of random spawns."""
    eval_deterministic: bool = True
    """Evaluate the most likely action (SB3's convention) rather than a sampled one."""
    n_envs: PositiveInt = 8
    workers: PositiveInt = 2
    """Runs trained at once in separate processes, one torch thread each."""
    cluster_first_fraction: Annotated[float, Field(gt=0, lt=1)] | None = 0.5
    """Share of ``timesteps`` the ``cluster`` scheme gives its first policy (to the goal's cluster).
    None: the share of spawn cells outside the goal's cluster (each policy gets steps in proportion
    to the start states it serves). An even split did as well or better on all three mazes (README)."""
    # Table A.4; the rest are stable-baselines3's PPO defaults.
    gamma: Probability = 0.99
    ent_coef: Annotated[float, Field(ge=0)] = 0.01
    learning_rate: PositiveFloat = 2.5e-4
    clip_range: PositiveFloat = 0.2
    max_grad_norm: PositiveFloat = 0.5
    batch_size: PositiveInt = 128
    """Minibatch size of each gradient step (Table A.4: 128; SB3's ``batch_size``)."""
    n_steps: PositiveInt = 128
    """Rollout length per env; one update sees ``n_steps * n_envs`` steps."""
    n_epochs: PositiveInt = 10
    gae_lambda: Probability = 0.95
    net_arch: list[PositiveInt] = [64, 64]
    """Actor and critic hidden layers (Table A.4: two layers of 64)."""

    @model_validator(mode="after")
    def _eval_fits_budget(self) -> PpoConfig:
        if (self.n_steps * self.n_envs) % self.batch_size:
            raise ValueError(
                f"n_steps * n_envs ({self.n_steps * self.n_envs}) must be a multiple of batch_size ({self.batch_size})"
            )
        return self


class EnvConfig(Block):
    kind: Literal["gridworld"]
    seed: Annotated[int, Field(ge=0)] = 0
    """Drives collection, CPC training, clustering and the distance check."""
    gridworld: GridWorldConfig
    collect: CollectConfig = CollectConfig()
    cpc: CpcConfig = CpcConfig()
    cluster: ClusterConfig = ClusterConfig()
    distance: DistanceConfig = DistanceConfig()
    ppo: PpoConfig


class Params(Block):
    env: str
    """The environment the pipeline runs on: a key of ``envs``."""
    seeds: Annotated[list[Annotated[int, Field(ge=0)]], Field(min_length=1)]
    """PPO seeds; ``train_ppo`` is a DVC matrix over them."""
    envs: dict[str, EnvConfig]

    @model_validator(mode="after")
    def _env_is_known(self) -> Params:
        if self.env not in self.envs:
            raise ValueError(f"env: unknown environment {self.env!r}; known: {', '.join(self.envs)}")
        return self

    @property
    def active(self) -> EnvConfig:
        return self.envs[self.env]


def load_params(path: str | Path = "params.yaml") -> Params:
    """Reads and validates ``params.yaml``.

    Raises:
        ConfigError: one line, ``<file>: <key>: <problem>``.
    """
    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as err:
        raise ConfigError(f"{path}: cannot read params: {first_line(err)}") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    try:
        return Params.model_validate(raw)
    except ValidationError as err:
        raise ConfigError(f"{path}: {_first_problem(err, raw)}") from None


def _first_problem(err: ValidationError, raw: dict) -> str:
    problem = err.errors()[0]
    loc = [str(p) for p in problem["loc"]]
    # Errors inside the active env are the ones that matter; report those first.
    active = [e for e in err.errors() if e["loc"][:2] == ("envs", raw.get("env"))]
    if active:
        problem = active[0]
        loc = [str(p) for p in problem["loc"]]
    msg = problem["msg"].removeprefix("Value error, ")
    if not loc:  # a top-level check: its message starts with the key
        return msg
    if (
        "input" in problem
        and problem["type"] not in ("missing", "value_error")
        and not isinstance(problem["input"], (dict, list))
    ):
        msg += f" (got {problem['input']!r})"
    return f"{'.'.join(loc)}: {msg}"
