"""Procedural textures, the rod rasteriser and the textured Pendulum (pcrl.envs.textures)."""

import numpy as np
import pytest

from pcrl.config import TEXTURE_FAMILIES
from pcrl.envs.pendulum import Pendulum
from pcrl.envs.task import angle_of
from pcrl.envs.textures import FAMILIES, ROD_COLOUR, TexturedPendulum, make_texture, render


def test_the_families_are_the_ones_the_params_name_in_the_same_order():
    assert tuple(FAMILIES) == TEXTURE_FAMILIES


@pytest.mark.parametrize("family", list(FAMILIES))
def test_a_texture_follows_from_its_generator_and_each_draw_is_a_new_instance(family):
    first = make_texture(family, 32, np.random.default_rng(5))
    again = make_texture(family, 32, np.random.default_rng(5))
    rng = np.random.default_rng(5)
    make_texture(family, 32, rng)
    other = make_texture(family, 32, rng)
    assert first.shape == (32, 32, 3) and first.dtype == np.uint8
    assert np.array_equal(first, again)
    assert not np.array_equal(first, other)
    assert first.std() > 3  # a texture, not a flat colour


def test_the_families_look_different_from_each_other():
    rng = np.random.default_rng(0)
    means = {f: np.mean([make_texture(f, 32, rng).reshape(-1, 3).mean(0) for _ in range(10)], axis=0) for f in FAMILIES}
    names = list(means)
    gaps = [np.linalg.norm(means[a] - means[b]) for i, a in enumerate(names) for b in names[i + 1 :]]
    assert min(gaps) > 20, means


@pytest.mark.parametrize(("theta", "rod_above"), [(0.0, True), (np.pi, False)])
def test_the_rod_points_up_at_theta_zero_and_down_at_pi(theta, rod_above):
    background = np.full((1, 33, 33, 3), 200, np.uint8)
    frame = render(np.array([theta]), background)[0].astype(float)
    is_rod = np.linalg.norm(frame - ROD_COLOUR, axis=-1) < 30
    above, below = is_rod[:14, 14:19].sum(), is_rod[19:, 14:19].sum()
    assert (above > 8 and below == 0) if rod_above else (below > 8 and above == 0)
    assert not is_rod[:, :8].any() and not is_rod[:, 25:].any()  # a thin rod, not a smear


def test_a_quarter_turn_moves_the_rod_to_the_side_gymnasium_turns_it_to():
    background = np.full((1, 33, 33, 3), 200, np.uint8)
    frame = render(np.array([np.pi / 2]), background)[0].astype(float)
    is_rod = np.linalg.norm(frame - ROD_COLOUR, axis=-1) < 30
    assert is_rod[14:19, :14].sum() > 8 and is_rod[14:19, 19:].sum() == 0  # +θ: counter-clockwise, to the left


def test_the_textured_pendulum_draws_its_own_angle_over_one_background_per_episode():
    env = TexturedPendulum(Pendulum(max_steps=30), ["bricks", "cloth"], size=32)
    obs, info = env.reset(seed=3)
    background, family = env.unwrapped_background(), info["texture"]
    assert family in (0, 2)
    env.action_space.seed(0)
    for _ in range(5):
        obs, _, _, _, info = env.step(env.action_space.sample())
        state = env.unwrapped.state
        theta = angle_of(np.cos(state[0]), np.sin(state[0]))
        # the angle through cos/sin/atan2 may differ in its last bit: at most an edge pixel or two
        assert (obs != render(np.array([theta]), background[None])[0]).any(axis=-1).sum() <= 2
        assert info["texture"] == family and set(info) >= {"theta", "omega", "is_success"}
    backgrounds = {env.reset()[1]["texture"] for _ in range(20)}
    assert backgrounds == {0, 2}


def test_the_same_seed_gives_the_same_frames():
    def frames(seed):
        env = TexturedPendulum(Pendulum(max_steps=30), list(FAMILIES), size=24)
        env.action_space.seed(seed)
        out = [env.reset(seed=seed)[0]]
        out += [env.step(env.action_space.sample())[0] for _ in range(10)]
        return np.stack(out)

    assert np.array_equal(frames(1), frames(1))
    assert not np.array_equal(frames(1), frames(2))


def test_an_unknown_family_is_refused():
    with pytest.raises(ValueError, match="marble"):
        TexturedPendulum(Pendulum(), ["marble"], size=32)
