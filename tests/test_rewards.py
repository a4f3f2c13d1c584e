"""The registry of reward schemes: discovery, validation, and what tables and plots read from it."""

import importlib
import pkgutil

import pytest
from conftest import ROOT

import pcrl.rl.rewards
from pcrl.envs.kind import FAMILIES
from pcrl.errors import ConfigError
from pcrl.params import load_params
from pcrl.rl.rewards import SCHEMES, check_schemes, colours, schemes_for

PARAMS = load_params(ROOT / "params.yaml")
SHIPPED = ("cluster", "cluster_bonus", "cluster_potential", "embedding", "embedding_online", "features", "hand",
           "oracle", "potential", "potential_online", "raw", "raw_potential", "sparse")  # fmt: skip


def test_every_module_with_a_scheme_is_registered_under_its_own_name():
    modules = [m.name for m in pkgutil.iter_modules(pcrl.rl.rewards.__path__)]
    with_scheme = [m for m in modules if hasattr(importlib.import_module(f"pcrl.rl.rewards.{m}"), "SCHEME")]
    assert sorted(SCHEMES) == sorted(with_scheme) and set(SHIPPED) <= set(SCHEMES)  # a user's own scheme may join
    assert all(name == scheme.name for name, scheme in SCHEMES.items())
    assert all(set(scheme.families) <= set(FAMILIES) for scheme in SCHEMES.values())


def test_schemes_per_kind_in_table_order():
    def shipped_for(kind: str) -> list[str]:
        return [s for s in schemes_for(kind) if s in SHIPPED]

    online = ["embedding_online", "potential_online"]
    assert shipped_for("gridworld") == ["sparse", "cluster", "cluster_bonus", "cluster_potential", "embedding",
                                        "potential", "oracle", *online]  # fmt: skip
    for kind in ("pendulum", "reacher", "halfcheetah", "antmaze"):
        assert shipped_for(kind) == ["sparse", "hand", "raw", "features", "embedding", "potential", "oracle",
                                     *online, "raw_potential"]  # fmt: skip
    assert set(colours()) == set(SCHEMES)


@pytest.mark.parametrize(
    ("env", "schemes", "message"),
    [
        ("umaze", ["sparse", "magic"], "envs.umaze.ppo.schemes: unknown reward scheme magic"),
        ("pendulum", ["sparse", "cluster"], "envs.pendulum.ppo.schemes: cluster not available for kind 'pendulum'"),
        ("umaze", ["features"], "envs.umaze.ppo.schemes: features not available for kind 'gridworld'"),
        ("pendulum", ["cluster_potential"], "envs.pendulum.ppo.schemes: cluster_potential not available for kind"),
        ("reacher", ["hand", "hand"], "envs.reacher.ppo.schemes: a scheme is listed twice"),
    ],
)
def test_bad_schemes_are_one_line_naming_the_key(env, schemes, message):
    cfg = PARAMS.envs[env]
    bad = cfg.model_copy(update={"ppo": cfg.ppo.model_copy(update={"schemes": schemes})})
    with pytest.raises(ConfigError, match=message):
        check_schemes(env, bad)


def test_every_shipped_env_trains_valid_schemes():
    for env, cfg in PARAMS.envs.items():
        check_schemes(env, cfg)
