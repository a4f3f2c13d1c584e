"""``hand``: the env's hand-shaped reward (Appendix A.3; each env's docstring gives its formula),
in place of the sparse one."""

from __future__ import annotations

from pcrl.envs import make_env
from pcrl.rewards import CONTROL_KINDS, Scheme, SchemeRun, Trainer
from pcrl.rewards.shaped import dense_run


def build(trainer: Trainer) -> SchemeRun:
    return dense_run(trainer, "hand", make_env(trainer.env).hand_reward)


SCHEME = Scheme("hand", kinds=CONTROL_KINDS, colour="#2ca02c", build=build)
