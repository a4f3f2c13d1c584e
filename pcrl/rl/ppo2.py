"""stable-baselines' PPO2 value loss on stable-baselines3's PPO (``ppo.value_loss: ppo2``).

The two libraries' PPO agree but for the value term. With value clipping, SB3 takes the squared
error of the clipped prediction only, ``mean((R - V_clip)²)``; PPO2 (``ppo2.py`` of stable-baselines
2.10) takes the larger of the clipped and the unclipped errors, and halves it:

    V_clip = V_old + clip(V - V_old, -ε_vf, ε_vf)
    L_vf   = 0.5 · mean(max((V - R)², (V_clip - R)²))

and without clipping ``0.5 · mean((V - R)²)``: half SB3's. Both add ``vf_coef · L_vf`` to the loss.
:class:`PPO2` is SB3's ``PPO`` whose update computes :func:`value_loss` instead; everything else
(advantage normalisation per minibatch, the clipped surrogate, the entropy bonus, gradient
clipping, Adam with eps 1e-5, what it logs) is SB3's own ``PPO.train``.
"""

from __future__ import annotations

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.utils import explained_variance


def value_loss(
    values: torch.Tensor, old_values: torch.Tensor, returns: torch.Tensor, clip: float | None
) -> torch.Tensor:
    """PPO2's value loss of a minibatch (module doc); ``clip`` None: no clipping."""
    unclipped = (values - returns) ** 2
    if clip is None:
        return 0.5 * unclipped.mean()
    clipped = (old_values + torch.clamp(values - old_values, -clip, clip) - returns) ** 2
    return 0.5 * torch.maximum(unclipped, clipped).mean()


class PPO2(PPO):
    """SB3's PPO with PPO2's value loss (module doc)."""

    def train(self) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        clip_range = self.clip_range(self._current_progress_remaining)  # type: ignore[operator]
        clip_vf = None if self.clip_range_vf is None else self.clip_range_vf(self._current_progress_remaining)  # type: ignore[operator]
        entropy_losses, pg_losses, value_losses, clip_fractions, approx_kl_divs = [], [], [], [], []
        for _ in range(self.n_epochs):
            approx_kl_divs = []
            for batch in self.rollout_buffer.get(self.batch_size):
                actions = batch.actions
                if isinstance(self.action_space, spaces.Discrete):
                    actions = batch.actions.long().flatten()
                values, log_prob, entropy = self.policy.evaluate_actions(batch.observations, actions)
                values = values.flatten()
                advantages = batch.advantages
                if self.normalize_advantage and len(advantages) > 1:
                    advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
                ratio = torch.exp(log_prob - batch.old_log_prob)
                clipped_ratio = torch.clamp(ratio, 1 - clip_range, 1 + clip_range)
                surrogate = torch.min(advantages * ratio, advantages * clipped_ratio)
                policy_loss = -surrogate.mean()
                vf_loss = value_loss(values, batch.old_values, batch.returns, clip_vf)
                entropy_loss = torch.mean(log_prob) if entropy is None else -torch.mean(entropy)
                loss = policy_loss + self.ent_coef * entropy_loss + self.vf_coef * vf_loss

                pg_losses.append(policy_loss.item())
                clip_fractions.append(torch.mean((torch.abs(ratio - 1) > clip_range).float()).item())
                value_losses.append(vf_loss.item())
                entropy_losses.append(entropy_loss.item())
                with torch.no_grad():
                    log_ratio = log_prob - batch.old_log_prob
                    approx_kl_divs.append(torch.mean((torch.exp(log_ratio) - 1) - log_ratio).cpu().numpy())

                self.policy.optimizer.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
                self.policy.optimizer.step()
            self._n_updates += 1

        buffer = self.rollout_buffer
        self.logger.record("train/entropy_loss", np.mean(entropy_losses))
        self.logger.record("train/policy_gradient_loss", np.mean(pg_losses))
        self.logger.record("train/value_loss", np.mean(value_losses))
        self.logger.record("train/approx_kl", np.mean(approx_kl_divs))
        self.logger.record("train/clip_fraction", np.mean(clip_fractions))
        self.logger.record("train/loss", loss.item())
        explained = explained_variance(buffer.values.flatten(), buffer.returns.flatten())
        self.logger.record("train/explained_variance", explained)
        if hasattr(self.policy, "log_std"):
            self.logger.record("train/std", torch.exp(self.policy.log_std).mean().item())
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/clip_range", clip_range)
        if clip_vf is not None:
            self.logger.record("train/clip_range_vf", clip_vf)
