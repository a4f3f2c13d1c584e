"""The frozen CPC encoder as numpy arrays, for the embedding reward's call on every env step.

A PPO step embeds a handful of states (one per parallel env): on a few rows of a 2-layer MLP
torch spends most of a call dispatching its operations (bench/embedding_reward_speed.py).
:func:`numpy_embedding` copies the weights out once and evaluates the same layers with numpy:
``cpc.embed`` to float32 rounding (the summation order of the matrix products differs, so the
last bits do), tested against it. Models with a convolutional encoder keep torch
(:func:`torch_embedding`). :func:`frozen_embedding` is the torch path without ``nn.Module``
dispatch, bit-identical to ``cpc.embed``: the features scheme's policy input.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import torch
import torch.nn.functional as F
from scipy.special import erf
from torch import nn

from pcrl.representation.cpc import CPC, MlpEncoder
from pcrl.representation.geodesic import Standardize

Embed = Callable[[np.ndarray], np.ndarray]
"""Maps states ``(N, *obs_shape)`` to embeddings ``(N, E)``, float32."""

NORMALIZE_EPS = 1e-12
"""``torch.nn.functional.normalize``'s floor on the norm."""


def numpy_embedding(cpc: CPC) -> Embed | None:
    """``cpc.embed`` in numpy, or None when a layer has no numpy form here (the conv encoder)."""
    if not isinstance(cpc.encoder, MlpEncoder):
        return None
    encoder = layers_in_numpy(cpc.encoder.net)
    head = layers_in_numpy(cpc.geodesic) if cpc.geodesic is not None else None
    if encoder is None or (cpc.geodesic is not None and head is None):
        return None
    mean, scale = _array(cpc.obs_mean).ravel(), _array(cpc.obs_scale).ravel()
    scaled = bool((scale != 1).any())  # without ``standardize`` the scale is ones, and x * 1 is x
    normalize = cpc.normalize

    def embed(obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32).reshape(len(obs), -1) - mean
        z = encoder(x * scale if scaled else x)
        if normalize:  # np.linalg.norm's own arithmetic, without its checks
            z = z / np.maximum(np.sqrt(np.add.reduce(z * z, axis=-1, keepdims=True)), NORMALIZE_EPS)
        return head(z) if head is not None else z

    return embed


def frozen_embedding(cpc: CPC) -> Callable[[torch.Tensor], torch.Tensor]:
    """``cpc.embed`` for inference, as plain tensor functions on the frozen weights.

    For a 16-row batch the arithmetic is cheap and ``nn.Module`` dispatch is half the time; this
    does the same operations on the same tensors (bit-identical results, tested) without it. Other
    encoders than the MLP, and models with geodesic coordinates, fall back to ``cpc.embed``.
    """
    cpc.eval()
    if not isinstance(cpc.encoder, MlpEncoder) or cpc.geodesic is not None:
        return cpc.embed
    first, second = cpc.encoder.net[1], cpc.encoder.net[3]
    mean, scale, normalize = cpc.obs_mean, cpc.obs_scale, cpc.normalize

    def embed(obs: torch.Tensor) -> torch.Tensor:
        hidden = torch.relu(F.linear((obs.reshape(len(obs), -1) - mean) * scale, first.weight, first.bias))
        z = F.linear(hidden, second.weight, second.bias)
        return F.normalize(z, dim=-1) if normalize else z

    return embed


def torch_embedding(cpc: CPC) -> Embed:
    """:func:`frozen_embedding` on numpy arrays in and out."""
    frozen = frozen_embedding(cpc)

    @torch.inference_mode()
    def embed(obs: np.ndarray) -> np.ndarray:
        return frozen(torch.from_numpy(np.asarray(obs, dtype=np.float32))).numpy()

    return embed


def fastest_embedding(cpc: CPC) -> Embed:
    """:func:`numpy_embedding` where the model allows it, else :func:`torch_embedding`."""
    return numpy_embedding(cpc) or torch_embedding(cpc)


def layers_in_numpy(seq: nn.Sequential) -> Embed | None:
    """An ``nn.Sequential`` of Flatten, Linear, ReLU, GELU and Standardize layers as one numpy
    function; None if it holds any other layer."""
    steps = [_layer(layer) for layer in seq]
    if any(step is None for step in steps):
        return None

    def run(x: np.ndarray) -> np.ndarray:
        for step in steps:
            x = step(x)
        return x

    return run


def _layer(layer: nn.Module) -> Embed | None:
    if isinstance(layer, nn.Flatten):
        return lambda x: x.reshape(len(x), -1)
    if isinstance(layer, nn.Linear):
        weight = np.ascontiguousarray(_array(layer.weight).T)
        bias = _array(layer.bias) if layer.bias is not None else np.zeros(weight.shape[1], np.float32)
        return lambda x: x @ weight + bias
    if isinstance(layer, nn.ReLU):
        return lambda x: np.maximum(x, np.float32(0.0))
    if isinstance(layer, nn.GELU) and layer.approximate == "none":
        root_half = np.float32(1 / math.sqrt(2))
        return lambda x: np.float32(0.5) * x * (np.float32(1.0) + erf(x * root_half))
    if isinstance(layer, Standardize):
        mean, scale = _array(layer.mean), _array(layer.scale)
        return lambda x: (x - mean) * scale
    return None


def _array(t: torch.Tensor) -> np.ndarray:
    return t.detach().cpu().numpy().astype(np.float32, copy=True)
