"""What the embeddings say about an env: k-means clusters, t-SNE, and distances (paper §5.1, §5.2)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import stats
from sklearn.cluster import KMeans
from sklearn.manifold import TSNE

from pcrl.envs.maze import Maze
from pcrl.envs.task import SparseGoalTask
from pcrl.errors import ConfigError


def fit_clusters(z: np.ndarray, k: int, seed: int) -> KMeans:
    """k-means on embeddings ``(N, E)``; ``n_init=10`` restarts, seeded."""
    if k > len(z):
        raise ConfigError(f"cluster.k: {k} clusters exceed the {len(z)} states to cluster")
    return KMeans(n_clusters=k, n_init=10, random_state=seed).fit(z)


def tsne(z: np.ndarray, perplexity: float, seed: int) -> np.ndarray:
    """2-D t-SNE of embeddings (perplexity capped below the number of points)."""
    perplexity = min(perplexity, (len(z) - 1) / 3)
    return TSNE(n_components=2, perplexity=perplexity, init="pca", random_state=seed).fit_transform(z)


@dataclass(frozen=True)
class Fit:
    """Least-squares line ``y = slope * x + intercept`` and the correlations of x and y."""

    slope: float
    intercept: float
    pearson: float
    spearman: float

    @classmethod
    def of(cls, x: np.ndarray, y: np.ndarray) -> Fit:
        line = stats.linregress(x, y)
        return cls(
            slope=float(line.slope),
            intercept=float(line.intercept),
            pearson=float(stats.pearsonr(x, y).statistic),
            spearman=float(stats.spearmanr(x, y).statistic),
        )


@dataclass(frozen=True)
class DistancePairs:
    """Pairs of states with three distances each: two free cells of a maze, or a state and its goal."""

    first: np.ndarray
    second: np.ndarray
    path: np.ndarray
    """The true distance: shortest-path length in moves (maze), or the task's distance to the goal."""
    latent: np.ndarray
    """L2 distance of the two cells' embeddings."""
    euclidean: np.ndarray
    """Straight-line distance between the two cells (the baseline)."""


def distance_pairs(maze: Maze, z: np.ndarray, n_pairs: int, seed: int) -> DistancePairs:
    """Draws ``n_pairs`` random pairs of distinct free cells; ``z[i]`` embeds ``maze.free_cells[i]``."""
    rng = np.random.default_rng(seed)
    first = rng.integers(maze.n_free, size=n_pairs)
    second = (first + rng.integers(1, maze.n_free, size=n_pairs)) % maze.n_free  # never equal
    cells = maze.free_cells.astype(np.float64)
    return DistancePairs(
        first=first,
        second=second,
        path=maze.path_lengths()[first, second],
        latent=np.linalg.norm(z[first] - z[second], axis=1),
        euclidean=np.linalg.norm(cells[first] - cells[second], axis=1),
    )


BANDS = ("near", "middle", "far")
"""The thirds of the true-distance range that :func:`band_fits` reports on."""
ORDER_MARGIN = 0.25
""":func:`order_accuracy` compares pairs whose true distances differ by this share of the diameter."""


def band_fits(path: np.ndarray, distance: np.ndarray) -> dict[str, dict[str, float | int | None]]:
    """Spearman and Pearson of ``distance`` against the true ``path`` distance within each third of
    the true-distance range (``BANDS``, from 0 to the largest true distance). A representation can
    rank well overall and be flat within the far third, where a shaped reward then points nowhere;
    correlations of a band with fewer than 3 pairs or no spread are None."""
    edges = np.linspace(0.0, float(path.max()), len(BANDS) + 1)
    band = np.clip(np.searchsorted(edges, path, side="right") - 1, 0, len(BANDS) - 1)
    out: dict[str, dict[str, float | int | None]] = {}
    for b, name in enumerate(BANDS):
        x, y = path[band == b], distance[band == b]
        spread = len(x) >= 3 and np.ptp(x) > 0 and np.ptp(y) > 0
        out[name] = {
            "from": float(edges[b]),
            "to": float(edges[b + 1]),
            "pairs": int(len(x)),
            "spearman": float(stats.spearmanr(x, y).statistic) if spread else None,
            "pearson": float(stats.pearsonr(x, y).statistic) if spread else None,
        }
    return out


def order_accuracy(
    path: np.ndarray, distance: np.ndarray, seed: int, margin: float = ORDER_MARGIN, samples: int = 200_000
) -> dict[str, float | int | None]:
    """How often ``distance`` orders two pairs as their true distances do, among pairs of pairs whose
    true distances differ by at least ``margin`` × the largest true distance (the diameter, as far as
    the sample shows it): the ordering a reward needs to point the right way, with near-ties left
    out. ``samples`` pairs of pairs are drawn with ``seed``; ties in ``distance`` count as wrong."""
    rng = np.random.default_rng(seed)
    i, j = rng.integers(len(path), size=(2, samples))
    apart = np.abs(path[i] - path[j]) >= margin * float(path.max())
    i, j = i[apart], j[apart]
    right = np.sign(distance[i] - distance[j]) == np.sign(path[i] - path[j])
    return {
        "margin": margin,
        "compared": int(len(i)),
        "fraction_right": float(right.mean()) if len(i) else None,
    }


def goal_distance_pairs(
    task: SparseGoalTask, obs: np.ndarray, embed: Callable[[np.ndarray], np.ndarray]
) -> DistancePairs:
    """Each state ``obs (N, D)`` paired with its (nearest) goal state s_g: the task's true distance
    to the goal, the L2 distance of the embeddings (what the ``embedding`` reward penalises) and the
    raw Euclidean distance (the ``raw`` reward)."""
    goals = task.goal_states(obs)  # (N, G, D)
    n, g = goals.shape[:2]
    z, z_goal = embed(obs), embed(goals.reshape(n * g, -1)).reshape(n, g, -1)
    index = np.arange(n)
    return DistancePairs(
        first=index,
        second=index,
        path=task.goal_distance(obs),
        latent=np.linalg.norm(z[:, None] - z_goal, axis=-1).min(axis=1),
        euclidean=np.linalg.norm(obs[:, None] - goals, axis=-1).min(axis=1),
    )


def goal_profile(goal_distance: np.ndarray, latent: np.ndarray, bands: int) -> list[dict[str, float]]:
    """The latent distance to the goal by band of true distance to it: ``bands`` equal-width bands
    from 0 to the farthest state, each with its number of states and the mean and std of ``latent``
    (empty bands left out). What a reward of minus the latent distance pays along the way: a mean
    that falls somewhere as the true distance grows marks a place the reward pulls away from the goal."""
    edges = np.linspace(0.0, float(goal_distance.max()), bands + 1)
    band = np.clip(np.searchsorted(edges, goal_distance, side="right") - 1, 0, bands - 1)
    return [
        {
            "from": float(edges[b]),
            "to": float(edges[b + 1]),
            "states": int((band == b).sum()),
            "latent_mean": float(latent[band == b].mean()),
            "latent_std": float(latent[band == b].std()),
        }
        for b in range(bands)
        if (band == b).any()
    ]


def state_pairs(
    obs: np.ndarray,
    xy: np.ndarray,
    path_distance: Callable[[np.ndarray, np.ndarray], np.ndarray],
    embed: Callable[[np.ndarray], np.ndarray],
    n_pairs: int,
    seed: int,
) -> DistancePairs:
    """Random pairs of distinct collected states of a continuous maze (AntMaze): the shortest path
    between their positions ``xy (N, 2)`` through the maze, the L2 distance of their embeddings and
    the straight-line distance between the positions (the baseline a thin wall fools)."""
    rng = np.random.default_rng(seed)
    first = rng.integers(len(obs), size=n_pairs)
    second = (first + rng.integers(1, len(obs), size=n_pairs)) % len(obs)  # never equal
    z = embed(obs)
    return DistancePairs(
        first=first,
        second=second,
        path=path_distance(xy[first], xy[second]),
        latent=np.linalg.norm(z[first] - z[second], axis=1),
        euclidean=np.linalg.norm(xy[first] - xy[second], axis=1),
    )
