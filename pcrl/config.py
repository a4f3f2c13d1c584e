"""The schema of ``params.yaml``: every key typed, bounded and documented.

``load_params`` validates the whole file before a stage does any work and turns every problem
into one :class:`ConfigError` line naming the key, e.g.
``params.yaml: envs.umaze.collect.trajectories: must be greater than 0 (got -5)``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, ValidationError, model_validator

from pcrl.errors import ConfigError, MazeError, first_line
from pcrl.maze import Maze

PositiveInt = Annotated[int, Field(gt=0)]
PositiveFloat = Annotated[float, Field(gt=0)]
Probability = Annotated[float, Field(ge=0, le=1)]
Pair = Annotated[list[float], Field(min_length=2, max_length=2)]
"""Two numbers, e.g. a point ``[x, y]`` (a list: YAML has no tuples)."""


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


class PendulumConfig(Block):
    max_steps: PositiveInt = 200
    """Task horizon (Table A.1: 200)."""
    goal_angle: PositiveFloat = 0.1
    """The goal: |θ| at most this (radians, 0 = upright; Appendix A.1: 0.1) ..."""
    hold_steps: PositiveInt = 5
    """... for this many consecutive steps (§5.2: 5)."""
    hand_alpha: Annotated[float, Field(ge=0)] = 0.1
    """α of the hand-shaped reward -(θ² + α|ω| + β|a|): Pendulum-v1's own weight on ω."""
    hand_beta: Annotated[float, Field(ge=0)] = 0.001
    """β of the hand-shaped reward: Pendulum-v1's own weight on the torque."""


class ReacherConfig(Block):
    max_steps: PositiveInt = 50
    """Task horizon (Table A.1: 50)."""
    goal_radius: PositiveFloat = 0.02
    """The goal: fingertip within this distance of the target (the two spheres touch)."""
    hand_alpha: Annotated[float, Field(ge=0)] = 0.1
    """α of the hand-shaped reward -(‖p - p_g‖ + α‖a‖): Reacher-v5's own control weight."""


class HalfCheetahConfig(Block):
    max_steps: PositiveInt = 1000
    """Task horizon (Table A.1: 1000)."""
    goal_x: PositiveFloat = 10.0
    """The goal: x position at least this (Appendix A.1: 10)."""
    hand_alpha: Annotated[float, Field(ge=0)] = 0.01
    """α of the hand-shaped reward (x_{t+1} - x_t) - α‖a‖, and of the embedding scheme's control
    penalty: full torque (‖a‖ = 2.45) costs half the progress of running at 1 m/s."""


class AntMazeConfig(Block):
    """The AntMaze task (paper §5.2, Appendix A.1): see :mod:`pcrl.envs.antmaze`."""

    maze: str
    """The ASCII layout: ``#`` wall, ``.`` free, ``G`` the goal cell (its centre is (0, 0)), ``S``
    the start cells."""
    thin_walls: list[Annotated[list[Pair], Field(min_length=2, max_length=2)]]
    """Thin walls as ``[[x0, y0], [x1, y1]]`` endpoints in metres: what blocks the direct passage."""
    cell_size: PositiveFloat = 4.0
    """Metres per maze cell (Gymnasium-Robotics' scale)."""
    thin_wall_thickness: PositiveFloat = 0.2
    goal_size: PositiveFloat = 2.0
    """Side of the goal square around (0, 0) (Appendix A.1: 2)."""
    ant_radius: Annotated[float, Field(ge=0)] = 0.5
    """How far the torso's centre keeps from walls in the path-distance grid."""
    keep_clear: Annotated[float, Field(ge=0)] = 1.5
    """The hand-shaped reward's direction field prefers paths this far from walls (metres): a walker
    that brushes a wall tends to flip."""
    clear_cost: Annotated[float, Field(ge=0)] = 4.0
    """How much dearer a metre right at a wall is for that field (1 + clear_cost times)."""
    resolution: PositiveFloat = 0.25
    """Spacing of the grid over free space for path distances and the direction field, metres."""
    start_noise: Annotated[float, Field(ge=0)] = 0.75
    """Half-width of the uniform xy noise around a start cell's centre, metres."""
    low_level_steps: PositiveInt = 10
    """K: walker steps (0.05 s each) per high-level direction."""
    max_steps: PositiveInt = 600
    """High-level steps per episode (Table A.1: 600)."""
    contact_forces: bool = True
    """Observation with Ant-v5's 78 contact-force entries (107 numbers) or without (29)."""
    wall_height: PositiveFloat = 1.5
    recover_fallen: bool = True
    """Put a flipped ant back on its feet where it lies (a fall does not end an episode)."""

    def geometry(self) -> Any:
        """The maze in world coordinates (:class:`pcrl.envs.antmaze.MazeGeometry`), built once per
        block: validation builds it, every env of the block reuses it (its path distances are the
        expensive part)."""
        from pcrl.envs.antmaze import MazeGeometry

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
    def _maze_is_valid(self) -> AntMazeConfig:
        try:
            self.geometry()
        except MazeError as err:
            raise ValueError(str(err)) from None
        return self


_GEOMETRIES: dict[str, Any] = {}


class WalkerSettings(Block):
    """Pre-training of AntMaze's direction-conditioned walker (Appendix A.1; :mod:`pcrl.walker`)."""

    seed: Annotated[int, Field(ge=0)] = 0
    timesteps: PositiveInt = 800_000
    """800k steps (≈ 8 min on one core) reached 1.6 m/s, 15° heading error, 0.3 falls / 1000 steps
    (seed 0); 1M was no better (1.57 m/s, 19°, 1.6); at 400k it barely moved."""
    n_envs: PositiveInt = 8
    learning_rate: PositiveFloat = 3e-4
    n_steps: PositiveInt = 512
    """Rollout length per env per update (so ``n_envs * n_steps`` samples per update)."""
    batch_size: PositiveInt = 256
    n_epochs: PositiveInt = 10
    gamma: Probability = 0.99
    gae_lambda: Probability = 0.95
    clip_range: PositiveFloat = 0.2
    ent_coef: Annotated[float, Field(ge=0)] = 0.0
    max_grad_norm: PositiveFloat = 0.5
    log_std_init: float = -0.5
    net_arch: list[PositiveInt] = [256, 256]
    """Hidden sizes of both the actor and the critic (tanh)."""
    norm_obs: bool = True
    norm_reward: bool = True
    clip_obs: PositiveFloat = 10.0
    command_every: PositiveInt = 50
    """Steps between redraws of the commanded direction, so that it learns to turn."""
    episode_steps: PositiveInt = 1000
    ctrl_cost: Annotated[float, Field(ge=0)] = 0.5
    healthy_reward: Annotated[float, Field(ge=0)] = 1.0
    healthy_z: Pair = [0.2, 1.0]
    """Torso heights that count as healthy; outside them a training episode ends."""
    min_up: Annotated[float, Field(ge=-1, le=1)] = 0.0
    """Also a fall: the torso's up axis below this z component (0: tilted past 90°, e.g. flipped at
    a healthy height, which Ant-v5's height test misses)."""
    quality_steps: PositiveInt = 1000
    """Steps per direction of the quality check (8 fixed directions)."""
    quality_switch_every: PositiveInt = 10
    """The quality check also counts falls when the command changes this often (AntMaze's K)."""


class CollectConfig(Block):
    trajectories: PositiveInt = 200
    """Random-exploration trajectories, each started from a fresh reset (Table A.2)."""
    steps: PositiveInt = 100
    """Steps per trajectory (Table A.2). Exploration walks through the goal: it does not end them."""
    hold_steps: PositiveInt = 1
    """Each random action is repeated for this many steps (AntMaze: a memoryless direction per
    step covers a few metres only)."""


class GeodesicConfig(Block):
    """Global distances from the walks (``pcrl.geodesic``): shortest paths through the graph of
    collected states, fitted by a head on z. ``cpc.geodesic: null`` is the paper's setting, the CPC
    embedding itself."""

    method: Literal["graph"] = "graph"
    """``graph``: this block. ``temporal``: :class:`TemporalConfig`, for envs whose states never recur."""
    states: Annotated[int, Field(ge=10)] = 20000
    """At most this many collected rows become nodes: every m-th row of each walk, m as small as
    allows; identical states count once (a GridWorld keeps every row and has one node per cell).
    Where states never recur every kept row is a node, and memory and time grow with its square
    (the graph's distances are dense): keep it near 8,000 there."""
    neighbours: Annotated[int, Field(ge=0)] = 0
    """Latent nearest neighbours each node is also joined to, at their latent distance in steps: 0
    where states recur exactly (GridWorld: the walks' own edges join every cell); more where they
    never do (continuous envs), to join walks that pass the same place."""
    dimensions: PositiveInt = 8
    """Coordinates the head outputs."""
    fit_steps: PositiveInt = 3000
    """Adam steps fitting the head (each on 4096 random node pairs)."""


class TemporalConfig(Block):
    """Global distances learnt from the walks (``pcrl.geodesic.fit_temporal``): a head on z trained
    so that the L2 distance between two states' outputs is the number of steps between them (a
    Hilbert representation fitted by expectile TD, Park et al. 2024). For continuous envs, where
    the walks never visit a state twice and the graph of ``method: graph`` has no shared nodes."""

    method: Literal["temporal"]
    dimensions: PositiveInt = 16
    """Coordinates the head outputs."""
    fit_steps: PositiveInt = 60000
    """Adam steps fitting the head."""
    batch_size: Annotated[int, Field(ge=2)] = 512
    """(state, goal) pairs per step."""
    learning_rate: PositiveFloat = 3e-4
    discount: Annotated[float, Field(gt=0, lt=1)] = 0.99
    """Of the TD target -1 + discount × V(s', g); also the geometric law of a goal's offset along the
    walk (mean 1 / (1 - discount) steps)."""
    expectile: Annotated[float, Field(ge=0.5, lt=1)] = 0.9
    """Weight of TD errors that say the goal is nearer than V thinks: above 0.5 the fit follows the
    shortest of the random walks' paths rather than their average."""
    future_goals: Probability = 0.625
    """Share of goals drawn from the same walk's future; the rest are random collected states."""
    target_rate: Annotated[float, Field(gt=0, le=1)] = 0.005
    """Polyak rate of the target head the TD targets come from."""


def _geodesic_method(value: Any) -> str:
    if isinstance(value, dict):
        return value.get("method", "graph")
    return getattr(value, "method", "graph")


GEODESIC_METHODS = ("graph", "temporal")
Geodesic = Annotated[
    Annotated[GeodesicConfig, Tag("graph")] | Annotated[TemporalConfig, Tag("temporal")],
    Discriminator(_geodesic_method),
]


class CpcConfig(Block):
    encoder: Literal["mlp", "conv"] = "mlp"
    """``mlp``: 2 fully connected layers (Table A.2, GridWorld). ``conv``: 2 convolutions, kernel 3,
    stride 2 (Table A.2, the other envs), over the grid's layers or along a state vector, then a
    linear layer to z. Every env defaults to ``mlp`` (README, 'Design choices')."""
    hidden_dim: PositiveInt = 64
    embedding_dim: PositiveInt = 64
    """Size of z, the encoder output (Table A.2: 64)."""
    standardize: bool = False
    """Scale every state entry by 1 / its std over the data set (after centring on the mean), so
    that units do not decide what the encoder sees first. On for the control envs, whose entries
    differ in scale by 100x; off for GridWorld's binary layers."""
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
    negatives: Literal["batch", "walk"] = "batch"
    """Where a batch's windows come from. ``batch``: anywhere in the data set, so the negatives are
    mostly other walks (the paper's in-batch InfoNCE). ``walk``: one walk per batch, so the
    negatives share everything that stays fixed along a walk (the textured Pendulum's background)
    and only what changes within it can tell the future apart."""
    learning_rate: PositiveFloat = 1e-3
    window_stride: PositiveInt = 1
    """An epoch visits every ``window_stride``-th window start. Neighbouring windows overlap in all
    but one step; HalfCheetah's 500k states use a stride to keep an epoch affordable."""
    geodesic: Geodesic | None = None
    """What ``embed`` returns: ``null``, the encoder's z (the paper); a block, coordinates in which
    L2 distance follows the steps between states over the whole env, from shortest paths through
    the graph of the walks (``method: graph``) or learnt by TD (``method: temporal``) (README,
    'Latent geometry')."""
    min_accuracy_ratio: PositiveFloat = 3.0
    """Quality gate: ``train_cpc`` fails, writing nothing, unless the final top-1 accuracy (mean
    over k) is at least this many times chance (1 / ``batch_size``). A collapsed encoder sits at
    chance; the shipped envs reach 13-29× chance."""


class ClusterConfig(Block):
    k: Annotated[int, Field(ge=2)] = 4
    """Number of k-means clusters (the paper's figures show 4)."""
    tsne_perplexity: PositiveFloat = 30.0
    states: Annotated[int, Field(ge=2)] = 3000
    """Collected states embedded, clustered and drawn (control envs; a maze uses every free cell)."""


class DistanceConfig(Block):
    pairs: PositiveInt = 2000
    """Random pairs compared: two distinct free cells (maze), or a collected state and its goal
    state (control envs)."""
    bands: PositiveInt = 10
    """AntMaze: equal-width bands of the true distance to the goal over which the latent distance
    to the goal state is averaged (``goal.profile`` in distance.json, the figure's third panel)."""


TEXTURE_FAMILIES = ("bricks", "sand", "cloth", "wood")
"""The background families ``pcrl.textures`` draws, in the order of their ``texture`` index."""


class ProbeConfig(Block):
    """The states the texture stage renders on every family and compares (``pcrl.texture_probe``)."""

    states: Annotated[int, Field(ge=20)] = 1000
    """Probe states (θ uniform on the circle, ω uniform in ±8): half fit the linear probe, half test it."""
    instances: PositiveInt = 8
    """Background instances per family; each state is drawn over a random one of them."""
    k: Annotated[int, Field(ge=2)] = 4
    """k-means clusters of each family's embeddings (the paper's texture figure shows 4)."""
    ridge: Annotated[float, Field(ge=0)] = 1.0
    """L2 penalty of the linear probe (scikit-learn ``Ridge``'s ``alpha``)."""
    seed: Annotated[int, Field(ge=0)] = 1
    """Draws the probe states and their backgrounds, apart from the collection's."""


class TexturesConfig(Block):
    """§6.2: Pendulum from RGB frames over procedural backgrounds; CPC against an autoencoder."""

    size: Annotated[int, Field(ge=16)] = 64
    """Frames are ``size × size`` RGB."""
    train: Annotated[list[str], Field(min_length=1)] = ["bricks", "sand", "cloth"]
    """Families the collected frames are drawn over (``pcrl.textures.FAMILIES``)."""
    held_out: str = "wood"
    """The family neither encoder sees in training."""
    collect: CollectConfig = CollectConfig()
    cpc: CpcConfig = CpcConfig(encoder="conv")
    """CPC on frames (Table A.2: two 3 × 3 convolutions of stride 2, GRU context). The autoencoder
    uses the same encoder and the same budget: epochs, batch and window stride, learning rate."""
    negatives: Annotated[list[Literal["batch", "walk"]], Field(min_length=1)] = ["batch", "walk"]
    """One CPC is trained per entry, with ``cpc.negatives`` set to it (``cpc_<entry>.pt``): the
    paper's in-batch negatives, which mostly come from other walks and so other backgrounds, and
    negatives from the same walk, which share its background."""
    probe: ProbeConfig = ProbeConfig()

    @model_validator(mode="after")
    def _known_families(self) -> TexturesConfig:
        for name in [*self.train, self.held_out]:
            if name not in TEXTURE_FAMILIES:
                raise ValueError(f"{name!r} is not a texture family ({', '.join(TEXTURE_FAMILIES)})")
        if self.held_out in self.train:
            raise ValueError(f"held_out: {self.held_out!r} is also a training family")
        if self.cpc.encoder != "conv":
            raise ValueError("cpc.encoder: frames need the conv encoder")
        if self.cpc.negatives != "batch":  # each CPC's is set from the list
            raise ValueError("cpc.negatives: leave it at batch and set textures.negatives, the list of CPCs to train")
        if len(set(self.negatives)) != len(self.negatives):
            raise ValueError("negatives: an entry is listed twice")
        return self

    def cpc_configs(self) -> dict[str, CpcConfig]:
        """The CPCs to train, by name (``cpc_batch``, ``cpc_walk``)."""
        return {f"cpc_{mode}": self.cpc.model_copy(update={"negatives": mode}) for mode in self.negatives}


class PpoConfig(Block):
    preset: str | None = None
    """A key of the top-level ``ppo_presets``: its settings replace this block's (``load_params``
    merges them before validation, so runs record the values they used). None: this block as is."""
    schemes: Annotated[list[str], Field(min_length=1)]
    """Reward schemes trained, one PPO run per scheme and seed: names of ``pcrl.rewards`` (GridWorld:
    ``sparse``, ``cluster``; control envs: ``sparse``, ``hand``, ``raw``, ``embedding``), checked
    by the stages that read them (``pcrl.rewards.check_schemes``)."""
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
    """Runs trained at once on this machine, one torch thread each: worker processes (``local``),
    or the CPUs of the Ray the stage starts (``ray`` without ``RAY_ADDRESS``: ``workers ×
    ray_cpus``)."""
    backend: Literal["local", "ray"] = "local"
    """Where the runs execute (``pcrl.backends``): ``local`` worker processes, or ``ray``: one Ray
    task per (scheme, seed) on the cluster ``RAY_ADDRESS`` names, or on a Ray started here when it
    is unset (``pip install '.[ray]'``). The outputs are the same bytes either way."""
    ray_cpus: PositiveInt = 1
    """CPUs each Ray task reserves (a run uses one torch thread; more leaves room per node)."""

    EXECUTION: ClassVar[frozenset[str]] = frozenset({"workers", "backend", "ray_cpus"})
    """Where and how many at once runs execute, not what they compute: left out of what a run
    records (:meth:`recorded`), and so out of its bytes."""

    def recorded(self) -> dict[str, Any]:
        """The block as a run records it: every setting but :attr:`EXECUTION`, so the same run has
        the same bytes on either backend."""
        return self.model_dump(exclude=set(self.EXECUTION))
    cluster_first_fraction: Annotated[float, Field(gt=0, lt=1)] | None = 0.5
    """Share of ``timesteps`` the ``cluster`` scheme gives its first policy (to the goal's cluster).
    None: the share of spawn cells outside the goal's cluster (each policy gets steps in proportion
    to the start states it serves). An even split did as well or better on all three mazes (README)."""
    cluster_bonus: Annotated[float, Field(ge=0)] = 1.0
    """What the ``cluster_bonus`` scheme adds to the reward when an episode first enters the goal's
    cluster: as much as reaching the goal."""
    # Table A.4; the rest are stable-baselines3's PPO defaults.
    gamma: Probability = 0.99
    ent_coef: Annotated[float, Field(ge=0)] = 0.01
    learning_rate: PositiveFloat = 2.5e-4
    learning_rate_decay: bool = False
    """Decay the learning rate linearly to 0 over each learner's share of ``timesteps`` (rl-zoo's
    ``lin_`` schedules): the final policies stop drifting. Off: constant (Table A.4)."""
    clip_range: PositiveFloat = 0.2
    clip_range_vf: PositiveFloat | None = None
    """Clip each value update to this distance from the old value (stable-baselines' PPO2 does, at
    ``clip_range``); None: no value clipping (SB3's default)."""
    max_grad_norm: PositiveFloat = 0.5
    batch_size: PositiveInt = 128
    """Minibatch size of each gradient step (Table A.4: 128; SB3's ``batch_size``)."""
    n_steps: PositiveInt = 128
    """Rollout length per env; one update sees ``n_steps * n_envs`` steps."""
    n_epochs: PositiveInt = 10
    gae_lambda: Probability = 0.95
    net_arch: list[PositiveInt] = [64, 64]
    """Actor and critic hidden layers (Table A.4: two layers of 64)."""
    normalize_reward: bool = False
    """Scale training rewards by a running std of the return (SB3 ``VecNormalize``, rewards only):
    the shaped rewards of the control envs differ by orders of magnitude between schemes."""
    log_std_init: float = 0.0
    """Initial log std of a continuous action's Gaussian (SB3's default 0)."""

    @model_validator(mode="after")
    def _eval_fits_budget(self) -> PpoConfig:
        if (self.n_steps * self.n_envs) % self.batch_size:
            raise ValueError(
                f"n_steps * n_envs ({self.n_steps * self.n_envs}) must be a multiple of batch_size ({self.batch_size})"
            )
        return self


class EnvBlock(Block):
    """What every env block holds besides its ``kind`` and ``task``."""

    walker: WalkerSettings | None = None
    """AntMaze's pre-trained walker; ``null`` for every other kind."""

    seed: Annotated[int, Field(ge=0)] = 0
    """Drives collection, CPC training, clustering and the distance check."""
    collect: CollectConfig = CollectConfig()
    cpc: CpcConfig = CpcConfig()
    cluster: ClusterConfig = ClusterConfig()
    distance: DistanceConfig = DistanceConfig()
    ppo: PpoConfig
    textures: TexturesConfig | None = None
    """§6.2's texture study (the collect_frames, train_frames and texture stages); pendulum only."""

    @model_validator(mode="after")
    def _walker_only_for_antmaze(self) -> EnvBlock:
        if self.walker is not None and self.kind != "antmaze":  # type: ignore[attr-defined]
            raise ValueError(f"walker: only antmaze has one; set it to null for kind {self.kind!r}")  # type: ignore[attr-defined]
        if self.textures is not None and self.kind != "pendulum":  # type: ignore[attr-defined]
            raise ValueError(f"textures: only pendulum has them; set it to null for kind {self.kind!r}")  # type: ignore[attr-defined]
        return self


class GridWorldEnv(EnvBlock):
    kind: Literal["gridworld"]
    task: GridWorldConfig


class PendulumEnv(EnvBlock):
    kind: Literal["pendulum"]
    task: PendulumConfig = PendulumConfig()


class ReacherEnv(EnvBlock):
    kind: Literal["reacher"]
    task: ReacherConfig = ReacherConfig()


class HalfCheetahEnv(EnvBlock):
    kind: Literal["halfcheetah"]
    task: HalfCheetahConfig = HalfCheetahConfig()


class AntMazeEnv(EnvBlock):
    kind: Literal["antmaze"]
    task: AntMazeConfig
    walker: WalkerSettings


EnvConfig = Annotated[
    GridWorldEnv | PendulumEnv | ReacherEnv | HalfCheetahEnv | AntMazeEnv, Field(discriminator="kind")
]
"""One env block of ``params.yaml``; ``kind`` picks the environment and the schema of ``task``."""
KINDS = ("gridworld", "pendulum", "reacher", "halfcheetah", "antmaze")


class StatisticsConfig(Block):
    """Interval estimates over seeds in ``aggregate`` (``pcrl.statistics``)."""

    resamples: Annotated[int, Field(ge=100)] = 10000
    """Bootstrap resamples per interval."""
    confidence: Annotated[float, Field(gt=0, lt=1)] = 0.95
    seed: Annotated[int, Field(ge=0)] = 0
    """Seeds the resampling: the same intervals on every run."""
    success_levels: list[Probability] = [0.8, 0.9]
    """Success rates whose first crossing is reported per scheme (``steps_to`` in summary.json)."""


class Params(Block):
    env: str
    """The environment the pipeline runs on: a key of ``envs``."""
    seeds: Annotated[list[Annotated[int, Field(ge=0)]], Field(min_length=1)]
    """PPO seeds; ``train_ppo`` trains every (scheme, seed) run and keeps those whose receipts stand."""
    statistics: StatisticsConfig = StatisticsConfig()
    ppo_presets: dict[str, dict[str, Any]] = {}
    """Named sets of ``ppo`` settings an env block takes with ``ppo.preset``."""
    envs: dict[str, EnvConfig]

    @model_validator(mode="before")
    @classmethod
    def _apply_ppo_presets(cls, raw: Any) -> Any:
        """Each env's ``ppo`` block with its preset's settings merged over it."""
        if not isinstance(raw, dict) or not isinstance(raw.get("envs"), dict):
            return raw
        presets = raw.get("ppo_presets") or {}
        envs = {}
        for name, env in raw["envs"].items():
            ppo = env.get("ppo") if isinstance(env, dict) else None
            preset = ppo.get("preset") if isinstance(ppo, dict) else None
            if preset is not None:
                if preset not in presets or not isinstance(presets[preset], dict):
                    known = ", ".join(map(repr, presets)) or "none"
                    raise ValueError(f"envs.{name}.ppo.preset: {preset!r} is not one of ppo_presets ({known})")
                env = {**env, "ppo": {**ppo, **presets[preset]}}
            envs[name] = env
        return {**raw, "envs": envs}

    @model_validator(mode="after")
    def _env_is_known(self) -> Params:
        if self.env not in self.envs:
            raise ValueError(f"env: unknown environment {self.env!r}; known: {', '.join(self.envs)}")
        return self

    @property
    def active(self) -> GridWorldEnv | PendulumEnv | ReacherEnv | HalfCheetahEnv | AntMazeEnv:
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


def _first_problem(err: ValidationError, raw: dict[str, Any]) -> str:
    # Errors inside the active env are the ones that matter; report those first.
    active = [e for e in err.errors() if e["loc"][:2] == ("envs", raw.get("env"))]
    problem = (active or err.errors())[0]
    # Pydantic puts a union's tag into the path: the env block's ``kind`` (envs.X.<kind>.key) and
    # the geodesic ``method`` (....geodesic.<method>.key). Drop them.
    path = problem["loc"]
    loc = [
        str(p)
        for i, p in enumerate(path)
        if not ((i == 2 and p in KINDS) or (i > 0 and path[i - 1] == "geodesic" and p in GEODESIC_METHODS))
    ]
    msg = problem["msg"].removeprefix("Value error, ")
    if problem["type"] == "union_tag_invalid":
        msg = f"{problem['ctx']['tag']!r} is not one of {problem['ctx']['expected_tags']}"
    if not loc:  # a top-level check: its message starts with the key
        return msg
    if (
        "input" in problem
        and problem["type"] not in ("missing", "value_error")
        and not isinstance(problem["input"], (dict, list))
    ):
        msg += f" (got {problem['input']!r})"
    return f"{'.'.join(loc)}: {msg}"
