"""Does an encoder of Pendulum frames ignore the background? (paper §6.2)

The same probe states are rendered over every texture family, and each encoder's embeddings are
compared three ways:

- :func:`probe_r2`: a linear map (ridge) from the embedding to ``(cos θ, sin θ, ω)``, fitted on half
  the states over the training families and scored (R²) on the other half over the held-out one;
- :func:`cluster_agreement`: the adjusted Rand index between the k-means clusters of the states'
  embeddings over one family and over another (1: the same partition of the states);
- :func:`cross_texture_distance`: the mean distance between a state's embeddings over two families,
  relative to the mean distance between different states' embeddings (0: the background does not
  move the embedding; 1: as much as changing the state).

A frame shows θ only, so an encoder of one frame cannot know ω: its R² is near 0 for both encoders.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from sklearn.cluster import KMeans
from sklearn.linear_model import Ridge
from sklearn.metrics import adjusted_rand_score, r2_score

from pcrl.envs.textures import make_texture, render

TARGETS = ("cos_theta", "sin_theta", "omega")
OMEGA_RANGE = 8.0
"""Pendulum-v1's speed limit: probe states draw ω uniformly in ±this."""


@dataclass(frozen=True)
class ProbeStates:
    theta: np.ndarray
    omega: np.ndarray

    @property
    def targets(self) -> np.ndarray:
        """``(N, 3)``: cos θ, sin θ, ω."""
        return np.stack([np.cos(self.theta), np.sin(self.theta), self.omega], axis=1)


def probe_states(n: int, seed: int) -> ProbeStates:
    rng = np.random.default_rng(seed)
    return ProbeStates(rng.uniform(-np.pi, np.pi, n), rng.uniform(-OMEGA_RANGE, OMEGA_RANGE, n))


def frames_on(family: str, states: ProbeStates, size: int, instances: int, seed: int) -> np.ndarray:
    """Every probe state over one of ``instances`` backgrounds of ``family``, drawn with the
    instances from ``seed`` and the family's name: the same frames for every encoder, and which
    state gets which background unrelated between families (else the backgrounds would split the
    states the same way in every family, and the cluster agreement would reward attending to them)."""
    rng = np.random.default_rng([seed, *family.encode()])
    backgrounds = np.stack([make_texture(family, size, rng) for _ in range(instances)])
    return render(states.theta, backgrounds[rng.integers(instances, size=len(states.theta))])


def probe_r2(
    z_train: np.ndarray, y_train: np.ndarray, z_test: np.ndarray, y_test: np.ndarray, ridge: float
) -> dict[str, float]:
    """R² per target of a ridge probe fitted on ``(z_train, y_train)``, scored on the test pairs."""
    probe = Ridge(alpha=ridge).fit(z_train, y_train)
    scores = r2_score(y_test, probe.predict(z_test), multioutput="raw_values")
    return dict(zip(TARGETS, map(float, scores), strict=True))


def clusters(z: np.ndarray, k: int, seed: int) -> np.ndarray:
    return KMeans(n_clusters=k, n_init=10, random_state=seed).fit_predict(z).astype(int)


def cluster_agreement(labels_a: np.ndarray, labels_b: np.ndarray) -> float:
    return float(adjusted_rand_score(labels_a, labels_b))


def cross_texture_distance(z_a: np.ndarray, z_b: np.ndarray, seed: int) -> float:
    """Mean ‖z_a[i] - z_b[i]‖ (one state, two families) over the mean ‖z[i] - z[j]‖ of random
    pairs of different states within either family."""
    rng = np.random.default_rng(seed)
    i = rng.integers(len(z_a), size=4 * len(z_a))
    j = (i + rng.integers(1, len(z_a), size=len(i))) % len(z_a)  # never i itself
    between = np.concatenate([np.linalg.norm(z[i] - z[j], axis=1) for z in (z_a, z_b)]).mean()
    return float(np.linalg.norm(z_a - z_b, axis=1).mean() / between)


def compare(
    embed: Callable[[np.ndarray], np.ndarray],
    frames: dict[str, np.ndarray],
    states: ProbeStates,
    train: Sequence[str],
    held_out: str,
    k: int,
    ridge: float,
    seed: int,
) -> tuple[dict[str, object], dict[str, np.ndarray]]:
    """The three numbers for one encoder over ``frames`` (family -> the probe states' frames).

    Returns the metrics and each family's cluster labels (for the figure).
    """
    z = {family: embed(f) for family, f in frames.items()}
    half = len(states.theta) // 2
    fit, test = slice(None, half), slice(half, None)
    y = states.targets
    z_fit = np.concatenate([z[f][fit] for f in train])
    y_fit = np.concatenate([y[fit]] * len(train))
    r2_held_out = probe_r2(z_fit, y_fit, z[held_out][test], y[test], ridge)
    z_test = np.concatenate([z[f][test] for f in train])
    r2_train = probe_r2(z_fit, y_fit, z_test, np.concatenate([y[test]] * len(train)), ridge)
    labels = {family: clusters(zf, k, seed) for family, zf in z.items()}
    pairs = [(a, b) for i, a in enumerate(train) for b in train[i + 1 :]]

    def mean(values: list[float]) -> float:
        return float(np.mean(values)) if values else float("nan")

    ari = {f: cluster_agreement(labels[f], labels[held_out]) for f in train}
    distance = {f: cross_texture_distance(z[f], z[held_out], seed) for f in train}
    metrics = {
        "probe_r2": {held_out: r2_held_out, "train": r2_train},
        "ari": {
            held_out: mean(list(ari.values())),
            "train": mean([cluster_agreement(labels[a], labels[b]) for a, b in pairs]),
            "per_family": ari,
        },
        "cross_texture_distance": {
            held_out: mean(list(distance.values())),
            "train": mean([cross_texture_distance(z[a], z[b], seed) for a, b in pairs]),
            "per_family": distance,
        },
    }
    return metrics, labels
