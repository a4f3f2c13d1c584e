"""Global latent distances from local experience: shortest paths through the graph of collected
states, distilled into the embedding (docs/latent-geometry.md).

CPC trained on short random walks orders states well within a walk's reach and saturates beyond
it: on the unit sphere everything far away is about equally far, and on a long winding maze the
far end can look closer than the middle. What the walks do know for sure is which state followed
which. So the collected states become the nodes of a graph (identical states, e.g. GridWorld cells
visited again, are one node), consecutive states of a walk are joined by an edge of the steps
between them, and — where states never recur, as in continuous envs — each node is also joined to
its ``neighbours`` nearest nodes in the CPC latent, at their latent distance converted to steps
(the latent distance per step along the walks' own edges). Shortest paths through that graph are
temporal distances between any two states (the graph of semi-parametric topological memory,
Savinov et al. 2018, and of search on the replay buffer, Eysenbach et al. 2019). A small MLP head
on z is then fitted so that L2 distances between its outputs match them (metric MDS), scaled to a
diameter of 2, the unit sphere's, so that a reward of minus a squared distance keeps its scale.

Where states never recur (AntMaze: no two collected states are the same), the graph has to join
walks by latent nearest neighbours, and those cross thin walls. ``method: temporal`` learns the
steps between states instead (:func:`fit_temporal`): a head φ on z with V(s, g) = -‖φ(s) - φ(g)‖
trained by expectile TD towards -1 + γ V(s', g) over the walks' own transitions, goals drawn from
the same walk's future and from anywhere (the Hilbert representations of Park et al. 2024). The
expectile makes V follow the shortest way any walk found rather than the walks' average, and the
TD targets chain walks that pass near each other without a nearest-neighbour edge.

``method: qrl`` learns the same steps by quasimetric RL's objective instead (:func:`fit_qrl`,
Wang et al. 2023): no TD and no graph, only two facts of the walks: a step moves at most one
unit, and any two states are as far apart as that allows. Maximising the distance of random pairs
under the constraint that every observed step stays within one unit is solved by the shortest
paths; the head's L2 distance is a metric, the symmetric case of QRL's quasimetric (the mazes'
moves can be undone).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import torch
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components, shortest_path
from sklearn.neighbors import kneighbors_graph
from torch import nn
from tqdm.auto import trange

from pcrl.config import GeodesicConfig, QrlConfig, TemporalConfig
from pcrl.errors import ConfigError

HEAD_WIDTH = 128
PAIRS_PER_STEP = 4096
"""Node pairs drawn per Adam step of the head's fit."""
TEMPORAL_WIDTH = 256
DIAMETER_SAMPLE = 4096
"""Collected states over which the temporal head's diameter is measured and scaled to 2."""


class Standardize(nn.Module):
    """(z - mean) × scale per entry, both fixed buffers set from the data before a fit."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("scale", torch.ones(dim))

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        return (z - self.mean) * self.scale


def make_head(embedding_dim: int, cfg: GeodesicConfig | TemporalConfig | QrlConfig) -> nn.Module:
    """The MLP z -> geodesic coordinates."""
    if cfg.method == "graph":
        return nn.Sequential(
            nn.Linear(embedding_dim, HEAD_WIDTH),
            nn.ReLU(),
            nn.Linear(HEAD_WIDTH, HEAD_WIDTH),
            nn.ReLU(),
            nn.Linear(HEAD_WIDTH, cfg.dimensions),
        )
    return nn.Sequential(
        Standardize(embedding_dim),
        nn.Linear(embedding_dim, TEMPORAL_WIDTH),
        nn.GELU(),
        nn.Linear(TEMPORAL_WIDTH, TEMPORAL_WIDTH),
        nn.GELU(),
        nn.Linear(TEMPORAL_WIDTH, cfg.dimensions),
    )


@dataclass(frozen=True)
class StateGraph:
    """Distinct collected states and the shortest paths between them."""

    z: np.ndarray
    """Each node's embedding ``(N, E)``."""
    distances: np.ndarray
    """Shortest-path length in steps between every two nodes ``(N, N)``."""


def subsample(episode: np.ndarray, states: int) -> tuple[np.ndarray, np.ndarray]:
    """Every m-th row of each walk, m the smallest stride that keeps at most ``states`` rows.

    Returns:
        The kept rows, and for each the steps from the previous kept row of its walk (0 at a walk's
        first kept row: no edge).
    """
    stride = -(-len(episode) // states)  # ceil
    start = np.r_[True, episode[1:] != episode[:-1]]
    position = np.arange(len(episode)) - np.maximum.accumulate(np.where(start, np.arange(len(episode)), 0))
    rows = np.flatnonzero(position % stride == 0)
    gap = np.r_[0, np.diff(rows)]
    gap[np.r_[True, episode[rows[1:]] != episode[rows[:-1]]]] = 0
    return rows, gap


def state_graph(obs: np.ndarray, z: np.ndarray, gap: np.ndarray, neighbours: int) -> StateGraph:
    """The graph over states ``obs (R, *shape)`` with embeddings ``z (R, E)``, in walk order as
    :func:`subsample` keeps them (row r is ``gap[r]`` steps after row r - 1 of its walk, 0: first of
    a walk), plus ``neighbours`` latent nearest-neighbour edges per node.

    Raises:
        ConfigError: the graph falls into pieces (a distance between them would be made up).
    """
    flat = obs.reshape(len(obs), -1)
    _, first, node_of = np.unique(flat, axis=0, return_index=True, return_inverse=True)
    node_of = node_of.ravel()
    n = len(first)
    walk = gap > 0
    a, b, w = node_of[np.flatnonzero(walk) - 1], node_of[walk], gap[walk].astype(np.float64)
    graph = _symmetric_min(coo_matrix((w, (a, b)), shape=(n, n)), n, a != b)
    if neighbours >= n:
        raise ConfigError(f"cpc.geodesic.neighbours: {neighbours} neighbours need more than the {n} distinct states")
    if neighbours > 0:
        zn = z[first].astype(np.float64)
        per_step = np.median(np.linalg.norm(zn[a] - zn[b], axis=1) / w) if len(w) else 1.0
        near = kneighbors_graph(zn, neighbours, mode="distance")
        near.data /= max(per_step, 1e-12)
        graph = _csr_min(graph, near.maximum(near.T))
    pieces, _ = connected_components(graph, directed=False)
    if pieces > 1:
        raise ConfigError(
            f"cpc.geodesic.neighbours: the graph of collected states falls into {pieces} pieces at"
            f" {neighbours} latent neighbours per state; raise it (or collect walks that cover the env)"
        )
    return StateGraph(z=z[first], distances=shortest_path(graph, method="D", directed=False))


def _symmetric_min(edges: coo_matrix, n: int, keep: np.ndarray) -> csr_matrix:
    """The shortest of the parallel edges, both ways; self-loops dropped."""
    rows, cols, w = edges.row[keep], edges.col[keep], edges.data[keep]
    rows, cols = np.r_[rows, cols], np.r_[cols, rows]
    w = np.r_[w, w]
    order = np.lexsort((w, cols, rows))
    rows, cols, w = rows[order], cols[order], w[order]
    first = np.r_[True, (rows[1:] != rows[:-1]) | (cols[1:] != cols[:-1])]
    return csr_matrix((w[first], (rows[first], cols[first])), shape=(n, n))


def _csr_min(x: csr_matrix, y: csr_matrix) -> csr_matrix:
    """Elementwise minimum over the union of two sparse graphs' edges."""
    x, y = x.tocoo(), y.tocoo()
    merged = coo_matrix((np.r_[x.data, y.data], (np.r_[x.row, y.row], np.r_[x.col, y.col])), shape=x.shape)
    return _symmetric_min(merged, x.shape[0], np.ones(len(merged.data), bool))


@dataclass(frozen=True)
class GeodesicFit:
    states: int
    """Distinct states, the graph's nodes."""
    diameter: float
    """Largest graph distance, in steps."""
    stress: float
    """How far the head's distances on the nodes are from the graph's: sqrt(Σ(d_head - d)² / Σ d²)."""


def fit_geodesic(head: nn.Module, z: np.ndarray, distances: np.ndarray, cfg: GeodesicConfig, seed: int) -> GeodesicFit:
    """Fits ``head`` (from :func:`make_head`) so that L2 distances between its outputs on the nodes'
    embeddings ``z (N, E)`` match the graph ``distances (N, N)``, scaled to a diameter of 2."""
    diameter = float(distances.max())
    target = torch.from_numpy((distances * (2.0 / diameter)).astype(np.float32))
    x = torch.from_numpy(z.astype(np.float32))
    torch.manual_seed(seed)
    draw = torch.Generator().manual_seed(seed)
    optimizer = torch.optim.Adam(head.parameters(), lr=1e-3)
    for _ in range(cfg.fit_steps):
        i, j = torch.randint(len(x), (2, PAIRS_PER_STEP), generator=draw)
        y = head(x)
        dist = ((y[i] - y[j]).square().sum(dim=1) + 1e-12).sqrt()  # smooth at i == j
        loss = (dist - target[i, j]).square().mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    with torch.no_grad():
        y = head(x)
        fitted = torch.cdist(y, y)
    stress = float(torch.sqrt((fitted - target).square().sum() / target.square().sum()))
    return GeodesicFit(states=len(x), diameter=diameter, stress=stress)


@dataclass(frozen=True)
class TemporalFit:
    diameter: float
    """Largest head distance between collected states before scaling to 2, in (discounted) steps."""
    loss: float
    """Expectile TD loss, mean over the last 1 % of the steps."""


def walk_ends(episode: np.ndarray) -> np.ndarray:
    """For each row, the index of its walk's last row."""
    n = len(episode)
    last = np.r_[np.flatnonzero(episode[1:] != episode[:-1]), n - 1]
    return np.repeat(last, np.diff(np.r_[-1, last]))


def _distance(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    return ((a - b).square().sum(dim=-1) + 1e-6).sqrt()  # smooth at a == b


def _walk_rows(
    head: nn.Module, z: np.ndarray, episode: np.ndarray, method: str
) -> tuple[np.ndarray, np.ndarray, torch.Tensor]:
    """What a fit over the walks starts from: each row's last row of its walk, the rows with a next
    step, and ``z`` as a tensor; the head's input normaliser set to ``z``'s mean and spread.

    Raises:
        ConfigError: no walk has two steps.
    """
    last = walk_ends(episode)
    movers = np.flatnonzero(np.arange(len(z)) < last)  # rows with a next step in their walk
    if len(movers) == 0:
        raise ConfigError(f"cpc.geodesic: the {method} fit needs walks of at least two steps")
    x = torch.from_numpy(z.astype(np.float32))
    with torch.no_grad():
        head[0].mean.copy_(x.mean(dim=0))
        head[0].scale.copy_(1 / (x.std(dim=0) + 1e-6))
    return last, movers, x


def _scale_to_diameter_two(head: nn.Module, x: torch.Tensor, rng: np.random.Generator) -> float:
    """Scales the head's output so that :data:`DIAMETER_SAMPLE` collected states span a diameter
    of 2; returns the diameter before, in the fit's own units (steps)."""
    with torch.no_grad():
        y = head(x[rng.permutation(len(x))[:DIAMETER_SAMPLE]])
        diameter = float(torch.cdist(y, y).max())
        head[-1].weight.mul_(2 / diameter)
        head[-1].bias.mul_(2 / diameter)
    return diameter


def fit_temporal(
    head: nn.Module, z: np.ndarray, episode: np.ndarray, cfg: TemporalConfig, seed: int, progress: bool = True
) -> TemporalFit:
    """Fits ``head`` (from :func:`make_head`, ``method: temporal``) on the embeddings ``z (N, E)`` of
    collected walks (``episode (N,)``, rows in walk order) so that ‖head(z_s) - head(z_g)‖ is the
    number of steps from s to g; then scales it so that the collected states span a diameter of 2.

    Raises:
        ConfigError: no walk has two steps.
    """
    last, movers, x = _walk_rows(head, z, episode, "temporal")
    target = copy.deepcopy(head).requires_grad_(False)
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    optimizer = torch.optim.Adam(head.parameters(), lr=cfg.learning_rate)
    losses = []
    for _ in trange(cfg.fit_steps, desc="geodesic", unit="batch", disable=not progress, mininterval=2):
        s = movers[rng.integers(len(movers), size=cfg.batch_size)]
        future = np.minimum(s + rng.geometric(1 - cfg.discount, size=len(s)) - 1, last[s])
        g = np.where(rng.random(len(s)) < cfg.future_goals, future, rng.integers(len(z), size=len(s)))
        reached = torch.from_numpy(g == s)
        with torch.no_grad():
            now, after, goal = target(x[np.r_[s, s + 1, g]]).split(len(s))
            value_target = torch.where(reached, 0.0, -1 - cfg.discount * _distance(after, goal))
            advantage = value_target + _distance(now, goal)
        now, goal = head(x[np.r_[s, g]]).split(len(s))
        weight = torch.where(advantage >= 0, cfg.expectile, 1 - cfg.expectile)
        loss = (weight * (value_target + _distance(now, goal)).square()).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
        with torch.no_grad():
            for p, q in zip(head.parameters(), target.parameters()):
                q.lerp_(p, cfg.target_rate)
    diameter = _scale_to_diameter_two(head, x, rng)
    return TemporalFit(diameter=diameter, loss=float(np.mean(losses[-max(1, len(losses) // 100) :])))


@dataclass(frozen=True)
class QrlFit:
    diameter: float
    """Largest head distance between collected states before scaling to 2, in steps."""
    step: float
    """Mean head distance of a walk's step before scaling (the constraint holds it near 1 or below)."""
    multiplier: float
    """The dual variable λ at the end of the fit."""


QRL_SPREAD = 100.0
"""The spread term is ``QRL_SPREAD · softplus(5 − d / QRL_SPREAD)``, as quasimetric RL's own code
shapes it: a push of about one per pair while d is well below ``5 · QRL_SPREAD`` steps, fading
beyond, so no pair is pushed without bound."""


def fit_qrl(
    head: nn.Module, z: np.ndarray, episode: np.ndarray, cfg: QrlConfig, seed: int, progress: bool = True
) -> QrlFit:
    """Fits ``head`` (from :func:`make_head`) on the embeddings ``z (N, E)`` of collected walks
    (``episode (N,)``, rows in walk order) by quasimetric RL's objective (module doc): minimise
    ``E[QRL_SPREAD · softplus(5 − d(s, g) / QRL_SPREAD)]`` over random pairs plus
    ``λ · E[relu(d(s, s') − 1)²]`` over the walks' steps, λ ≥ 0 the dual variable raised while that
    mean exceeds ``cfg.margin``; then scales the head so that the collected states span a diameter of 2.

    Raises:
        ConfigError: no walk has two steps.
    """
    last, movers, x = _walk_rows(head, z, episode, "qrl")
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    log_multiplier = torch.zeros((), requires_grad=True)
    optimizer = torch.optim.Adam([*head.parameters(), log_multiplier], lr=cfg.learning_rate)
    steps = []
    for _ in trange(cfg.fit_steps, desc="geodesic", unit="batch", disable=not progress, mininterval=2):
        s = movers[rng.integers(len(movers), size=cfg.batch_size)]
        a, b = rng.integers(len(z), size=(2, cfg.batch_size))
        now, after, first, second = head(x[np.r_[s, s + 1, a, b]]).split(cfg.batch_size)
        step = _distance(now, after)
        spread = (QRL_SPREAD * nn.functional.softplus(5 - _distance(first, second) / QRL_SPREAD)).mean()
        excess = nn.functional.relu(step - 1).square().mean()
        multiplier = log_multiplier.exp()
        loss = spread + multiplier.detach() * excess + multiplier * (cfg.margin - excess.detach())
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        steps.append(step.mean().item())
    diameter = _scale_to_diameter_two(head, x, rng)
    step = float(np.mean(steps[-max(1, len(steps) // 100) :]))
    return QrlFit(diameter=diameter, step=step, multiplier=float(log_multiplier.detach().exp()))
