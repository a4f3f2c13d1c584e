"""Contrastive Predictive Coding over state trajectories (paper §2 eq. 2, §4.1, Appendix A.2).

A window of ``n + K`` consecutive states of one trajectory is encoded, ``z_t = g_enc(s_t)``; a GRU
summarises the first ``n`` embeddings into the context ``c_t``; each future step ``k = 1..K`` is
scored against every candidate ``z`` with ``f_k(z, c_t) = exp(z^T W_k c_t)``. InfoNCE is the cross
entropy of picking the true ``z_{t+k}`` among the batch's ``z_{t+k}`` of other windows (in-batch
negatives).

Windows never mix trajectories: a window starts where its whole context lies in one episode, and
future steps past that episode's end are masked out, both as positives and as negatives.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

import numpy as np
import torch
from pydantic import ValidationError
from torch import nn
from tqdm.auto import tqdm

from pcrl.atomic import torch_save
from pcrl.config import CpcConfig
from pcrl.errors import ConfigError, DataError, TrainingError, first_line
from pcrl.representation.geodesic import make_head


class MlpEncoder(nn.Module):
    """Two fully connected layers, flattened state -> z (Table A.2, GridWorld)."""

    def __init__(self, obs_dim: int, hidden_dim: int, embedding_dim: int) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.Flatten(), nn.Linear(obs_dim, hidden_dim), nn.ReLU(), nn.Linear(hidden_dim, embedding_dim)
        )

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs)


class ConvEncoder(nn.Module):
    """Two convolutions (kernel 3, stride 2, padding 1, ReLU) and a linear layer to z (Table A.2,
    the envs other than GridWorld). A grid state ``(H, W, C)`` is convolved in 2-D over its C layers;
    a state vector ``(D,)`` in 1-D along its entries, as one channel."""

    def __init__(self, obs_shape: tuple[int, ...], hidden_dim: int, embedding_dim: int) -> None:
        super().__init__()
        if len(obs_shape) == 3:
            conv, channels = nn.Conv2d, obs_shape[2]
            self.to_image = lambda x: x.reshape(len(x), *obs_shape).permute(0, 3, 1, 2)
        elif len(obs_shape) == 1:
            conv, channels = nn.Conv1d, 1
            self.to_image = lambda x: x.reshape(len(x), 1, obs_shape[0])
        else:
            raise ConfigError(f"cpc.encoder: conv takes a grid (H, W, C) or a vector state, not {obs_shape}")
        self.convs = nn.Sequential(
            conv(channels, hidden_dim, 3, stride=2, padding=1),
            nn.ReLU(),
            conv(hidden_dim, hidden_dim, 3, stride=2, padding=1),
            nn.ReLU(),
            nn.Flatten(),
        )
        with torch.no_grad():
            flat = self.convs(self.to_image(torch.zeros(1, math.prod(obs_shape)))).shape[1]
        self.head = nn.Linear(flat, embedding_dim)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.head(self.convs(self.to_image(obs)))


ENCODERS = {"mlp": lambda shape, h, e: MlpEncoder(math.prod(shape), h, e), "conv": ConvEncoder}


class CPC(nn.Module):
    """Encoder, GRU context and one linear predictor W_k per future step."""

    def __init__(self, obs_shape: tuple[int, ...], cfg: CpcConfig) -> None:
        super().__init__()
        self.obs_shape = tuple(obs_shape)
        self.context_length = cfg.context_length
        self.predict_length = cfg.predict_length
        self.normalize = cfg.normalize_embedding
        self.encoder = ENCODERS[cfg.encoder](self.obs_shape, cfg.hidden_dim, cfg.embedding_dim)
        # The data set's mean state, subtracted before encoding. GridWorld's wall and goal layers
        # are constant: uncentred, their large fixed input swamps the one-hot agent layer at
        # initialisation and training needs several times more steps.
        self.register_buffer("obs_mean", torch.zeros(math.prod(obs_shape)))
        # With ``standardize``, 1 / the data set's std per entry (1 where it is constant), so that
        # no entry outweighs the others by its units alone (Reacher's joint velocities span ±20,
        # its target ±0.2); otherwise ones.
        self.register_buffer("obs_scale", torch.ones(math.prod(obs_shape)))
        self.gru = nn.GRU(cfg.embedding_dim, cfg.context_dim, batch_first=True)
        self.predictors = nn.ModuleList(
            nn.Linear(cfg.context_dim, cfg.embedding_dim, bias=False) for _ in range(cfg.predict_length)
        )
        # z -> global coordinates (pcrl.representation.geodesic), fitted after CPC training; None: z itself (the paper)
        self.geodesic = None if cfg.geodesic is None else make_head(cfg.embedding_dim, cfg.geodesic)

    def local_embed(self, obs: torch.Tensor) -> torch.Tensor:
        """The encoder's z for a batch of states ``(B, *obs_shape)`` -> ``(B, embedding_dim)``: what
        InfoNCE trains."""
        z = self.encoder((obs.reshape(len(obs), -1) - self.obs_mean) * self.obs_scale)
        return nn.functional.normalize(z, dim=-1) if self.normalize else z

    def embed(self, obs: torch.Tensor) -> torch.Tensor:
        """The embedding every later stage uses: z, or its geodesic coordinates when the model has them."""
        z = self.local_embed(obs)
        return z if self.geodesic is None else self.geodesic(z)

    def forward(self, windows: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Embeds windows ``(B, n + K, *obs_shape)``.

        Returns:
            ``z_future`` ``(B, K, E)``: embeddings of the K future states, and
            ``predicted`` ``(B, K, E)``: ``W_k c_t`` for each k.
        """
        b, length = windows.shape[:2]
        z = self.local_embed(windows.reshape(b * length, *windows.shape[2:])).reshape(b, length, -1)
        _, h = self.gru(z[:, : self.context_length])
        context = h[-1]
        predicted = torch.stack([w(context) for w in self.predictors], dim=1)
        return z[:, self.context_length :], predicted


def info_nce(
    z_future: torch.Tensor, predicted: torch.Tensor, valid: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """InfoNCE with in-batch negatives, per future step.

    Args:
        z_future: ``(B, K, E)`` true future embeddings.
        predicted: ``(B, K, E)`` predictions ``W_k c_t``.
        valid: ``(B, K)`` bool; False where step t+k lies past the window's episode. Such entries
            are neither scored as positives nor offered as negatives.

    Returns:
        The mean loss over valid entries, and the top-1 accuracy of the positive per k ``(K,)``
        (NaN for a k with no valid entry).
    """
    # logits[k, i, j] = z_j,t+k . W_k c_i
    logits = torch.einsum("ike,jke->kij", predicted, z_future)
    candidates = valid.T[:, None, :]  # (K, 1, B): column j is a candidate if valid
    # A large finite value, not -inf: a k with no valid entry must not turn gradients into NaN.
    logits = logits.masked_fill(~candidates, -1e9)
    target = torch.arange(len(valid), device=valid.device).expand(valid.shape[1], -1)  # (K, B)
    rows = valid.T  # (K, B): a row is scored if its positive is valid
    log_prob = logits.log_softmax(dim=-1)
    positive = log_prob.gather(-1, target[..., None]).squeeze(-1)
    loss = -positive[rows].mean()
    hit = (logits.argmax(dim=-1) == target) & rows
    accuracy = hit.sum(dim=1) / rows.sum(dim=1)
    return loss, accuracy


def window_starts(episode: np.ndarray, context_length: int) -> np.ndarray:
    """Row indices where a window's whole context fits inside one episode."""
    n = len(episode)
    last = np.arange(n) + context_length - 1
    ok = last < n
    ok[ok] = episode[last[ok]] == episode[np.flatnonzero(ok)]
    return np.flatnonzero(ok)


def gather_windows(
    obs: torch.Tensor, episode: np.ndarray, starts: np.ndarray, length: int, context_length: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """Cuts windows of ``length`` rows at ``starts``.

    Returns:
        ``windows`` ``(B, length, *obs_shape)`` and ``valid`` ``(B, length - context_length)``
        marking the future rows that belong to the window's own episode.
    """
    idx = starts[:, None] + np.arange(length)[None, :]
    inside = idx < len(episode)
    idx = np.minimum(idx, len(episode) - 1)
    inside &= episode[idx] == episode[starts][:, None]
    return obs[torch.from_numpy(idx)], torch.from_numpy(inside[:, context_length:])


def fit_input_statistics(model: nn.Module, data: torch.Tensor, standardize: bool) -> nn.Module:
    """Sets ``model``'s ``obs_mean`` (and with ``standardize`` its ``obs_scale``, 1 / std, 1 where
    an entry is constant) from the data set ``(N, *obs_shape)``; returns the model."""
    flat = data.reshape(len(data), -1)
    model.obs_mean.copy_(flat.mean(dim=0))
    if standardize:
        std = flat.std(dim=0)
        model.obs_scale.copy_(torch.where(std > 1e-6, 1 / std, torch.ones_like(std)))
    return model


@dataclass
class CpcResult:
    model: CPC
    curve: list[dict[str, float]]
    """One row every few steps: step, epoch, loss, accuracy (mean over k)."""
    loss: float
    """InfoNCE after training, over as many random training windows as an epoch has."""
    accuracy: list[float]
    """Top-1 accuracy per k = 1..K after training, over the same windows."""
    held_out_loss: float
    """InfoNCE after training over every window of the held-out trajectories."""
    held_out_accuracy: list[float]
    """Top-1 accuracy per k over the same windows: what the quality gate reads."""
    windows: int
    """Number of window starts CPC trains on (one epoch visits each once)."""
    held_out_windows: int
    held_out_trajectories: int
    batch: int
    """Windows per batch, so 1 / ``batch`` is chance accuracy."""

    @property
    def chance(self) -> float:
        return 1 / self.batch

    def mean_accuracy(self, held_out: bool = True) -> float:
        values = self.held_out_accuracy if held_out else self.accuracy
        return sum(values) / len(values)


def held_out_split(
    episode: np.ndarray, starts: np.ndarray, share: float, seed: int, block: str = "cpc"
) -> tuple[np.ndarray, np.ndarray]:
    """The window starts of the trajectories CPC trains on and of those it holds out: ``share`` of
    the trajectories (at least one, and one left to train on), drawn with ``seed``."""
    walks = np.unique(episode[starts])
    if len(walks) < 2:
        raise ConfigError(f"{block}.held_out: one trajectory holds every window, none is left to hold out")
    n_held = min(len(walks) - 1, max(1, round(share * len(walks))))
    held = np.random.default_rng([seed, 1]).choice(walks, size=n_held, replace=False)
    out = np.isin(episode[starts], held)
    return starts[~out], starts[out]


def train_cpc(
    obs: np.ndarray,
    episode: np.ndarray,
    cfg: CpcConfig,
    seed: int,
    progress: bool = True,
    on_step: Callable[[int, float], None] | None = None,
    block: str = "cpc",
) -> CpcResult:
    """Trains CPC on trajectories (``obs`` ``(N, *shape)``, ``episode`` ``(N,)``) for ``cfg.epochs``,
    all but the ``cfg.held_out`` share of trajectories (:func:`held_out_split`; nothing of those, not
    even the input statistics, reaches training); an epoch takes
    ``1 / cfg.window_stride`` of the training window starts, a fresh random share each time. The
    result is evaluated on training windows and on every held-out window. Errors name ``block``'s
    keys (``cpc``, or the texture study's ``textures.cpc``).

    Raises:
        TrainingError: the loss is not finite (names the step and the learning rate).
        ConfigError: no episode is long enough for one context, or the held-out trajectories hold
            fewer windows than a batch.
    """
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    every = window_starts(episode, cfg.context_length)
    if len(every) < 2:
        raise ConfigError(
            f"{block}.context_length: no trajectory holds {cfg.context_length} steps; collect longer ones"
        )
    starts, held_starts = held_out_split(episode, every, cfg.held_out, seed, block)
    batch = min(cfg.batch_size, len(starts))
    if len(held_starts) < batch:
        raise ConfigError(
            f"{block}.held_out: the held-out trajectories hold {len(held_starts)} windows, fewer than a batch"
            f" ({batch}); raise {block}.held_out or collect more or longer trajectories"
        )
    length = cfg.context_length + cfg.predict_length
    data = torch.from_numpy(np.array(obs, dtype=np.float32))
    seen = torch.from_numpy(~np.isin(episode, episode[held_starts]))  # the training walks' rows
    model = fit_input_statistics(CPC(obs.shape[1:], cfg), data[seen], cfg.standardize)
    optimizer = torch.optim.Adam(model.parameters(), lr=cfg.learning_rate)
    per_epoch = max(1, len(starts) // cfg.window_stride // batch)
    curve: list[dict[str, float]] = []
    bar = tqdm(total=cfg.epochs * per_epoch, desc="train_cpc", unit="batch", disable=not progress)
    step = 0
    for epoch in range(cfg.epochs):
        for rows in batches(starts, episode, batch, per_epoch, rng, cfg.negatives):
            windows, valid = gather_windows(data, episode, rows, length, cfg.context_length)
            loss, accuracy = info_nce(*model(windows), valid)
            if not torch.isfinite(loss):
                raise TrainingError(
                    f"{block}.learning_rate: the CPC loss became {loss.item()} at step {step} (epoch {epoch}); "
                    f"lower it (now {cfg.learning_rate})"
                )
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            step += 1
            bar.update()
            if on_step is not None:
                on_step(step, loss.item())
            if step % 10 == 0 or step == cfg.epochs * per_epoch:
                curve.append(
                    {"step": step, "epoch": epoch, "loss": loss.item(), "accuracy": float(accuracy.nanmean())}
                )
                bar.set_postfix(loss=f"{loss.item():.3f}")
    bar.close()
    seen_windows = eval_starts(starts, episode, batch, cfg, rng)
    train_loss, train_accuracy = evaluate_cpc(model, data, episode, seen_windows, batch)
    held_cfg = cfg.model_copy(update={"window_stride": 1})  # every held-out window
    held = eval_starts(held_starts, episode, batch, held_cfg, rng)
    held_loss, held_accuracy = evaluate_cpc(model, data, episode, held, batch)
    n_held = len(np.unique(episode[held_starts]))
    return CpcResult(model, curve, train_loss, train_accuracy, held_loss, held_accuracy, len(starts),
                     len(held_starts), n_held, batch)  # fmt: skip


def eval_starts(
    starts: np.ndarray, episode: np.ndarray, batch: int, cfg: CpcConfig, rng: np.random.Generator
) -> np.ndarray:
    """An epoch's worth of ``starts``, batched as training draws them (:func:`evaluate_cpc` takes
    them in order)."""
    if cfg.negatives == "batch":
        return rng.permutation(starts)[: max(batch, len(starts) // cfg.window_stride)]
    n = max(1, len(starts) // cfg.window_stride // batch)
    return np.concatenate(list(batches(starts, episode, batch, n, rng, cfg.negatives)))


def check_quality(result: CpcResult, cfg: CpcConfig, obs: np.ndarray, block: str = "cpc") -> None:
    """The quality gate (``<block>.min_accuracy_ratio``): raises a TrainingError unless the held-out
    accuracy is that many times chance. The advice depends on the data: walks over few distinct
    states cannot be told apart by any encoder."""
    accuracy, chance = result.mean_accuracy(), result.chance
    if accuracy >= cfg.min_accuracy_ratio * chance:
        return
    distinct = len(np.unique(obs.reshape(len(obs), -1), axis=0))
    if distinct <= result.batch:
        advice = (f"the walks visit only {distinct} distinct states, so windows look alike and accuracy cannot"
                  f" rise far above chance; collect in a larger env or lower {block}.min_accuracy_ratio")  # fmt: skip
    else:
        advice = f"the encoder has not learned (collapsed?); try a lower {block}.learning_rate or more {block}.epochs"
    raise TrainingError(
        f"{block}.min_accuracy_ratio: held-out top-1 accuracy {accuracy:.3f} is {accuracy / chance:.1f}× chance"
        f" ({chance:.3f}), below {cfg.min_accuracy_ratio:g}×: {advice}"
    )


def batches(
    starts: np.ndarray, episode: np.ndarray, batch: int, n: int, rng: np.random.Generator, negatives: str
) -> Iterator[np.ndarray]:
    """``n`` batches of ``batch`` window starts (``CpcConfig.negatives``): slices of one shuffle of
    every start (``batch``), or each drawn from one walk, picked in proportion to its starts (``walk``)."""
    if negatives == "batch":
        order = rng.permutation(starts)
        for i in range(n):
            yield order[i * batch : (i + 1) * batch]
        return
    walks, first, counts = np.unique(episode[starts], return_index=True, return_counts=True)
    for walk in rng.choice(len(walks), size=n, p=counts / counts.sum()):
        own = starts[first[walk] : first[walk] + counts[walk]]
        yield rng.choice(own, size=batch, replace=len(own) < batch)


@torch.no_grad()
def evaluate_cpc(
    model: CPC, data: torch.Tensor, episode: np.ndarray, starts: np.ndarray, batch: int
) -> tuple[float, list[float]]:
    """InfoNCE and per-k accuracy over windows at ``starts``, in that order (batches of ``batch``).

    Pass shuffled starts: consecutive starts overlap, and negatives that nearly equal the positive
    measure something else than training does.
    """
    length = model.context_length + model.predict_length
    losses, hits, counts = [], torch.zeros(model.predict_length), torch.zeros(model.predict_length)
    for i in range(0, len(starts) - batch + 1, batch):
        windows, valid = gather_windows(data, episode, starts[i : i + batch], length, model.context_length)
        loss, accuracy = info_nce(*model(windows), valid)
        losses.append(loss.item())
        n = valid.sum(dim=0)
        hits += torch.nan_to_num(accuracy) * n
        counts += n
    return float(np.mean(losses)), (hits / counts).tolist()


@torch.no_grad()
def embed(model: CPC, obs: np.ndarray, batch: int = 4096, local: bool = False) -> np.ndarray:
    """Embeddings of states ``(N, *obs_shape)`` -> ``(N, E)`` float32: ``model.embed``, or with
    ``local`` the encoder's z (``model.local_embed``)."""
    model.eval()
    data = torch.from_numpy(np.array(obs, dtype=np.float32))
    fn = model.local_embed if local else model.embed
    return torch.cat([fn(data[i : i + batch]) for i in range(0, len(data), batch)]).numpy()


SPREAD_FLOOR = 1e-4
"""Embeddings whose largest per-dimension std is below this share of their largest entry (at least
1) are one point: a collapsed encoder. Not zero: one state repeated comes out of the encoder with
float32 rounding noise, which the geodesic head can amplify."""


def usable_embeddings(z: np.ndarray, source: str, distinct: bool = True) -> np.ndarray:
    """``z (N, E)`` unchanged if it can be clustered and compared, else a one-line error naming the
    encoder file ``source`` (k-means and t-SNE on NaNs or on one repeated point misbehave, up to
    crashing the process). ``distinct``: ``z`` embeds different states (not, e.g., one goal state
    repeated), so that all of them landing on one point means a collapsed encoder."""
    if not np.isfinite(z).all():
        raise DataError(f"{source}: the encoder gives non-finite embeddings; retrain it (train_cpc)")
    if distinct and len(z) > 1 and float(z.std(axis=0).max()) < SPREAD_FLOOR * max(1.0, float(np.abs(z).max())):
        raise DataError(f"{source}: all {len(z)} embeddings are the same point (a collapsed encoder); retrain it")
    return z


def save_cpc(model: nn.Module, cfg: CpcConfig, path: str | Path, extra: dict | None = None) -> None:
    """Saves weights with the config that built them (so ``load_cpc`` needs nothing else); any
    model built from ``(obs_shape, CpcConfig)`` (the autoencoder too)."""
    torch_save(
        {
            "state_dict": model.state_dict(),
            "obs_shape": model.obs_shape,
            "config": cfg.model_dump(),
            **(extra or {}),
        },
        path,
    )


M = TypeVar("M", bound=nn.Module)


def load_checkpoint(path: str | Path, build: Callable[[tuple[int, ...], CpcConfig], M], what: str, stage: str) -> M:
    """The ``build(obs_shape, config)`` model of a file written by :func:`save_cpc`, in eval mode.

    Raises:
        DataError: the file is missing, truncated or not such a checkpoint, or its weights are not
            finite (names ``what`` and the ``stage`` that writes it).
    """
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
        model = build(tuple(blob["obs_shape"]), CpcConfig(**blob["config"]))
        model.load_state_dict(blob["state_dict"])
    except FileNotFoundError:
        raise DataError(f"{path}: file not found (run the {stage} stage)") from None
    except ValidationError as err:  # written with other settings than this code's (e.g. a key since added)
        where = ".".join(map(str, err.errors()[0]["loc"]))
        problem = f"{where}: {err.errors()[0]['msg']}"
        raise DataError(f"{path}: a {what} checkpoint of other settings ({problem}); retrain it ({stage})") from None
    except Exception as err:
        raise DataError(f"{path}: unreadable {what} checkpoint ({first_line(err)})") from None
    if not all(torch.isfinite(t).all() for t in model.state_dict().values()):
        raise DataError(f"{path}: {what} weights are not finite (NaN or inf); retrain it ({stage})")
    return model.eval()


def load_cpc(path: str | Path) -> CPC:
    """Loads a model written by :func:`save_cpc`.

    Raises:
        DataError: the file is missing, truncated or not such a checkpoint, or its weights are not finite.
    """
    return load_checkpoint(path, CPC, "CPC", "train_cpc")
