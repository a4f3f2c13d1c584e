"""What the online schemes share (``embedding_online``, ``potential_online``): CPC trained on the
agent's own episodes during the run, the shaped reward switched on by its quality gate.

:class:`OnlineRounds` sits between the env and the shaping wrapper. It hands every step to
:class:`pcrl.representation.online.AgentWalks` and, every ``online.every`` rollouts, runs one
round of :class:`pcrl.representation.online.OnlineCpc`; after a round that passes the gate it
gives the shaping a frozen copy of the encoder and the episodes it measured (a later round that
does not pass keeps the last one that did). Until then the shaping wrapper pays the sparse
reward: the potential is 0 everywhere, the dense reward is the task's own. What the rounds
measured lands in the run's diagnostics, one value per PPO update: ``online_accuracy`` (the last
round's held-out accuracy, NaN before the first round with enough windows), ``online_gate`` (1
once a round passed) and ``online_rounds``.

With a potential, a Φ that changes during training is dynamic potential-based shaping (Devlin &
Kudenko 2012): ``F = γ Φ_{t+1}(s') − Φ_t(s)``, each Φ the one in force when its state was reached
(:class:`pcrl.rl.rewards.potential.PotentialShaping` keeps Φ(s) from the step that reached s, so
a switch between two steps changes only Φ(s')). Devlin and Kudenko show that this keeps the
optimal policies of the task for any schedule of Φ that does not look at the agent's future; here
Φ changes at fixed step counts with a model fitted to past episodes only. The episode-end rules
are the static scheme's: a terminated episode's last state has the goal's Φ (the scale, once the
gate is open; 0 before) if it reached the goal, 0 otherwise; a truncated one keeps Φ of its real
last state (``terminal_observation``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from pcrl.envs import make_env
from pcrl.errors import ConfigError
from pcrl.representation.cpc import CPC
from pcrl.representation.online import AgentWalks, OnlineCpc, Round
from pcrl.rl.rewards import Trainer

OnPass = Callable[[CPC, AgentWalks], None]
"""What a scheme does with an encoder that passed the gate: switch its shaping to it."""


class OnlineRounds(VecEnvWrapper):
    """Passes every step through unchanged; records it and runs a round every ``online.every``
    rollouts of ``n_steps`` steps of the vector env (module doc), inside the rollout's last step:
    after a passing round ``on_pass(encoder, walks)`` gets a frozen copy of the encoder and the
    episodes, and the shaping above pays that step's reward with it."""

    def __init__(self, venv: VecEnv, cpc: OnlineCpc, n_steps: int, on_pass: OnPass) -> None:
        super().__init__(venv)
        self.cpc, self.n_steps, self.on_pass = cpc, n_steps, on_pass
        self.period = cpc.online.every * n_steps
        self.walks = AgentWalks(venv.num_envs, cpc.online.episodes)
        self.steps = 0
        self.last: Round | None = None
        self.opened = False
        self.model: PPO | None = None
        """The learner whose logger gets the rounds' diagnostics (set once it is built)."""

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        self.walks.reset(obs)
        return obs

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        self.walks.step(obs, dones, infos)
        self.steps += 1
        if self.steps % self.period == 0:
            self.last = self.cpc.round(self.walks)
            if self.last.passed:
                self.opened = True
                self.on_pass(self.cpc.frozen(), self.walks)
        if self.steps % self.n_steps == 0:  # a rollout's last step: the update that follows logs it
            self._record()
        return obs, rewards, dones, infos

    def _record(self) -> None:
        if getattr(self.model, "_logger", None) is None:  # not learning (SB3 sets it up in learn)
            return
        accuracy = np.nan if self.last is None or self.last.accuracy is None else self.last.accuracy
        self.model.logger.record("train/online_accuracy", float(accuracy))
        self.model.logger.record("train/online_gate", float(self.opened))
        self.model.logger.record("train/online_rounds", float(self.cpc.rounds))


def online_cpc(trainer: Trainer, obs_shape: tuple[int, ...]) -> OnlineCpc:
    """The run's online CPC: the env's ``cpc`` settings (its head included), its rounds as
    ``online`` says, seeded by the run."""
    if trainer.env.online is None:
        raise ConfigError("online: the online schemes need an online block (every, steps, episodes, held_out)")
    return OnlineCpc(obs_shape, trainer.env.cpc, trainer.env.online, trainer.seed)


def online_learner(trainer: Trainer, shaping: Callable[[VecEnv], VecEnv], on_pass: OnPass) -> PPO:
    """A learner on ``shaping(OnlineRounds(env))``, the rounds reporting to its logger."""
    cfg, walker = trainer.env, trainer.walker
    rounds: list[OnlineRounds] = []

    def wrap(venv: VecEnv) -> VecEnv:
        cpc = online_cpc(trainer, venv.observation_space.shape)
        rounds.append(OnlineRounds(venv, cpc, trainer.ppo_config.n_steps, on_pass))
        return shaping(rounds[-1])

    model = trainer.learner(lambda: make_env(cfg, walker), trainer.seed, wrap=wrap)
    rounds[-1].model = model
    return model

