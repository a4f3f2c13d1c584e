"""AntMaze: the Ant in a maze with a thin wall, driven by a frozen walker (paper §5.2, Appendix A.1).

Our own MuJoCo build (no gymnasium-robotics): Gymnasium's ``ant.xml`` plus box geoms for the
maze's wall cells and for *thin walls*, stepped with raw ``mj_step`` (frame skip 5, as Ant-v5).

## Map
An ASCII layout (:mod:`pcrl.envs.maze`'s, plus ``S``): ``#`` wall, ``.`` free, ``G`` the goal cell
(exactly one), ``S`` a start cell (free; the start region unless ``start_cells`` is given).
Cells outside the rectangle are walls (a border is added). Each cell is ``cell_size`` metres
(Gymnasium-Robotics uses 4, HIRO 8); walls are ``wall_height`` tall. Rows run down the page and
y up, and the map is placed so that the goal cell's centre is (0, 0). Every setting comes from
the env block's ``task`` (``params.yaml``); nothing here has a default of its own.

A thin wall is a box ``thin_wall_thickness`` thick between two endpoints in world metres
(``thin_walls``): the shipped map is a U, two corridors joined at one end, the thin wall between
them, so that the start is close to the goal as the crow flies but far along the maze — "a state
on the other side of the wall may appear close to the agent, but is in reality very far".

All walls collide with the ant (``contype = conaffinity = 1``).

## Observation
``Box((107,), float32)``: ``qpos (15, x and y first) ‖ qvel (14) ‖ contact forces (78)`` — Ant-v5's
105-dim observation with contact forces plus x, y (the paper's 113 was Gym Ant-v2's 111 + x, y).
``contact_forces=False`` gives the 29-dim ``qpos ‖ qvel``.

## Action
``Box(-1, 1, (2,))``: a direction vector; its angle ``atan2(a₁, a₀)`` (0 for the zero vector) is
executed by the walker for ``low_level_steps`` (K) Ant steps of 0.05 s. The walker acts on
``(state, angle)`` for a batch of ants (:class:`pcrl.walker.FrozenWalker` or any
:data:`pcrl.walker.Policy`).

## Reward (sparse)
1 when, after a high-level step, the torso's xy lies in the goal square (side ``goal_size`` = 2,
centred at (0, 0)), else 0. ``info["is_success"]`` says the same.

## Start state
A start cell drawn uniformly from ``self.np_random``, the torso at its centre plus uniform
±``start_noise`` in x and y, plus Ant-v5's joint noise. ``reset(seed=…)`` is deterministic.

## Episode end
Terminated on reaching the goal (unless ``goal_terminates=False``, for random exploration);
truncated after ``max_steps`` (600) high-level steps. A fall does **not** end an episode (as in
Gymnasium-Robotics). ``info["fallen"]`` is True when, after a high-level step, the ant is not
healthy (:func:`pcrl.walker.is_healthy`: torso z outside (0.2, 1) or tilted past 90°). With
``recover_fallen`` the ant is then put back on its feet where it lies (Ant-v5's reset
pose and noise at its xy) and the returned observation is the righted ant; without it a flipped
ant stays flipped for the rest of the episode. A walker trained on open ground flips when it
walks into a wall, so without recovery most random-exploration episodes end with a flipped ant.

## Hand-shaped reward (Appendix A.3) and true distance
:class:`MazeGeometry` holds an occupancy grid of where the torso can be (free space shrunk by
``ant_radius``), shortest-path distances to the goal square over it, and the *direction field*
θ(x, y) (the first step of a shortest path that keeps ``keep_clear`` off the walls where it can:
a field that hugs the inner corners walks the ant into them). The hand-shaped reward of a transition is its
progress along θ at the start point, ``(x' − x) cos θ + (y' − y) sin θ`` — the paper prints it with
a leading minus, which would pay for moving away from the goal; we take the sign that rewards
moving towards it. The true distance to the goal is the path distance.

>>> geo = MazeGeometry("#S..#\\n#G..#", cell_size=4.0, thin_walls=(((-2.0, 2.0), (6.0, 2.0)),),
...     thin_wall_thickness=0.2, goal_size=2.0, ant_radius=0.5, resolution=0.25, keep_clear=1.5, clear_cost=4.0)
>>> round(float(geo.goal_distance(np.array([[0.0, 4.0]]))[0]), 0) > 3 * 4.0
True
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from copy import deepcopy
from typing import Annotated, Any, ClassVar, Literal

import gymnasium as gym
import numpy as np
from pydantic import Field, model_validator

from pcrl.config import Block, EnvBlock, Pair, PositiveFloat, PositiveInt, WalkerSettings
from pcrl.envs.kind import Kind
from pcrl.envs.maze_geometry import MazeGeometry
from pcrl.errors import MazeError
from pcrl.walker import STATE_DIM, AntSim, Policy, is_healthy

OBS_DIM = STATE_DIM + 78
HEALTHY_Z = (0.2, 1.0)
MIN_UP = 0.0

# The env ---------------------------------------------------------------------------------------
class AntMaze(gym.Env):
    """The navigation task: a direction per high-level step, walked by a frozen walker (module doc).

    Args:
        walker: the low-level policy, ``(states (N, ≥29), angles (N,)) -> actions (N, 8)``.
        geometry: the maze (:class:`MazeGeometry`).
        low_level_steps: K, Ant steps (0.05 s each) per high-level step.
        max_steps: high-level steps per episode.
        goal_terminates: end the episode on reaching the goal (False for exploration).
        start_noise: half-width of the uniform xy noise around a start cell's centre, metres.
        contact_forces: include Ant-v5's 78 contact-force entries in the observation.
        wall_height: metres.
        recover_fallen: put a fallen ant back on its feet after the high-level step (module doc).
        integrator: MuJoCo's (:class:`pcrl.walker.AntSim`): the one the walker was trained with.

    The env simulates ant ``self.index`` of ``self.sim``, its own :class:`AntSim` until
    :func:`share_simulator` puts several envs on one (one C call steps them all).
    """

    metadata: dict[str, Any] = {"render_modes": []}
    render_mode = None
    truth_fields = ("x", "y")

    def __init__(
        self,
        walker: Policy,
        geometry: MazeGeometry,
        *,
        low_level_steps: int,
        max_steps: int,
        start_noise: float,
        contact_forces: bool,
        wall_height: float,
        recover_fallen: bool,
        integrator: str | None = None,
        goal_terminates: bool = True,
    ) -> None:
        self.walker = walker
        self.geometry = geometry
        self.low_level_steps, self.max_steps = low_level_steps, max_steps
        self.goal_terminates, self.start_noise, self.contact_forces = goal_terminates, start_noise, contact_forces
        self.recover_fallen = recover_fallen
        self.mjcf, self.integrator = self.geometry.mjcf(wall_height), integrator
        self.sim, self.index = AntSim(1, self.mjcf, integrator=integrator), 0
        dim = OBS_DIM if contact_forces else STATE_DIM
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (dim,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.t, self.command = 0, 0.0

    def _obs(self) -> np.ndarray:
        ids = [self.index]
        parts = [self.sim.state(ids)[0]] + ([self.sim.contact_forces(ids)[0]] if self.contact_forces else [])
        return np.concatenate(parts).astype(np.float32)

    def _info(self, reached: bool, fallen: bool = False) -> dict[str, Any]:
        s = self.sim.qpos[self.index]
        return {"x": float(s[0]), "y": float(s[1]), "is_success": reached, "fallen": fallen}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Starts at a random start cell (``options={"xy": (x, y)}`` places the torso exactly)."""
        super().reset(seed=seed)
        if options and "xy" in options:
            xy = np.asarray(options["xy"], dtype=float)
        else:
            cell = self.geometry.starts[self.np_random.integers(len(self.geometry.starts))]
            xy = self.geometry.cell_center(cell)[0] + self.np_random.uniform(-self.start_noise, self.start_noise, 2)
        self.sim.reset(self.np_random, xy=xy - self.sim.init_qpos[:2], index=self.index)
        self.t, self.command = 0, 0.0
        return self._obs(), self._info(bool(self.geometry.in_goal(xy)[0]))

    def begin(self, action: np.ndarray) -> float:
        """Starts a high-level step: the angle the walker will follow."""
        a = np.asarray(action, dtype=float).reshape(2)
        self.command = float(math.atan2(a[1], a[0]))
        return self.command

    def finish(self) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Ends a high-level step after the K low-level steps: Gymnasium's step return."""
        self.t += 1
        xy = self.sim.qpos[self.index, :2].copy()
        reached = bool(self.geometry.in_goal(xy)[0])
        fallen = not is_healthy(self.sim.state([self.index]), HEALTHY_Z, MIN_UP)[0]
        if fallen and self.recover_fallen:
            self.sim.reset(self.np_random, xy=xy, index=self.index)
        terminated = reached and self.goal_terminates
        truncated = self.t >= self.max_steps and not terminated
        return self._obs(), float(reached), terminated, truncated, self._info(reached, fallen)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        command, ids = np.array([self.begin(action)]), [self.index]
        for _ in range(self.low_level_steps):
            self.sim.step(self.walker(self.sim.state(ids), command), ids)
        return self.finish()

    # What the reward schemes need (batched, like pcrl.envs.task.SparseGoalTask)
    def truth(self, obs: np.ndarray) -> dict[str, float]:
        return {"x": float(obs[0]), "y": float(obs[1])}

    def goal_states(self, obs: np.ndarray) -> np.ndarray:
        """``(N, 1, D)``: the ant at rest in its initial pose at the goal centre (no noise)."""
        goal = np.zeros(self.observation_space.shape, dtype=np.float32)
        goal[: len(self.sim.init_qpos)] = self.sim.init_qpos
        goal[:2] = 0.0
        return np.broadcast_to(goal, (len(obs), 1, len(goal))).copy()

    def goal_key(self, obs: np.ndarray) -> np.ndarray:
        """None of the observation: the goal state is the same for every state."""
        return np.zeros((len(obs), 0), dtype=np.float32)

    def hand_reward(self, obs: np.ndarray, action: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        return self.geometry.hand_reward(obs[:, :2], next_obs[:, :2])

    def goal_distance(self, obs: np.ndarray) -> np.ndarray:
        return self.geometry.goal_distance(obs[:, :2])

    def action_penalty(self, action: np.ndarray) -> np.ndarray:
        return np.zeros(len(action))


def share_simulator(envs: Sequence[AntMaze]) -> None:
    """Puts ``envs`` on one :class:`AntSim`, env ``i`` its ant ``i``, so that :func:`step_batch`
    steps them in one call. Call it before the envs' first reset: their ants start afresh.

    Raises:
        ValueError: the envs do not share one maze model and integrator.
    """
    models = {(e.mjcf, e.integrator) for e in envs}
    if len(models) != 1:
        raise ValueError("envs of different mazes or integrators cannot share a simulator")
    sim = AntSim(len(envs), envs[0].mjcf, integrator=envs[0].integrator)
    for i, env in enumerate(envs):
        env.sim, env.index = sim, i


def step_batch(
    envs: Sequence[AntMaze], actions: np.ndarray, walker: Policy
) -> list[tuple[np.ndarray, float, bool, bool, dict[str, Any]]]:
    """One high-level step of several envs with one walker forward pass per low-level step, and
    one simulator call when they share an :class:`AntSim` (:func:`share_simulator`).

    Args:
        envs: the envs (all with the same ``low_level_steps``).
        actions: ``(N, 2)`` direction vectors.
        walker: used instead of each env's own (it must be the same policy).

    Returns:
        Each env's Gymnasium step return.
    """
    ks = {e.low_level_steps for e in envs}
    if len(ks) != 1:
        raise ValueError(f"envs disagree on low_level_steps: {sorted(ks)}")
    command = np.array([e.begin(a) for e, a in zip(envs, actions, strict=True)])
    sims = {id(e.sim) for e in envs}
    ids = [e.index for e in envs]
    for _ in range(ks.pop()):
        if len(sims) == 1:
            sim = envs[0].sim
            sim.step(walker(sim.state(ids), command), ids)
        else:
            act = walker(np.concatenate([e.sim.state([e.index]) for e in envs]), command)
            for e, a in zip(envs, act, strict=True):
                e.sim.step(a[None], [e.index])
    return [e.finish() for e in envs]


class BatchStep:
    """:func:`step_batch` with ``walker`` as an evaluation's stepper: ``prepare`` shares one
    simulator among the episodes' envs (:func:`share_simulator`)."""

    def __init__(self, walker: Policy) -> None:
        self.walker = walker

    def prepare(self, envs: Sequence[AntMaze]) -> None:
        share_simulator(envs)

    def __call__(
        self, envs: Sequence[AntMaze], actions: np.ndarray
    ) -> list[tuple[np.ndarray, float, bool, bool, dict[str, Any]]]:
        return step_batch(envs, actions, self.walker)


def batched_vec_env(envs: Sequence[AntMaze], walker: Policy) -> Any:
    """An SB3 ``DummyVecEnv`` over ``envs`` (on one simulator: :func:`share_simulator`) whose step
    batches the walker and the physics (:func:`step_batch`).

    It auto-resets like ``DummyVecEnv`` (``terminal_observation``, ``TimeLimit.truncated``).
    """
    from stable_baselines3.common.vec_env import DummyVecEnv

    share_simulator(envs)

    class BatchedAntMaze(DummyVecEnv):
        def step_wait(self) -> Any:
            results = step_batch(self.envs, self.actions, walker)  # type: ignore[arg-type]
            for i, (obs, rew, terminated, truncated, info) in enumerate(results):
                self.buf_rews[i], self.buf_dones[i], self.buf_infos[i] = rew, terminated or truncated, info
                info["TimeLimit.truncated"] = truncated and not terminated
                if self.buf_dones[i]:
                    info["terminal_observation"] = obs
                    obs, self.reset_infos[i] = self.envs[i].reset()
                self._save_obs(i, obs)
            return self._obs_from_buf(), np.copy(self.buf_rews), np.copy(self.buf_dones), deepcopy(self.buf_infos)

    return BatchedAntMaze([lambda e=e: e for e in envs])


# The kind -------------------------------------------------------------------------------------
class AntMazeTask(Block):
    """The AntMaze task (paper §5.2, Appendix A.1): see :mod:`pcrl.envs.antmaze`."""

    maze: str
    """The ASCII layout: ``#`` wall, ``.`` free, ``G`` the goal cell (its centre is (0, 0)), ``S``
    the start cells."""
    thin_walls: list[Annotated[list[Pair], Field(min_length=2, max_length=2)]]
    """Thin walls as ``[[x0, y0], [x1, y1]]`` endpoints in metres: what blocks the direct passage."""
    cell_size: PositiveFloat
    """Metres per maze cell (Gymnasium-Robotics' scale)."""
    thin_wall_thickness: PositiveFloat
    goal_size: PositiveFloat
    """Side of the goal square around (0, 0) (Appendix A.1: 2)."""
    ant_radius: Annotated[float, Field(ge=0)]
    """How far the torso's centre keeps from walls in the path-distance grid."""
    keep_clear: Annotated[float, Field(ge=0)]
    """The hand-shaped reward's direction field prefers paths this far from walls (metres): a walker
    that brushes a wall tends to flip."""
    clear_cost: Annotated[float, Field(ge=0)]
    """How much dearer a metre right at a wall is for that field (1 + clear_cost times)."""
    resolution: PositiveFloat
    """Spacing of the grid over free space for path distances and the direction field, metres."""
    start_noise: Annotated[float, Field(ge=0)]
    """Half-width of the uniform xy noise around a start cell's centre, metres."""
    low_level_steps: PositiveInt
    """K: walker steps (0.05 s each) per high-level direction."""
    max_steps: PositiveInt
    """High-level steps per episode (Table A.1: 600)."""
    contact_forces: bool
    """Observation with Ant-v5's 78 contact-force entries (107 numbers) or without (29)."""
    wall_height: PositiveFloat
    recover_fallen: bool
    """Put a flipped ant back on its feet where it lies (a fall does not end an episode)."""

    def geometry(self) -> MazeGeometry:
        """The maze in world coordinates (:class:`pcrl.envs.antmaze.MazeGeometry`), built once per
        block: validation builds it, every env of the block reuses it (its path distances are the
        expensive part)."""
        key = self.model_dump_json()
        if key not in _GEOMETRIES:
            _GEOMETRIES[key] = MazeGeometry(
                layout=self.maze,
                cell_size=self.cell_size,
                thin_walls=tuple((tuple(a), tuple(b)) for a, b in self.thin_walls),
                thin_wall_thickness=self.thin_wall_thickness,
                goal_size=self.goal_size,
                ant_radius=self.ant_radius,
                resolution=self.resolution,
                keep_clear=self.keep_clear,
                clear_cost=self.clear_cost,
            )
        return _GEOMETRIES[key]

    @model_validator(mode="after")
    def _maze_is_valid(self) -> AntMazeTask:
        try:
            self.geometry()
        except MazeError as err:
            raise ValueError(f"{err.key}: {err}") from None
        return self


_GEOMETRIES: dict[str, MazeGeometry] = {}


class AntMazeEnv(EnvBlock):
    HAS_WALKER: ClassVar[bool] = True
    kind: Literal["antmaze"]
    task: AntMazeTask
    walker: WalkerSettings


class AntMazeKind(Kind):
    """The Ant in a continuous maze, stepped by the frozen walker of the train_walker stage."""

    name, config, family = "antmaze", AntMazeEnv, "control"
    needs_walker = True
    distance_label = "true distance (shortest path through the maze, m)"

    def make_env(
        self, cfg: AntMazeEnv, walker: Policy | None = None, start_anywhere: bool = False, **overrides: Any
    ) -> AntMaze:
        """Without ``walker`` the env can be reset and asked for goals and distances, not stepped;
        ``start_anywhere``: episodes start in any free cell, not only the ``S`` cells (exploration).
        The simulator integrates with the walker's own integrator (:attr:`FrozenWalker.integrator`;
        a policy without one gets the model's, RK4)."""
        t = cfg.task
        geometry = t.geometry()
        if start_anywhere:
            geometry = dataclasses.replace(geometry, start_cells=tuple(map(tuple, geometry.maze.free_cells)))
        args = {
            "low_level_steps": t.low_level_steps,
            "max_steps": t.max_steps,
            "start_noise": t.start_noise,
            "contact_forces": t.contact_forces,
            "wall_height": t.wall_height,
            "recover_fallen": t.recover_fallen,
            "integrator": getattr(walker, "integrator", None),  # the physics the walker was trained in
            **overrides,
        }
        return AntMaze(walker if walker is not None else _no_walker, geometry, **args)

    def stepper(self, walker: Policy | None = None) -> BatchStep:
        """One walker pass and one simulator call per low-level step for all its envs."""
        if walker is None:
            raise RuntimeError("AntMaze steps only with a walker")
        return BatchStep(walker)

    def explore_overrides(self, cfg: AntMazeEnv) -> dict[str, Any]:
        return {"start_anywhere": True}  # walks from every free cell

    def tracked_fields(self, cfg: AntMazeEnv) -> tuple[str, ...]:
        return ()

    def ground_truth(self, cfg: AntMazeEnv) -> Any:
        return lambda info: {name: info[name] for name in AntMaze.truth_fields}

    def path_distance(self, cfg: AntMazeEnv) -> Any:
        return cfg.task.geometry().path_distance

    def largest_goal_distance(self, cfg: AntMazeEnv) -> float:
        field = cfg.task.geometry().goal_field
        return float(field[np.isfinite(field)].max())

    def regions(self, cfg: AntMazeEnv, xy: np.ndarray, labels: np.ndarray, k: int) -> list[int]:
        return cfg.task.geometry().regions(xy, labels, k)

    def view(self, cfg: AntMazeEnv) -> tuple[tuple[Any, ...], tuple[float, float, float, float]]:
        """Its wall boxes ``(centre, half sizes, yaw)`` and the free cells with half a cell of wall
        around them as ``(x0, x1, y0, y1)``."""
        geometry = cfg.task.geometry()
        centres = geometry.cell_center(geometry.maze.free_cells)
        margin = cfg.task.cell_size
        (x0, y0), (x1, y1) = centres.min(axis=0) - margin, centres.max(axis=0) + margin
        return tuple(geometry.boxes), (float(x0), float(x1), float(y0), float(y1))


def _no_walker(states: Any, commands: Any) -> Any:
    raise RuntimeError("this AntMaze was built without a walker (make_env(cfg, walker=FrozenWalker(path)))")


KIND = AntMazeKind()
