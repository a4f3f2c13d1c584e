"""What the embeddings say about the maze: k-means clusters, t-SNE, and distances (paper §5.1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats
from sklearn.cluster import KMeans
from sklearn.manifold import TSNE

from pcrl.errors import ConfigError
from pcrl.maze import Maze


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
    """Random pairs of distinct free cells with three distances each."""

    first: np.ndarray
    second: np.ndarray
    path: np.ndarray
    """Shortest-path length in moves (BFS over the maze graph)."""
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
