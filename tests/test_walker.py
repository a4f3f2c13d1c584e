"""The direction walker: yaw-invariant features, its training env, the quality metric, save/load."""

import math

import mujoco
import numpy as np
import pytest
from conftest import shipped

from pcrl.config import WalkerSettings
from pcrl.errors import DataError
from pcrl.walker import (
    FEATURE_DIM,
    FRAME_SKIP,
    AntSim,
    DirectionWalkEnv,
    FrozenWalker,
    Trajectory,
    is_healthy,
    save_walker,
    torso_yaw,
    train_walker,
    trajectory_quality,
    walker_features,
    walker_quality,
)

pytestmark = pytest.mark.xdist_group("walker")  # a module fixture: one worker runs the file


def rotate_yaw(state: np.ndarray, angle: float) -> np.ndarray:
    """The same ant turned by ``angle`` about the world z axis (position, orientation, velocity)."""
    out = state.copy()
    c, s = math.cos(angle), math.sin(angle)
    out[:, 0], out[:, 1] = c * state[:, 0] - s * state[:, 1], s * state[:, 0] + c * state[:, 1]
    qz = np.array([math.cos(angle / 2), 0, 0, math.sin(angle / 2)])
    for i, q in enumerate(state[:, 3:7]):  # qz ⊗ q
        w1, x1, y1, z1 = qz
        w2, x2, y2, z2 = q
        out[i, 3:7] = [w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                       w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2]  # fmt: skip
    out[:, 15], out[:, 16] = c * state[:, 15] - s * state[:, 16], s * state[:, 15] + c * state[:, 16]
    return out


@pytest.mark.parametrize("integrator", [None, "implicitfast"])
def test_batched_ants_step_as_a_loop_of_mj_step(integrator):
    """AntSim's one batched call per step gives the bytes of ``mj_step`` on one MjData per ant:
    states, contact forces, and an ant reset alone mid-run."""
    n, sim = 3, AntSim(3, integrator=integrator)
    model = sim.model  # the loop runs the model AntSim built (its integrator set)
    datas = [mujoco.MjData(model) for _ in range(n)]
    rng_sim, rng_loop, actions = np.random.default_rng(7), np.random.default_rng(7), np.random.default_rng(8)

    def reset_loop(ids):
        for i in ids:
            d = datas[i]
            mujoco.mj_resetData(model, d)
            d.qpos[:] = model.qpos0 + rng_loop.uniform(-0.1, 0.1, 15)
            d.qvel[:] = 0.1 * rng_loop.standard_normal(14)
            mujoco.mj_forward(model, d)

    sim.reset(rng_sim)
    reset_loop(range(n))
    for t in range(60):
        a = actions.uniform(-1.5, 1.5, (n, 8))
        sim.step(a)
        for d, ai in zip(datas, np.clip(a, -1, 1)):
            d.ctrl[:] = ai
            mujoco.mj_step(model, d, nstep=FRAME_SKIP)
        if t == 30:
            sim.reset(rng_sim, index=1)
            reset_loop([1])
        assert np.array_equal(sim.state(), np.stack([np.concatenate([d.qpos, d.qvel]) for d in datas]))
    for d in datas:
        mujoco.mj_rnePostConstraint(model, d)
    expected = np.stack([np.clip(d.cfrc_ext[1:], -1, 1).ravel() for d in datas])
    assert np.array_equal(sim.contact_forces(), expected) and np.abs(expected).sum() > 0


def test_an_unknown_integrator_is_refused():
    with pytest.raises(ValueError, match="integrator 'verlet'"):
        AntSim(1, integrator="verlet")


def test_features_ignore_position_and_heading():
    sim = AntSim(4)
    sim.reset(np.random.default_rng(0))
    for _ in range(20):
        sim.step(np.random.default_rng(1).uniform(-1, 1, (4, 8)))
    state, command = sim.state(), np.array([0.3, -2.0, 1.0, 3.0])
    turned = rotate_yaw(state, 1.1)
    np.testing.assert_allclose(torso_yaw(turned), np.angle(np.exp(1j * (torso_yaw(state) + 1.1))), atol=1e-9)
    features = walker_features(state, command)
    assert features.shape == (4, FEATURE_DIM)
    np.testing.assert_allclose(walker_features(turned, command + 1.1), features, atol=1e-5)


def test_walk_env_rewards_velocity_along_the_command_and_redraws_it():
    env = DirectionWalkEnv(episode_steps=30, command_every=10, ctrl_cost=0.5, healthy_reward=1.0)
    obs, info = env.reset(seed=0)
    assert obs.shape == (FEATURE_DIM,) and env.observation_space.contains(obs)
    commands, truncated = [info["command"]], False
    for _ in range(30):
        action = np.full(8, 0.5)
        _, reward, terminated, truncated, info = env.step(action)
        assert reward == pytest.approx(info["forward_velocity"] - 0.5 * 8 * 0.25 + (0.0 if terminated else 1.0))
        commands.append(env.command)
        if terminated:
            break
    assert truncated
    assert len(set(commands)) == 4  # the first and one redraw every 10 steps


def test_quality_of_a_synthetic_trajectory():
    dt, steps = 0.05, 200
    t = np.arange(steps + 1)[:, None] * dt
    heading = math.radians(10)  # walks 10° off its command at 0.8 m/s
    xy0 = np.hstack([0.8 * t * math.cos(heading), 0.8 * t * math.sin(heading)])
    xy1 = np.hstack([-0.6 * t, 0 * t])  # exactly along its command π at 0.6 m/s
    fell = np.zeros((2, steps), bool)
    fell[1, [50, 150]] = True  # two falls in 200 steps
    xy1[51:] += 5.0  # reset somewhere else: the fall's step is dropped
    xy1[151:] += 5.0
    q = trajectory_quality(Trajectory(np.stack([xy0, xy1]), np.array([0.0, math.pi]), fell, dt), window=20)
    a, b = q["per_direction"]
    assert a["speed"] == pytest.approx(0.8 * math.cos(heading))
    assert a["heading_error_deg"] == pytest.approx(10.0)
    assert a["falls_per_1000"] == 0.0
    assert b["speed"] == pytest.approx(0.6)
    assert b["heading_error_deg"] == pytest.approx(0.0, abs=1e-9)
    assert b["falls_per_1000"] == pytest.approx(10.0)
    assert q["speed"] == pytest.approx((a["speed"] + b["speed"]) / 2)


def test_quality_rollout_of_a_still_policy():
    q = walker_quality(lambda s, c: np.zeros((len(s), 8)), directions=4, steps=40, seed=0)
    assert len(q["per_direction"]) == 4
    assert abs(q["speed"]) < 0.2 and q["falls_per_1000"] == 0.0


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    cfg = shipped(WalkerSettings, timesteps=64, n_envs=1, n_steps=64, batch_size=32, n_epochs=1, net_arch=[16])
    model, vecnorm = train_walker(cfg)
    path = tmp_path_factory.mktemp("walker") / "walker.pt"
    save_walker(path, model, vecnorm, {"note": "test"})
    return path, model, vecnorm


def test_frozen_walker_matches_the_trained_policy(saved):
    path, model, vecnorm = saved
    walker = FrozenWalker(path)
    assert walker.meta == {"note": "test"}
    sim = AntSim(5)
    sim.reset(np.random.default_rng(2))
    state, command = sim.state(), np.linspace(-3, 3, 5)
    expected, _ = model.predict(vecnorm.normalize_obs(walker_features(state, command)), deterministic=True)
    np.testing.assert_allclose(walker.act(state, command), np.clip(expected, -1, 1), atol=1e-5)


def test_missing_or_damaged_walker_file_names_it(saved, tmp_path):
    with pytest.raises(DataError, match="nowhere.pt"):
        FrozenWalker(tmp_path / "nowhere.pt")
    blob = saved[0].read_bytes()
    for name, content in [("garbage.pt", b"not a checkpoint"), ("truncated.pt", blob[: len(blob) // 2])]:
        (tmp_path / name).write_bytes(content)
        with pytest.raises(DataError, match=name):
            FrozenWalker(tmp_path / name)


def test_training_is_deterministic_for_a_seed(saved, tmp_path):
    path, *_ = saved
    cfg = shipped(WalkerSettings, timesteps=64, n_envs=1, n_steps=64, batch_size=32, n_epochs=1, net_arch=[16])
    save_walker(tmp_path / "again.pt", *train_walker(cfg))
    a, b = FrozenWalker(path), FrozenWalker(tmp_path / "again.pt")
    for wa, wb in zip(a.weights + a.biases + [a.obs_mean], b.weights + b.biases + [b.obs_mean]):
        np.testing.assert_array_equal(wa, wb)


def test_a_flipped_ant_is_not_healthy():
    upright = np.zeros((2, 29))
    upright[:, 2:4] = [0.55, 1.0]  # z, quaternion w
    flipped = upright.copy()
    flipped[1, 2:7] = [0.27, 0.0, 1.0, 0.0, 0.0]  # on its back at a "healthy" height
    assert is_healthy(flipped, (0.2, 1.0), 0.0).tolist() == [True, False]
    assert is_healthy(flipped, (0.2, 1.0), -2.0).tolist() == [True, True]  # Ant-v5's z test alone


def test_training_on_one_simulator_is_training_on_one_per_ant(monkeypatch, tmp_path):
    """The walker's vector env steps its ants in one call and trains the same weights as SB3's
    DummyVecEnv over an AntSim per env (ants fall and reset on their own clocks: 150-step episodes)."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    import pcrl.walker as walker

    cfg = shipped(WalkerSettings, timesteps=384, n_envs=3, n_steps=64, batch_size=64, n_epochs=1, net_arch=[16],
                  episode_steps=50)  # fmt: skip
    save_walker(tmp_path / "batched.pt", *train_walker(cfg))
    monkeypatch.setattr(walker, "walk_vec_env", lambda envs: DummyVecEnv([lambda e=e: e for e in envs]))
    save_walker(tmp_path / "loop.pt", *train_walker(cfg))
    batched, loop = FrozenWalker(tmp_path / "batched.pt"), FrozenWalker(tmp_path / "loop.pt")
    pairs = zip([*batched.weights, batched.obs_mean], [*loop.weights, loop.obs_mean], strict=True)
    assert all(np.array_equal(a, b) for a, b in pairs)
