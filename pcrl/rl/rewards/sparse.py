"""``sparse``: the task's own reward, 1 at the goal and 0 elsewhere (the baseline every table
compares with)."""

from __future__ import annotations

from pcrl.envs import make_env
from pcrl.rl.rewards import ANY, Learner, Scheme, SchemeRun, Trainer


def build(trainer: Trainer) -> SchemeRun:
    cfg, walker = trainer.env, trainer.walker
    model = trainer.learner(lambda: make_env(cfg, walker), trainer.seed)
    act = trainer.greedy(model)
    return SchemeRun([Learner("sparse", model, 1.0)], lambda obs, infos: act(obs), lambda: make_env(cfg, walker))


SCHEME = Scheme("sparse", families=ANY, colour="#7f7f7f", build=build)
