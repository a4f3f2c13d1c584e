"""The reconstruction baseline of §6.2: CPC's conv encoder, a mirrored decoder, a pixel loss.

The paper argues that an autoencoder "inevitably pays attention to the background in order to
reconstruct the original states", where CPC, which only has to tell futures apart, can ignore it.
To compare the two on equal terms, :func:`train_autoencoder` trains the same
:class:`pcrl.representation.cpc.ConvEncoder` (same widths, same embedding size, same input standardisation) on the
same frames in the same order: every step takes the frames of the same ``batch_size`` windows
CPC's step takes, for CPC's number of steps, at its learning rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn
from tqdm.auto import tqdm

from pcrl.config import CpcConfig
from pcrl.errors import TrainingError
from pcrl.representation.cpc import (
    ConvEncoder,
    batches,
    fit_input_statistics,
    gather_windows,
    load_checkpoint,
    save_cpc,
    window_starts,
)


class ConvDecoder(nn.Module):
    """z -> a frame: a linear layer to a quarter-size grid, then two transposed convolutions
    (kernel 3, stride 2), the encoder's in reverse."""

    def __init__(self, obs_shape: tuple[int, int, int], hidden_dim: int, embedding_dim: int) -> None:
        super().__init__()
        self.obs_shape = obs_shape
        height, width, channels = obs_shape
        self.grid = (hidden_dim, math.ceil(height / 4), math.ceil(width / 4))
        self.head = nn.Linear(embedding_dim, math.prod(self.grid))
        self.deconvs = nn.Sequential(
            nn.ReLU(),
            nn.ConvTranspose2d(hidden_dim, hidden_dim, 3, stride=2, padding=1, output_padding=1),
            nn.ReLU(),
            nn.ConvTranspose2d(hidden_dim, channels, 3, stride=2, padding=1, output_padding=1),
        )

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        image = self.deconvs(self.head(z).reshape(len(z), *self.grid))
        height, width, _ = self.obs_shape
        return image[:, :, :height, :width].permute(0, 2, 3, 1).reshape(len(z), -1)


class Autoencoder(nn.Module):
    """Encoder and decoder over standardised, flattened frames; ``embed`` is the encoder's z."""

    def __init__(self, obs_shape: tuple[int, int, int], cfg: CpcConfig) -> None:
        super().__init__()
        self.obs_shape = tuple(obs_shape)
        self.encoder = ConvEncoder(self.obs_shape, cfg.hidden_dim, cfg.embedding_dim)
        self.decoder = ConvDecoder(obs_shape, cfg.hidden_dim, cfg.embedding_dim)
        self.register_buffer("obs_mean", torch.zeros(math.prod(obs_shape)))
        self.register_buffer("obs_scale", torch.ones(math.prod(obs_shape)))

    def standardized(self, obs: torch.Tensor) -> torch.Tensor:
        return (obs.reshape(len(obs), -1) - self.obs_mean) * self.obs_scale

    def embed(self, obs: torch.Tensor) -> torch.Tensor:
        return self.encoder(self.standardized(obs))

    def loss(self, obs: torch.Tensor) -> torch.Tensor:
        """Mean squared error of the reconstruction, in standardised pixel units."""
        x = self.standardized(obs)
        return nn.functional.mse_loss(self.decoder(self.encoder(x)), x)


@dataclass
class AutoencoderResult:
    model: Autoencoder
    curve: list[dict[str, float]]
    """One row every 10 steps: step, epoch, loss."""
    loss: float
    """Reconstruction error after training, over one epoch's worth of random windows' frames."""


def train_autoencoder(
    obs: np.ndarray, episode: np.ndarray, cfg: CpcConfig, seed: int, progress: bool = True
) -> AutoencoderResult:
    """Trains on ``obs (N, H, W, 3)`` with :func:`pcrl.representation.cpc.train_cpc`'s budget and batches.

    Raises:
        TrainingError: the loss is not finite.
    """
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)  # the same window order as train_cpc's
    starts = window_starts(episode, cfg.context_length)
    length = cfg.context_length + cfg.predict_length
    data = torch.from_numpy(np.array(obs, dtype=np.float32))
    model = fit_input_statistics(Autoencoder(obs.shape[1:], cfg), data, cfg.standardize)
    optimizer = torch.optim.Adam(model.parameters(), lr=cfg.learning_rate)
    batch = min(cfg.batch_size, len(starts))
    per_epoch = max(1, len(starts) // cfg.window_stride // batch)

    def frames(rows: np.ndarray) -> torch.Tensor:
        windows, _ = gather_windows(data, episode, rows, length, cfg.context_length)
        return windows.reshape(-1, *windows.shape[2:])

    curve: list[dict[str, float]] = []
    step = 0
    with tqdm(total=cfg.epochs * per_epoch, desc="train_autoencoder", unit="batch", disable=not progress) as bar:
        for epoch in range(cfg.epochs):
            for rows in batches(starts, episode, batch, per_epoch, rng, "batch"):  # train_cpc's, for batch negatives
                loss = model.loss(frames(rows))
                if not torch.isfinite(loss):
                    raise TrainingError(
                        f"autoencoder loss became {loss.item()} at step {step}; lower textures.cpc.learning_rate"
                    )
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
                step += 1
                bar.update()
                if step % 10 == 0 or step == cfg.epochs * per_epoch:
                    curve.append({"step": step, "epoch": epoch, "loss": loss.item()})
                    bar.set_postfix(loss=f"{loss.item():.3f}")
    held = rng.permutation(starts)[: max(batch, len(starts) // cfg.window_stride)]
    with torch.no_grad():
        losses = [model.loss(frames(held[i : i + batch])).item() for i in range(0, len(held) - batch + 1, batch)]
    model.eval()
    return AutoencoderResult(model, curve, float(np.mean(losses)))


def save_autoencoder(model: Autoencoder, cfg: CpcConfig, path: str | Path) -> None:
    save_cpc(model, cfg, path)  # the same layout: weights, obs_shape and the config that built them


def load_autoencoder(path: str | Path) -> Autoencoder:
    """Loads a model written by :func:`save_autoencoder`.

    Raises:
        DataError: the file is missing, truncated or not such a checkpoint.
    """
    return load_checkpoint(path, Autoencoder, "autoencoder", "train_frames")
