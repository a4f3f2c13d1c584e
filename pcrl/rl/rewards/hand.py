"""``hand``: the env's hand-shaped reward (Appendix A.3; each env's docstring gives its formula),
in place of the sparse one."""

from __future__ import annotations

from pcrl.envs import make_env
from pcrl.rl.rewards import CONTROL, Scheme, SchemeRun, Trainer
from pcrl.rl.rewards.shaped import dense_run


def build(trainer: Trainer) -> SchemeRun:
    return dense_run(trainer, "hand", make_env(trainer.env).hand_reward)


SCHEME = Scheme("hand", families=CONTROL, colour="#2ca02c", build=build)
