"""The texture study's three numbers (pcrl.analysis.texture_probe) on encoders whose answer is known."""

import numpy as np
import pytest

from pcrl.analysis.texture_probe import (
    compare,
    cross_texture_distance,
    frames_on,
    probe_states,
)
from pcrl.envs.textures import ROD_COLOUR

pytestmark = pytest.mark.xdist_group("texture_probe")  # a module fixture: one worker runs the file

FAMILIES = ["bricks", "sand", "cloth", "wood"]
SIZE = 24


def rod_angle(frames: np.ndarray) -> np.ndarray:
    """An encoder that sees only the rod: (cos, sin) of the mean direction of rod pixels."""
    rod = np.linalg.norm(frames.astype(float) - ROD_COLOUR, axis=-1) < 60
    y, x = np.mgrid[: frames.shape[1], : frames.shape[2]] - (frames.shape[1] - 1) / 2
    dx, dy = (rod * x).sum((1, 2)), (rod * y).sum((1, 2))
    theta = np.arctan2(-dx, -dy)  # counter-clockwise from upright
    return np.stack([np.cos(theta), np.sin(theta)], axis=1)


def background(frames: np.ndarray) -> np.ndarray:
    """An encoder that sees only the background: the frame's mean colour."""
    return frames.reshape(len(frames), -1, 3).mean(axis=1) / 255


@pytest.fixture(scope="module")
def probe():
    states = probe_states(400, seed=0)
    return states, {f: frames_on(f, states, SIZE, instances=4, seed=0) for f in FAMILIES}


def run(embed, probe):
    states, frames = probe
    metrics, labels = compare(embed, frames, states, FAMILIES[:3], "wood", k=4, ridge=1e-3, seed=0)
    return metrics, labels


def test_an_encoder_of_the_rod_alone_transfers_to_the_held_out_texture(probe):
    metrics, labels = run(rod_angle, probe)
    r2 = metrics["probe_r2"]["wood"]
    assert r2["cos_theta"] > 0.95 and r2["sin_theta"] > 0.95
    assert abs(r2["omega"]) < 0.05  # a frame does not show the speed
    assert metrics["ari"]["wood"] > 0.9 and metrics["ari"]["train"] > 0.9
    assert metrics["cross_texture_distance"]["wood"] < 0.1
    assert set(labels) == set(FAMILIES) and all(len(v) == 400 for v in labels.values())


def test_an_encoder_of_the_background_alone_fails_all_three(probe):
    metrics, _ = run(background, probe)
    r2 = metrics["probe_r2"]["wood"]
    assert r2["cos_theta"] < 0.1 and r2["sin_theta"] < 0.1
    assert metrics["ari"]["wood"] < 0.1
    assert metrics["cross_texture_distance"]["wood"] > 1  # the background moves it more than the state


def test_the_cross_texture_distance_is_relative_to_the_distance_between_states():
    rng = np.random.default_rng(0)
    z = rng.normal(size=(500, 8))
    assert cross_texture_distance(z, z, 0) == 0
    assert cross_texture_distance(z, 10 * z, 0) == pytest.approx(cross_texture_distance(0.1 * z, z, 0))
    shuffled = z[rng.permutation(500)]  # another family that scrambles the states: as far as different states
    assert cross_texture_distance(z, shuffled, 0) == pytest.approx(1, abs=0.1)


def test_the_probe_frames_follow_from_the_seed_and_differ_between_families():
    states = probe_states(10, seed=2)
    assert np.array_equal(frames_on("sand", states, SIZE, 3, 2), frames_on("sand", states, SIZE, 3, 2))
    assert not np.array_equal(frames_on("sand", states, SIZE, 3, 2), frames_on("wood", states, SIZE, 3, 2))
    assert np.array_equal(probe_states(10, 2).theta, states.theta)
