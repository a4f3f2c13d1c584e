"""What an env kind is: the hooks every stage reaches an environment through.

A kind is one module of :mod:`pcrl.envs` that defines ``KIND``, an instance of a :class:`Kind`
subclass. The registry (:mod:`pcrl.envs`) finds it by itself; no stage names a kind. A kind brings

- ``name`` and ``config``: the value of ``kind:`` in an env block and the block's schema (a
  subclass of :class:`pcrl.config.EnvBlock` with ``kind: Literal[name]`` and its ``task``);
- ``family``: ``"maze"`` (discrete cells: the cluster schemes) or ``"control"`` (a
  :class:`pcrl.envs.task.SparseGoalTask`-like env with goal states, a hand-shaped reward and a task
  distance to the goal: the embedding schemes);
- :meth:`Kind.make_env` (required), and the hooks below, whose defaults fit a control env.

Example (a whole kind module; ``tests/test_kinds.py`` runs one through the stages)::

    class ToyTask(Block):
        max_steps: PositiveInt

    class ToyEnv(EnvBlock):
        kind: Literal["toy"]
        task: ToyTask

    class Toy(Kind):
        name, config, family = "toy", ToyEnv, "control"

        def make_env(self, cfg, walker=None, **overrides):
            return MyTask(**{**cfg.task.model_dump(), **overrides})

    KIND = Toy()
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, ClassVar, Literal, Protocol

import numpy as np

from pcrl.config import EnvBlock
from pcrl.data.trajectories import StepSchema

if TYPE_CHECKING:
    from pcrl.envs.maze import Maze

StepResult = tuple[Any, float, bool, bool, dict[str, Any]]
"""One Gymnasium step return."""


class StepMany(Protocol):
    """Steps several envs of one kind, one action each. ``prepare`` sees the envs once, before
    their first reset (AntMaze puts them on one simulator: ``antmaze.BatchStep``)."""

    def prepare(self, envs: Sequence[Any]) -> None: ...

    def __call__(self, envs: Sequence[Any], actions: np.ndarray) -> list[StepResult]: ...


class StepEach:
    """One ``env.step`` after the other: every kind's way but AntMaze's."""

    def prepare(self, envs: Sequence[Any]) -> None:
        pass

    def __call__(self, envs: Sequence[Any], actions: np.ndarray) -> list[StepResult]:
        return [env.step(action) for env, action in zip(envs, actions, strict=True)]


step_each = StepEach()


FAMILIES = ("maze", "control")
REQUIRED = ("name", "config", "family")
"""Class attributes a kind must set; :meth:`Kind.make_env` must be overridden too."""


class Kind:
    """The hooks of one env kind (module doc). Subclass it, set :data:`REQUIRED` and override
    :meth:`make_env`; override the others where the defaults do not fit."""

    name: ClassVar[str]
    config: ClassVar[type[EnvBlock]]
    family: ClassVar[Literal["maze", "control"]]
    needs_walker: ClassVar[bool] = False
    """Whether the env steps with the pre-trained walker of the train_walker stage (AntMaze)."""
    distance_label: ClassVar[str] = "true distance to the goal"
    """The x axis of the distance figure: what the task's own distance to the goal measures."""

    def make_env(self, cfg: Any, walker: Any = None, **overrides: Any) -> Any:
        """The task environment of env block ``cfg``; ``overrides`` replace task settings (e.g.
        ``max_steps`` for collection) or go to the constructor (``goal_terminates``)."""
        raise NotImplementedError

    def stepper(self, walker: Any = None) -> StepMany:
        """How several of its envs step together (training, evaluation, collection): one after
        the other unless the kind batches them."""
        return step_each

    def explore_overrides(self, cfg: Any) -> dict[str, Any]:
        """What collection passes to :meth:`make_env` besides ``max_steps`` and ``goal_terminates``."""
        return {}

    def step_schema(self, cfg: Any) -> StepSchema:
        """What a collected step holds: the observation's shape, the action's size, the truth fields."""
        env = self.make_env(cfg)
        return StepSchema(
            obs_shape=env.observation_space.shape,
            action_dim=env.action_space.shape[0],
            truth={name: "float32" for name in env.truth_fields},
        )

    def ground_truth(self, cfg: Any) -> Callable[[dict[str, Any]], dict[str, Any]]:
        """The ground-truth fields of a step, from the env's ``info``."""
        fields = self.make_env(cfg).truth_fields
        return lambda info: {name: info[name] for name in fields}

    def tracked_fields(self, cfg: Any) -> tuple[str, ...]:
        """Truth fields evaluation records at episode end (:attr:`SparseGoalTask.tracked`)."""
        return tuple(getattr(self.make_env(cfg), "tracked", ()))

    def cells(self, cfg: Any) -> Maze | None:
        """A maze kind's cells (:class:`pcrl.envs.maze.Maze`): the cluster and distance stages then
        embed every free cell and compare shortest paths. None: they sample collected states."""
        return None

    def path_distance(self, cfg: Any) -> Callable[[np.ndarray, np.ndarray], np.ndarray] | None:
        """A continuous maze's shortest path between two arrays of (x, y) positions; the distance
        stage then also compares random pairs of states. None: states against the goal only."""
        return None

    def mean_observation(self, cfg: Any) -> np.ndarray:
        """A maze kind's mean observation over its states: what ``ppo.input: centred`` subtracts."""
        raise NotImplementedError(f"kind {self.name!r} has no mean observation (ppo.input: centred)")

    def largest_goal_distance(self, cfg: Any) -> float | None:
        """A maze's largest task distance to the goal (``goal_distance`` of its farthest state): the
        evaluation then also counts success by the start's third of it (near, middle, far). None:
        no such split."""
        return None

    def regions(self, cfg: Any, xy: np.ndarray, labels: np.ndarray, k: int) -> list[int] | None:
        """How many connected pieces of the maze each cluster covers (states at ``xy``), if it has any."""
        return None

    def view(self, cfg: Any) -> tuple[tuple[Any, ...], tuple[float, float, float, float] | None]:
        """The walls to draw under states seen from above, and the figure's limits (none: ``((), None)``)."""
        return (), None

    def missing(self) -> list[str]:
        """What the kind lacks beyond :data:`REQUIRED` and :meth:`make_env` (:func:`check_kind`
        refuses it when the registry loads), e.g. a :class:`~pcrl.envs.task.ControlKind`'s env
        class or a method of it; none by default."""
        return []


THIRDS = ("near", "middle", "far")
"""The start bands: the thirds of the largest path distance to the goal."""


def band_of(distance: np.ndarray, largest: float) -> np.ndarray:
    """The third (0 near, 1 middle, 2 far) of ``largest`` each distance falls in: ``d ≤ D/3`` is
    near, ``d > 2D/3`` far.

    >>> band_of(np.array([1, 3, 4, 6, 7, 9]), 9).tolist()
    [0, 0, 1, 1, 2, 2]
    """
    return np.minimum(2, np.ceil(3 * np.asarray(distance, dtype=float) / largest).astype(int) - 1).clip(0)


def check_kind(kind: Any, module: str) -> None:
    """Raises ValueError naming ``module`` and the missing hook unless ``kind`` is a complete :class:`Kind`."""
    if not isinstance(kind, Kind):
        raise ValueError(f"{module}: KIND is not a pcrl.envs.kind.Kind (got {type(kind).__name__})")
    for attr in REQUIRED:
        if not hasattr(kind, attr):
            raise ValueError(f"{module}: kind lacks the hook {attr!r} (see pcrl/envs/kind.py)")
    known = {n for base in type(kind).__mro__[1:] for n in (*vars(base), *vars(base).get("__annotations__", {}))}
    unknown = sorted(n for n in vars(type(kind)) if not n.startswith("_") and n not in known)
    if unknown:
        hooks = ", ".join(sorted(n for n in known if not n.startswith("_") and n != "missing"))
        raise ValueError(f"{module}: kind {kind.name!r}: unknown hook {', '.join(map(repr, unknown))} (hooks: {hooks})")
    if type(kind).make_env is Kind.make_env:
        raise ValueError(f"{module}: kind {kind.name!r} lacks the hook 'make_env' (see pcrl/envs/kind.py)")
    if lacks := kind.missing():
        raise ValueError(f"{module}: kind {kind.name!r} lacks {', '.join(lacks)}")
    if kind.family not in FAMILIES:
        raise ValueError(f"{module}: kind {kind.name!r}: family {kind.family!r} is not one of {FAMILIES}")
    if not (isinstance(kind.config, type) and issubclass(kind.config, EnvBlock)):
        raise ValueError(f"{module}: kind {kind.name!r}: config is not a subclass of pcrl.config.EnvBlock")
    declared = kind.config.model_fields.get("kind")
    if declared is None or getattr(declared.annotation, "__args__", None) != (kind.name,):
        raise ValueError(f"{module}: kind {kind.name!r}: its config needs the field kind: Literal[{kind.name!r}]")

