"""CPC learnt online, from the agent's own trajectories while PPO trains (the paper's future work).

The paper's method "relies on the quality of trajectories collected at the beginning"; its last
section proposes to train the embeddings during training instead, the agent relying on the
environment's reward alone until the embeddings "reach a certain quality mark (for CPC, this could
be checked by the InfoNCE loss)". Here:

- :class:`AgentWalks` keeps the agent's most recent finished episodes (``online.episodes`` of
  them), each with its real last state (SB3's ``terminal_observation``);
- :class:`OnlineCpc` is one CPC model (the env's ``cpc`` block: encoder, lengths, batch, learning
  rate, head; every key it reads also changes ``cpc.pt``, so DVC reruns ``train_ppo`` on it)
  trained further at every round on windows of those episodes (``online.steps`` batches), with
  one Adam state throughout; its input statistics are fitted once, on the episodes
  of the first round, so that later rounds refine one embedding instead of moving it;
- the **quality gate** of a round: the mean top-1 accuracy over every window of the held-out
  episodes (every ``1 / online.held_out``-th finished episode, never trained on) must reach
  ``online.min_accuracy_ratio`` × chance (offline: ``cpc.min_accuracy_ratio``). Until one round
  passes, the reward is the sparse one (:mod:`pcrl.rl.rewards.online`); a round with too few
  windows for one batch on either side does not pass;
- **the env's head** (``cpc.geodesic``: the walk graph's shortest paths, expectile TD or QRL) is
  fitted from scratch on the kept training episodes' z at the first passing round and every
  ``online.head_every``-th after it, for ``online.head_steps`` steps, with the offline fit's own
  functions (:mod:`pcrl.representation.geodesic`). Its own gate: on random pairs of states of one
  held-out episode, its distance must rank the pairs by their steps apart (Spearman) better than
  the same head before its fit (a random map of z ranks them about as z does) and at least as
  well as z's distance. Where the env has a head, the shaping opens only with a head that
  passed; a head that fails (or cannot be fitted yet, e.g. a graph in pieces) leaves the last one
  that passed, or keeps the gate shut.

Randomness: the model's initial weights and every round's draws come from the run's seed through
generators of their own (:func:`torch.random.fork_rng` around every torch call that draws), so
PPO's own random stream is the one it would be without CPC, and the run is the same bytes for the
same seed.
"""

from __future__ import annotations

import copy
from collections import deque
from dataclasses import dataclass

import numpy as np
import torch
from scipy import stats
from torch import nn

from pcrl.config import CpcConfig, OnlineConfig
from pcrl.errors import ConfigError, TrainingError
from pcrl.representation.cpc import (
    CPC,
    batches,
    embed,
    eval_starts,
    evaluate_cpc,
    fit_input_statistics,
    gather_windows,
    info_nce,
    window_starts,
)
from pcrl.representation.geodesic import fit_geodesic, fit_qrl, fit_temporal, make_head, state_graph, subsample

HEAD_PAIRS = 4096
"""Pairs of states of one held-out episode on which a head's distance is ranked against the steps
between them."""


class AgentWalks:
    """The last ``episodes`` finished episodes of ``n_envs`` parallel envs, as a collected data set.

    Feed it what the vector env returns: :meth:`reset` the first observations, :meth:`step` each
    step's observations, ``dones`` and ``infos`` (an ended env's real last state is its
    ``terminal_observation``; ``obs`` holds the first state of its next episode).

    >>> walks = AgentWalks(n_envs=1, episodes=2)
    >>> walks.reset(np.array([[0.0]]))
    >>> for t in (1, 2, 3):
    ...     walks.step(np.array([[float(t)]]), np.array([t == 2]), [{"terminal_observation": np.array([9.0])}])
    >>> obs, episode = walks.data()
    >>> obs[:, 0].tolist(), episode.tolist(), walks.finished
    ([0.0, 1.0, 9.0], [0, 0, 0], 1)
    """

    def __init__(self, n_envs: int, episodes: int) -> None:
        self.open: list[list[np.ndarray]] = [[] for _ in range(n_envs)]
        self.closed: deque[tuple[int, np.ndarray]] = deque(maxlen=episodes)
        self.finished = 0
        """Episodes finished so far (each one's index in the run)."""

    def reset(self, obs: np.ndarray) -> None:
        self.open = [[np.array(o, dtype=np.float32)] for o in obs]

    def step(self, obs: np.ndarray, dones: np.ndarray, infos: list[dict]) -> None:
        for i, (o, done) in enumerate(zip(obs, dones, strict=True)):
            if done:
                self.open[i].append(np.asarray(infos[i]["terminal_observation"], dtype=np.float32))
                self.closed.append((self.finished, np.stack(self.open[i])))
                self.finished += 1
                self.open[i] = []
            self.open[i].append(np.array(o, dtype=np.float32))

    def data(self) -> tuple[np.ndarray, np.ndarray]:
        """The kept episodes' states ``(N, *obs_shape)`` and each row's episode index ``(N,)``."""
        if not self.closed:
            return np.zeros((0,), dtype=np.float32), np.zeros((0,), dtype=np.int64)
        obs = np.concatenate([states for _, states in self.closed])
        episode = np.concatenate([np.full(len(states), index) for index, states in self.closed])
        return obs, episode


@dataclass(frozen=True)
class Round:
    """What one training round measured on the held-out episodes."""

    accuracy: float | None
    """Mean top-1 accuracy over every held-out window (mean over k); None: too few windows yet."""
    chance: float
    passed: bool
    """Whether the gate is open after this round: the accuracy reached its mark and, where the env
    has a head, one passed its own check (this round or before)."""
    trained_windows: int
    held_out_windows: int
    head: str = "none"
    """``none`` (the env has none), ``fitted``, ``failed`` (its check, or its fit), ``kept`` (no fit due)."""
    head_spearman: float | None = None
    """The last fitted head's Spearman against the steps apart, and z's: what its check compared."""
    z_spearman: float | None = None


def state_ids(obs: np.ndarray) -> np.ndarray:
    """Each state's number among the distinct states, in the order first seen, as a column: all the
    walk graph needs to tell states apart (:func:`pcrl.representation.geodesic.state_graph` sorts
    its states' rows, seconds for rows of a maze's map; hashing them takes milliseconds)."""
    seen: dict[bytes, int] = {}
    flat = np.ascontiguousarray(obs.reshape(len(obs), -1))
    return np.array([seen.setdefault(row.tobytes(), len(seen)) for row in flat], dtype=np.int64)[:, None]


class OnlineCpc:
    """One CPC model trained round after round on :class:`AgentWalks` (module doc)."""

    def __init__(self, obs_shape: tuple[int, ...], cfg: CpcConfig, online: OnlineConfig, seed: int) -> None:
        self.cfg, self.online, self.seed = cfg, online, seed
        self.head_cfg = cfg.geodesic
        with torch.random.fork_rng():
            torch.manual_seed(seed)
            self.model = CPC(obs_shape, cfg.model_copy(update={"geodesic": None}))
        self.optimizer = torch.optim.Adam(self.model.parameters(), lr=cfg.learning_rate)
        self.rng = np.random.default_rng([seed, 45])
        self.fitted = False
        self.rounds = 0
        self.passes = 0
        self.head: nn.Module | None = None
        """The last head that passed its check."""

    def frozen(self) -> CPC:
        """A copy of the model to shape with: the encoder as it is now, with the last head that
        passed (the env's ``cpc.geodesic``), or none where the env has none."""
        model = copy.deepcopy(self.model).eval()
        model.geodesic = copy.deepcopy(self.head)
        return model

    @property
    def every_held_out(self) -> int:
        """Every this-many-th finished episode is held out."""
        return max(2, round(1 / self.online.held_out))

    def _batches(self, train: np.ndarray, episode: np.ndarray):
        """``online.steps`` batches of training windows: as many passes over them as that takes."""
        done, per_pass = 0, max(1, len(train) // self.cfg.batch_size)
        while done < self.online.steps:
            n = min(self.online.steps - done, per_pass)
            yield from batches(train, episode, self.cfg.batch_size, n, self.rng, self.cfg.negatives)
            done += n

    def round(self, walks: AgentWalks) -> Round:
        """Trains ``online.steps`` batches on the training episodes' windows, then measures the
        held-out ones (module doc)."""
        self.rounds += 1
        cfg, batch = self.cfg, self.cfg.batch_size
        obs, episode = walks.data()
        starts = window_starts(episode, cfg.context_length) if len(episode) else episode
        held = episode[starts] % self.every_held_out == 0
        train, held_out = starts[~held], starts[held]
        if len(train) < batch or len(held_out) < batch:
            return Round(None, 1 / batch, False, len(train), len(held_out))
        data = torch.from_numpy(obs)
        in_train = ~np.isin(episode, episode[held_out])  # rows of the episodes trained on
        if not self.fitted:
            fit_input_statistics(self.model, data[in_train], cfg.standardize)
            self.fitted = True
        length = cfg.context_length + cfg.predict_length
        self.model.train()
        with torch.random.fork_rng():
            torch.manual_seed(self.seed * 100_003 + self.rounds)
            for rows in self._batches(train, episode):
                windows, valid = gather_windows(data, episode, rows, length, cfg.context_length)
                loss, _ = info_nce(*self.model(windows), valid)
                if not torch.isfinite(loss):
                    raise TrainingError(
                        f"cpc.learning_rate: the online CPC loss became {loss.item()} at round {self.rounds}; "
                        f"lower it (now {cfg.learning_rate})"
                    )
                self.optimizer.zero_grad()
                loss.backward()
                self.optimizer.step()
            self.model.eval()
            every = eval_starts(held_out, episode, batch, cfg.model_copy(update={"window_stride": 1}), self.rng)
            _, accuracy = evaluate_cpc(self.model, data, episode, every, batch)
        mean = float(np.nanmean(accuracy))
        accurate = mean >= self.online.min_accuracy_ratio / batch
        if not accurate or self.head_cfg is None:
            return Round(mean, 1 / batch, accurate, len(train), len(held_out))
        self.passes += 1
        if (self.passes - 1) % self.online.head_every:
            return Round(mean, 1 / batch, self.head is not None, len(train), len(held_out), "kept")
        z = embed(self.model, obs, local=True)
        with torch.random.fork_rng():
            head, start, why = self._fit_head(obs[in_train], z[in_train], episode[in_train])
        if head is None:
            return Round(mean, 1 / batch, self.head is not None, len(train), len(held_out), f"failed ({why})")
        head_rank, start_rank, z_rank = self._rank_steps([head, start], z[~in_train], episode[~in_train])
        if head_rank > start_rank and head_rank >= z_rank:
            self.head = head
        state = "fitted" if self.head is head else "failed"
        return Round(mean, 1 / batch, self.head is not None, len(train), len(held_out), state, head_rank, z_rank)

    def _fit_head(
        self, obs: np.ndarray, z: np.ndarray, episode: np.ndarray
    ) -> tuple[nn.Module | None, nn.Module, str]:
        """A fresh head fitted on the training episodes (or None and why it could not be), and the
        same head as it was before the fit."""
        settings = self.head_cfg.model_copy(update={"fit_steps": self.online.head_steps})
        head = make_head(z.shape[1], settings)
        start = copy.deepcopy(head).eval()
        seed = self.seed * 100_003 + self.rounds
        try:
            if settings.method == "graph":
                rows, gap = subsample(episode, settings.states)
                graph = state_graph(state_ids(obs[rows]), z[rows], gap, settings.neighbours)
                fit_geodesic(head, graph.z, graph.distances, settings, seed)
            else:
                fit = fit_temporal if settings.method == "temporal" else fit_qrl
                fit(head, z, episode, settings, seed, progress=False)
        except ConfigError as err:  # e.g. the episodes' graph in pieces: not yet
            return None, start, str(err).partition(": ")[2]
        return head.eval(), start, ""

    def _rank_steps(self, heads: list[nn.Module], z: np.ndarray, episode: np.ndarray) -> list[float]:
        """Spearman of each head's distance, then of z's, against the steps apart, over
        :data:`HEAD_PAIRS` random pairs of states of one held-out episode."""
        starts = np.r_[0, np.flatnonzero(episode[1:] != episode[:-1]) + 1]
        lengths = np.diff(np.r_[starts, len(episode)])
        walk = self.rng.choice(len(starts), size=HEAD_PAIRS, p=lengths / lengths.sum())
        i, j = (starts[walk] + self.rng.integers(0, lengths[walk], size=(2, HEAD_PAIRS))).astype(int)
        with torch.no_grad():
            spaces = [head(torch.from_numpy(z)).numpy() for head in heads] + [z]
        ranks = [stats.spearmanr(np.linalg.norm(y[i] - y[j], axis=1), np.abs(i - j)).statistic for y in spaces]
        return [float(np.nan_to_num(r, nan=-1.0)) for r in ranks]
