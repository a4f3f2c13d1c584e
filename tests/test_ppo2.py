"""stable-baselines' PPO2 value loss (``ppo.value_loss: ppo2``) against the formula, and the rest of
its update against SB3's own."""

import pytest
import torch
import torch.nn.functional as F
from stable_baselines3 import PPO

from pcrl.rl import ppo2
from pcrl.rl.ppo2 import PPO2, value_loss

# Three samples: the clipped error the larger; the unclipped one the larger (SB3 keeps the small
# clipped one); no move at all.
VALUES = torch.tensor([1.0, 3.0, 0.0])
OLD = torch.tensor([0.5, 1.0, 0.0])
RETURNS = torch.tensor([2.0, 1.0, 1.0])


def test_value_loss_is_half_the_larger_squared_error_by_hand():
    # clipped predictions 0.7, 1.2, 0.0: squared errors 1.69, 0.04, 1 against unclipped 1, 4, 1
    assert value_loss(VALUES, OLD, RETURNS, 0.2).item() == pytest.approx(0.5 * (1.69 + 4.0 + 1.0) / 3)
    assert value_loss(VALUES, OLD, RETURNS, None).item() == pytest.approx(0.5 * (1.0 + 4.0 + 1.0) / 3)
    # SB3's loss of the same batch: the clipped errors only, not halved
    clipped = OLD + torch.clamp(VALUES - OLD, -0.2, 0.2)
    assert F.mse_loss(RETURNS, clipped).item() == pytest.approx((1.69 + 0.04 + 1.0) / 3)


def test_the_preset_and_the_key_pick_ppo2(tiny_cfg):
    from pcrl.envs import make_env
    from pcrl.params import load_params
    from pcrl.rl.ppo import build_ppo

    for value, cls in (("sb3", PPO), ("ppo2", PPO2)):
        model = build_ppo(lambda: make_env(tiny_cfg), tiny_cfg.ppo.model_copy(update={"value_loss": value}), seed=0)
        assert type(model) is cls
    preset = load_params().ppo_presets["ppo2"]
    assert preset["value_loss"] == "ppo2" and preset["clip_range_vf"] == 0.2


@pytest.mark.parametrize("clip_vf", [None, 0.2])
def test_ppo2_update_is_sb3s_but_for_the_value_loss(tiny_cfg, monkeypatch, clip_vf):
    """With SB3's value loss patched in, PPO2 trains the very weights SB3's PPO does: the rest of
    the update (surrogate, entropy, normalisation, clipping, optimiser) is SB3's own."""
    from pcrl.envs import make_env
    from pcrl.rl.ppo import build_ppo

    def sb3_loss(values, old, returns, clip):
        predicted = values if clip is None else old + torch.clamp(values - old, -clip, clip)
        return F.mse_loss(returns, predicted)

    cfg = tiny_cfg.ppo.model_copy(update={"clip_range_vf": clip_vf})
    weights = {}
    for value in ("sb3", "ppo2"):
        model = build_ppo(lambda: make_env(tiny_cfg), cfg.model_copy(update={"value_loss": value}), seed=3)
        with monkeypatch.context() as patch:
            patch.setattr(ppo2, "value_loss", sb3_loss)
            model.learn(2 * cfg.rollout)
        weights[value] = torch.cat([p.detach().flatten() for p in model.policy.parameters()])
    assert torch.equal(weights["sb3"], weights["ppo2"])
    # and with its own loss it trains other weights
    model = build_ppo(lambda: make_env(tiny_cfg), cfg.model_copy(update={"value_loss": "ppo2"}), seed=3)
    model.learn(2 * cfg.rollout)
    assert not torch.equal(weights["sb3"], torch.cat([p.detach().flatten() for p in model.policy.parameters()]))
