"""The blocks of ``params.yaml`` that every env kind shares: every key typed, bounded and documented.

A kind's own ``task`` block lives in its module (:mod:`pcrl.envs`); the whole file is read by
:func:`pcrl.params.load_params`. This module imports nothing else of the project but its errors,
so that every layer can read its settings.
"""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, model_validator

PositiveInt = Annotated[int, Field(gt=0)]
PositiveFloat = Annotated[float, Field(gt=0)]
Probability = Annotated[float, Field(ge=0, le=1)]
Pair = Annotated[list[float], Field(min_length=2, max_length=2)]
"""Two numbers, e.g. a point ``[x, y]`` (a list: YAML has no tuples)."""


class Block(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


def check_whole_rollouts(rollout: int, batch_size: int, **budgets: int) -> None:
    """Raises a ValueError naming the key unless ``batch_size`` divides a rollout (``n_steps *
    n_envs`` steps, what one PPO update learns from) and each budget is whole rollouts: SB3 trains
    whole rollouts, so a budget between two would train the next one up."""
    if rollout % batch_size:
        raise ValueError(f"batch_size: {batch_size} does not divide n_steps * n_envs ({rollout})")
    for key, steps in budgets.items():
        if steps % rollout:
            below = steps // rollout * rollout
            near = f"{below} or {below + rollout}" if below else str(rollout)
            raise ValueError(
                f"{key}: {steps} is not a whole number of rollouts (n_steps * n_envs = {rollout}); try {near}"
            )


class WalkerSettings(Block):
    """Pre-training of AntMaze's direction-conditioned walker (Appendix A.1; :mod:`pcrl.walker`)."""

    seed: Annotated[int, Field(ge=0)]
    timesteps: PositiveInt
    """Environment steps of the walker's PPO, a whole number of rollouts (``n_steps * n_envs``; the
    budgets tried: docs/design.md, AntMaze)."""
    n_envs: PositiveInt
    learning_rate: PositiveFloat
    n_steps: PositiveInt
    """Rollout length per env per update (so ``n_envs * n_steps`` samples per update)."""
    batch_size: PositiveInt
    n_epochs: PositiveInt
    gamma: Probability
    gae_lambda: Probability
    clip_range: PositiveFloat
    ent_coef: Annotated[float, Field(ge=0)]
    max_grad_norm: PositiveFloat
    log_std_init: float
    net_arch: list[PositiveInt]
    """Hidden sizes of both the actor and the critic (tanh)."""
    norm_obs: bool
    norm_reward: bool
    clip_obs: PositiveFloat
    command_every: PositiveInt
    """Steps between redraws of the commanded direction, so that it learns to turn."""
    episode_steps: PositiveInt
    ctrl_cost: Annotated[float, Field(ge=0)]
    healthy_reward: Annotated[float, Field(ge=0)]
    healthy_z: Pair
    """Torso heights that count as healthy; outside them a training episode ends."""
    min_up: Annotated[float, Field(ge=-1, le=1)]
    """Also a fall: the torso's up axis below this z component (0: tilted past 90°, e.g. flipped at
    a healthy height, which Ant-v5's height test misses)."""
    quality_steps: PositiveInt
    """Steps per direction of the quality check (8 fixed directions)."""
    quality_switch_every: PositiveInt
    """The quality check also counts falls when the command changes this often (AntMaze's K)."""
    integrator: Literal["rk4", "euler", "implicit", "implicitfast"]
    """MuJoCo's integrator for the Ant, on the open floor and in the maze (``ant.xml``'s own is
    RK4; what each costs and how each walks: docs/design.md, AntMaze)."""

    @model_validator(mode="after")
    def _whole_rollouts(self) -> WalkerSettings:
        check_whole_rollouts(self.n_steps * self.n_envs, self.batch_size, timesteps=self.timesteps)
        return self


class CollectConfig(Block):
    trajectories: PositiveInt
    """Random-exploration trajectories, each started from a fresh reset (Table A.2)."""
    steps: PositiveInt
    """Steps per trajectory (Table A.2). Exploration walks through the goal: it does not end them."""
    hold_steps: PositiveInt
    """Each random action is repeated for this many steps (AntMaze: a memoryless direction per
    step covers a few metres only)."""


class ExploreConfig(CollectConfig):
    """An env's random exploration (the collect stage): the data set, and how it is walked."""

    lockstep: PositiveInt
    """Trajectories walked together in fixed groups (``pcrl.data.exploration``): AntMaze steps a
    group with one walker pass and one simulator call; a group's size can move the walker's last
    bits (a batch's rows are summed in the BLAS kernel's blocks), so it belongs to the data set."""
    workers: PositiveInt
    """Processes walking groups at once; the data set is the same bytes for any number."""


class GeodesicConfig(Block):
    """Global distances from the walks (``pcrl.representation.geodesic``): shortest paths through the graph of
    collected states, fitted by a head on z. ``cpc.geodesic: null`` is the paper's setting, the CPC
    embedding itself."""

    method: Literal["graph"]
    """``graph``: this block. ``temporal``: :class:`TemporalConfig`, for envs whose states never
    recur. ``qrl``: :class:`QrlConfig`."""
    states: Annotated[int, Field(ge=10)]
    """At most this many collected rows become nodes: every m-th row of each walk, m as small as
    allows; identical states count once (a GridWorld keeps every row and has one node per cell).
    Where states never recur every kept row is a node, and memory and time grow with its square
    (the graph's distances are dense): keep it near 8,000 there."""
    neighbours: Annotated[int, Field(ge=0)]
    """Latent nearest neighbours each node is also joined to, at their latent distance in steps: 0
    where states recur exactly (GridWorld: the walks' own edges join every cell); more where they
    never do (continuous envs), to join walks that pass the same place."""
    dimensions: PositiveInt
    """Coordinates the head outputs."""
    fit_steps: PositiveInt
    """Adam steps fitting the head (each on 4096 random node pairs)."""


class TemporalConfig(Block):
    """Global distances learnt from the walks (``pcrl.representation.geodesic.fit_temporal``): a head on z trained
    so that the L2 distance between two states' outputs is the number of steps between them (a
    Hilbert representation fitted by expectile TD, Park et al. 2024). For continuous envs, where
    the walks never visit a state twice and the graph of ``method: graph`` has no shared nodes."""

    method: Literal["temporal"]
    dimensions: PositiveInt
    """Coordinates the head outputs."""
    fit_steps: PositiveInt
    """Adam steps fitting the head."""
    batch_size: Annotated[int, Field(ge=2)]
    """(state, goal) pairs per step."""
    learning_rate: PositiveFloat
    discount: Annotated[float, Field(gt=0, lt=1)]
    """Of the TD target -1 + discount × V(s', g); also the geometric law of a goal's offset along the
    walk (mean 1 / (1 - discount) steps)."""
    expectile: Annotated[float, Field(ge=0.5, lt=1)]
    """Weight of TD errors that say the goal is nearer than V thinks: above 0.5 the fit follows the
    shortest of the random walks' paths rather than their average."""
    future_goals: Probability
    """Share of goals drawn from the same walk's future; the rest are random collected states."""
    target_rate: Annotated[float, Field(gt=0, le=1)]
    """Polyak rate of the target head the TD targets come from."""


class QrlConfig(Block):
    """Global distances learnt from the walks by quasimetric RL's objective
    (``pcrl.representation.geodesic.fit_qrl``; Wang et al. 2023): spread random pairs of collected
    states as far apart as they go while every step of a walk stays within one unit (a dual
    variable enforces it). The largest distances that respect every observed step are the
    shortest paths, so no graph search and no TD is needed. The head's distance is the L2 one
    every later stage reads: a metric, the symmetric case of QRL's quasimetrics (docs/latent-geometry.md)."""

    method: Literal["qrl"]
    dimensions: PositiveInt
    """Coordinates the head outputs."""
    fit_steps: PositiveInt
    """Adam steps fitting the head."""
    batch_size: Annotated[int, Field(ge=2)]
    """Steps of the walks, and as many random pairs of states, per Adam step."""
    learning_rate: PositiveFloat
    margin: PositiveFloat
    """ε: the mean squared excess of a walk's step over one unit that the dual variable allows."""


def _geodesic_method(value: Any) -> str:
    if isinstance(value, dict):
        return value.get("method", "graph")
    return getattr(value, "method", "graph")


GEODESIC_METHODS = ("graph", "temporal", "qrl")
Geodesic = Annotated[
    Annotated[GeodesicConfig, Tag("graph")]
    | Annotated[TemporalConfig, Tag("temporal")]
    | Annotated[QrlConfig, Tag("qrl")],
    Discriminator(_geodesic_method),
]


class CpcConfig(Block):
    encoder: Literal["mlp", "conv"]
    """``mlp``: 2 fully connected layers (Table A.2, GridWorld). ``conv``: 2 convolutions, kernel 3,
    stride 2 (Table A.2, the other envs), over the grid's layers or along a state vector, then a
    linear layer to z. Every env defaults to ``mlp`` (docs/design.md)."""
    hidden_dim: PositiveInt
    embedding_dim: PositiveInt
    """Size of z, the encoder output (Table A.2: 64)."""
    standardize: bool
    """Scale every state entry by 1 / its std over the data set (after centring on the mean), so
    that units do not decide what the encoder sees first. On for the control envs, whose entries
    differ in scale by 100x; off for GridWorld's binary layers."""
    normalize_embedding: bool
    """Put z on the unit sphere. The bilinear score z^T W_k c can then express -||z - u||^2 up to a
    constant, so distances between embeddings follow the dynamics; without it the score can use
    the norm of z and L2 distances lose their meaning (docs/design.md)."""
    context_dim: PositiveInt
    """Size of the GRU context c_t (Table A.2: 256)."""
    context_length: PositiveInt
    """n: steps summarised by the GRU (Table A.2)."""
    predict_length: PositiveInt
    """K: future steps predicted from c_t, one W_k each (Table A.2)."""
    epochs: PositiveInt
    """Passes over every window start of the data set (Table A.2)."""
    batch_size: Annotated[int, Field(ge=2)]
    """Windows per batch; the other windows of the batch are the negatives."""
    negatives: Literal["batch", "walk"]
    """Where a batch's windows come from. ``batch``: anywhere in the data set, so the negatives are
    mostly other walks (the paper's in-batch InfoNCE). ``walk``: one walk per batch, so the
    negatives share everything that stays fixed along a walk (the textured Pendulum's background)
    and only what changes within it can tell the future apart."""
    learning_rate: PositiveFloat
    window_stride: PositiveInt
    """An epoch visits every ``window_stride``-th window start. Neighbouring windows overlap in all
    but one step; HalfCheetah's 500k states use a stride to keep an epoch affordable."""
    geodesic: Geodesic | None
    """What ``embed`` returns: ``null``, the encoder's z (the paper); a block, coordinates in which
    L2 distance follows the steps between states over the whole env, from shortest paths through
    the graph of the walks (``method: graph``), learnt by TD (``method: temporal``) or by
    quasimetric RL's objective (``method: qrl``) (docs/latent-geometry.md)."""
    held_out: Annotated[float, Field(gt=0, lt=1)]
    """Share of the trajectories (whole ones, drawn with the env's seed) CPC never trains on: the
    quality gate reads the accuracy on their windows (``held_out_*`` in ``cpc.json``)."""
    min_accuracy_ratio: PositiveFloat
    """Quality gate: training fails, writing nothing, unless the final top-1 accuracy (mean over k)
    on the held-out trajectories' windows is at least this many times chance (1 / batch). A
    collapsed encoder sits at chance; what the shipped envs reach: docs/reproducibility.md,
    quality gates."""


class ClusterConfig(Block):
    k: Annotated[int, Field(ge=2)]
    """Number of k-means clusters (the paper's figures show 4)."""
    tsne_perplexity: PositiveFloat
    states: Annotated[int, Field(ge=2)]
    """Collected states embedded, clustered and drawn (control envs; a maze uses every free cell)."""


class DistanceConfig(Block):
    pairs: PositiveInt
    """Random pairs compared: two distinct free cells (maze), or a collected state and its goal
    state (control envs)."""
    bands: PositiveInt
    """AntMaze: equal-width bands of the true distance to the goal over which the latent distance
    to the goal state is averaged (``goal.profile`` in distance.json, the figure's third panel)."""


class OnlineConfig(Block):
    """The online schemes (``embedding_online``, ``potential_online``): CPC, with the env's ``cpc``
    settings, trained on the agent's own episodes while PPO learns (:mod:`pcrl.representation.online`)."""

    every: PositiveInt
    """PPO rollouts between two training rounds."""
    steps: PositiveInt
    """CPC batches per round."""
    episodes: Annotated[int, Field(ge=2)]
    """The agent's most recent finished episodes a round trains on and measures with."""
    held_out: Annotated[float, Field(gt=0, le=0.5)]
    """Share of the finished episodes (every ``1 / held_out``-th) held out for the quality gate."""
    head_every: PositiveInt
    """Where the env has a head (``cpc.geodesic``): passing rounds between two fits of it, each
    from scratch on the kept episodes."""
    head_steps: PositiveInt
    """The head fit's steps online (in place of ``cpc.geodesic.fit_steps``)."""
    min_accuracy_ratio: PositiveFloat
    """The gate's mark: a round's held-out top-1 accuracy (mean over k) this many times chance
    (the offline gate's is ``cpc.min_accuracy_ratio``)."""


TEXTURE_FAMILIES = ("bricks", "sand", "cloth", "wood")
"""The background families ``pcrl.envs.textures`` draws, in the order of their ``texture`` index."""


class ProbeConfig(Block):
    """The states the texture stage renders on every family and compares (``pcrl.analysis.texture_probe``)."""

    states: Annotated[int, Field(ge=20)]
    """Probe states (θ uniform on the circle, ω uniform in ±8): half fit the linear probe, half test it."""
    instances: PositiveInt
    """Background instances per family; each state is drawn over a random one of them."""
    k: Annotated[int, Field(ge=2)]
    """k-means clusters of each family's embeddings (the paper's texture figure shows 4)."""
    ridge: Annotated[float, Field(ge=0)]
    """L2 penalty of the linear probe (scikit-learn ``Ridge``'s ``alpha``)."""
    seed: Annotated[int, Field(ge=0)]
    """Draws the probe states and their backgrounds, apart from the collection's."""


class TexturesConfig(Block):
    """§6.2: Pendulum from RGB frames over procedural backgrounds; CPC against an autoencoder."""

    size: Annotated[int, Field(ge=16)]
    """Frames are ``size × size`` RGB."""
    train: Annotated[list[str], Field(min_length=1)]
    """Families the collected frames are drawn over (``pcrl.envs.textures.FAMILIES``)."""
    held_out: str
    """The family neither encoder sees in training."""
    collect: CollectConfig
    cpc: CpcConfig
    """CPC on frames (Table A.2: two 3 × 3 convolutions of stride 2, GRU context). The autoencoder
    uses the same encoder and the same budget: epochs, batch and window stride, learning rate."""
    negatives: Annotated[list[Literal["batch", "walk"]], Field(min_length=1)]
    """One CPC is trained per entry, with ``cpc.negatives`` set to it (``cpc_<entry>.pt``): the
    paper's in-batch negatives, which mostly come from other walks and so other backgrounds, and
    negatives from the same walk, which share its background."""
    probe: ProbeConfig

    @model_validator(mode="after")
    def _known_families(self) -> TexturesConfig:
        for key, name in [*(("train", name) for name in self.train), ("held_out", self.held_out)]:
            if name not in TEXTURE_FAMILIES:
                raise ValueError(f"{key}: {name!r} is not a texture family ({', '.join(TEXTURE_FAMILIES)})")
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
    preset: str | None
    """A key of the top-level ``ppo_presets``: its settings replace this block's (``load_params``
    merges them before validation, so runs record the values they used). None: this block as is."""
    schemes: Annotated[list[str], Field(min_length=1)]
    """Reward schemes trained, one PPO run per scheme and seed: names of ``pcrl.rl.rewards`` (GridWorld:
    ``sparse``, ``cluster``; control envs: ``sparse``, ``hand``, ``raw``, ``embedding``), checked
    by the stages that read them (``pcrl.rl.rewards.check_schemes``)."""
    timesteps: PositiveInt
    """Environment steps per run, a whole number of rollouts (``n_steps * n_envs``): exactly what
    every scheme trains (the ``cluster`` scheme splits them between its two policies)."""
    eval_every: PositiveInt
    """Environment steps between evaluations on the sparse task (the learning curve), a whole number
    of rollouts; the run is also evaluated at step 0 and at its end (:attr:`eval_steps`)."""

    eval_episodes: PositiveInt
    """Episodes per evaluation, from a fixed set of random spawns."""
    eval_deterministic: bool
    """Evaluate the most likely action (SB3's convention) rather than a sampled one."""
    n_envs: PositiveInt
    workers: Annotated[int, Field(ge=1, le=256)]
    """Runs trained at once on this machine, one torch thread each: worker processes (``local``),
    or the CPUs of the Ray the stage starts (``ray`` without ``RAY_ADDRESS``: ``workers ×
    ray_cpus``). At most 256 (a process each: more than any one machine has cores for)."""
    backend: Literal["local", "ray"]
    """Where the runs execute (``pcrl.rl.backends``): ``local`` worker processes, or ``ray``: one Ray
    task per (scheme, seed) on the cluster ``RAY_ADDRESS`` names, or on a Ray started here when it
    is unset (``pip install '.[ray]'``). The outputs are the same bytes either way."""
    ray_cpus: PositiveInt
    """CPUs each Ray task reserves (a run uses one torch thread; more leaves room per node)."""

    EXECUTION: ClassVar[frozenset[str]] = frozenset({"workers", "backend", "ray_cpus"})
    """Where and how many at once runs execute, not what they compute: left out of what a run
    records (:meth:`recorded`), and so out of its bytes."""

    def recorded(self) -> dict[str, Any]:
        """The block as a run records it: every setting but :attr:`EXECUTION`, so the same run has
        the same bytes on either backend."""
        return self.model_dump(exclude=set(self.EXECUTION))
    cluster_first_fraction: Annotated[float, Field(gt=0, lt=1)] | None
    """Share of ``timesteps`` the ``cluster`` scheme gives its first policy (to the goal's cluster).
    None: the share of spawn cells outside the goal's cluster (each policy gets steps in proportion
    to the start states it serves). An even split did as well or better on all three mazes (docs/results.md)."""
    cluster_bonus: Annotated[float, Field(ge=0)]
    """What the ``cluster_bonus`` scheme adds to the reward when an episode first enters the goal's
    cluster: as much as reaching the goal."""
    input: Literal["observation", "centred"]
    """What the policy and value networks see: the env's ``observation`` as it is (the paper), or
    (maze kinds) the map ``centred``: minus its mean over the free cells, so that the constant wall
    and goal layers are 0 and the agent's cell is what varies (``pcrl.rl.ppo.policy_input``)."""
    potential_scale: Annotated[float, Field(gt=0, le=1000)]
    """Φ at the goal of the ``potential`` and ``oracle`` schemes: Φ falls linearly with the
    distance to the goal from this to 0 at the farthest state (``pcrl.rl.rewards.potential``). At
    most 1,000, a thousand times the goal's reward (10 ships): far beyond that the value loss
    overflows (1e25 made it inf)."""
    value_loss: Literal["sb3", "ppo2"]
    """The value term of the loss (:mod:`pcrl.rl.ppo2`): ``sb3``, SB3's squared error of the
    (clipped) prediction; ``ppo2``, stable-baselines' PPO2: half the larger of the clipped and
    unclipped squared errors."""
    # Table A.4; the rest are stable-baselines3's PPO defaults.
    gamma: Probability
    ent_coef: Annotated[float, Field(ge=0)]
    learning_rate: PositiveFloat
    learning_rate_decay: bool
    """Decay the learning rate linearly to 0 over each learner's share of ``timesteps`` (rl-zoo's
    ``lin_`` schedules): the final policies stop drifting. Off: constant (Table A.4)."""
    clip_range: PositiveFloat
    clip_range_vf: PositiveFloat | None
    """Clip each value update to this distance from the old value (stable-baselines' PPO2 does, at
    ``clip_range``); None: no value clipping (SB3's default)."""
    max_grad_norm: PositiveFloat
    batch_size: PositiveInt
    """Minibatch size of each gradient step (Table A.4: 128; SB3's ``batch_size``)."""
    n_steps: PositiveInt
    """Rollout length per env; one update sees ``n_steps * n_envs`` steps."""
    n_epochs: PositiveInt
    gae_lambda: Probability
    net_arch: list[PositiveInt]
    """Actor and critic hidden layers (Table A.4: two layers of 64)."""
    normalize_reward: bool
    """Scale training rewards by a running std of the return (SB3 ``VecNormalize``, rewards only):
    the shaped rewards of the control envs differ by orders of magnitude between schemes."""
    log_std_init: float
    """Initial log std of a continuous action's Gaussian (SB3's default 0)."""

    @property
    def rollout(self) -> int:
        """Environment steps of one rollout of a learner, what each PPO update learns from."""
        return self.n_steps * self.n_envs

    @property
    def eval_steps(self) -> list[int]:
        """The run's steps at each evaluation after the one at step 0: every ``eval_every``, and
        ``timesteps`` last."""
        return [*range(self.eval_every, self.timesteps, self.eval_every), self.timesteps]

    @model_validator(mode="after")
    def _budgets_are_whole_rollouts(self) -> PpoConfig:
        check_whole_rollouts(self.rollout, self.batch_size, timesteps=self.timesteps, eval_every=self.eval_every)
        return self


class EnvBlock(Block):
    """What every env block holds besides its ``kind`` and ``task`` (a kind's module subclasses
    it with both, :mod:`pcrl.envs.kind`)."""

    HAS_WALKER: ClassVar[bool] = False
    """Whether the kind steps with a pre-trained walker (its block then has a ``walker``)."""
    HAS_TEXTURES: ClassVar[bool] = False
    """Whether the kind has §6.2's texture study (its block may then have ``textures``)."""

    walker: WalkerSettings | None
    """AntMaze's pre-trained walker; ``null`` for every other kind."""

    seed: Annotated[int, Field(ge=0)]
    """Drives collection, CPC training, clustering and the distance check."""
    collect: ExploreConfig
    cpc: CpcConfig
    cluster: ClusterConfig
    distance: DistanceConfig
    ppo: PpoConfig
    online: OnlineConfig | None
    """The online schemes' rounds; ``null`` where no online scheme is listed."""
    textures: TexturesConfig | None
    """§6.2's texture study (the collect_frames, train_frames and texture stages); pendulum only."""

    @model_validator(mode="before")
    @classmethod
    def _walker_and_textures_fit_the_kind(cls, raw: Any) -> Any:
        """Checked before the blocks themselves: a block the kind has no use for is the problem."""
        if isinstance(raw, dict):
            kind = raw.get("kind", "?")
            if raw.get("walker") is not None and not cls.HAS_WALKER:
                raise ValueError(f"walker: kind {kind!r} has no walker; set it to null")
            if raw.get("textures") is not None and not cls.HAS_TEXTURES:
                raise ValueError(f"textures: kind {kind!r} has no texture study; set it to null")
        return raw


class StatisticsConfig(Block):
    """Interval estimates over seeds in ``aggregate`` (``pcrl.analysis.statistics``)."""

    resamples: Annotated[int, Field(ge=100)]
    """Bootstrap resamples per interval."""
    confidence: Annotated[float, Field(gt=0, lt=1)]
    seed: Annotated[int, Field(ge=0)]
    """Seeds the resampling: the same intervals on every run."""
    success_levels: list[Probability]
    """Success rates whose first crossing is reported per scheme (``steps_to`` in summary.json)."""

