"""Pendulum, Reacher, HalfCheetah: goal predicates, goal states s_g, hand-shaped rewards."""

import mujoco
import numpy as np
import pytest

from pcrl.envs.halfcheetah import HalfCheetah, halfcheetah_hand_reward
from pcrl.envs.pendulum import Pendulum, pendulum_hand_reward
from pcrl.envs.reacher import FOREARM, UPPER_ARM, Reacher, fingertip, inverse_kinematics, reacher_hand_reward


def hold_pendulum(env: Pendulum, theta: float, steps: int) -> list[tuple[float, bool]]:
    """Puts the pendulum at ``theta`` at rest before every step; (reward, terminated) per step."""
    out = []
    for _ in range(steps):
        env.unwrapped.state = np.array([theta, 0.0])
        _, reward, terminated, _, _ = env.step(np.zeros(1, np.float32))
        out.append((reward, terminated))
    return out


@pytest.mark.parametrize(("theta", "held"), [(0.0, True), (0.09, True), (-0.09, True), (0.2, False), (np.pi, False)])
def test_pendulum_goal_needs_five_steps_within_the_angle(theta, held):
    env = Pendulum()
    env.reset(seed=0)
    steps = hold_pendulum(env, theta, 5)
    assert steps[:4] == [(0.0, False)] * 4
    assert steps[4] == ((1.0, True) if held else (0.0, False))


def test_pendulum_hold_counter_restarts_when_the_arm_leaves_the_goal():
    env = Pendulum()
    env.reset(seed=0)
    hold_pendulum(env, 0.0, 4)
    hold_pendulum(env, 1.0, 1)  # leaves: the count starts again
    assert [r for r, _ in hold_pendulum(env, 0.0, 5)] == [0.0, 0.0, 0.0, 0.0, 1.0]
    env.reset(seed=1)  # and a reset clears it too
    assert env.held == 0


def test_pendulum_goal_state_is_upright_at_rest():
    env = Pendulum()
    goal = env.goal_states(np.zeros((3, 3), np.float32))
    np.testing.assert_array_equal(goal, [[[1, 0, 0]]] * 3)
    assert env.truth(goal[0, 0]) == {"theta": 0.0, "omega": 0.0}
    np.testing.assert_allclose(env.goal_distance(np.array([[np.cos(2.0), np.sin(-2.0), 5.0]])), [2.0], atol=1e-6)


def test_pendulum_hand_reward_is_the_paper_formula():
    theta, omega, a = np.array([0.3, -1.0]), np.array([2.0, -4.0]), np.array([[1.5], [-2.0]])
    expected = -(theta**2 + 0.1 * np.abs(omega) + 0.01 * np.abs(a[:, 0]))
    np.testing.assert_allclose(pendulum_hand_reward(theta, omega, a, 0.1, 0.01), expected)
    env = Pendulum(hand_alpha=0.1, hand_beta=0.01)
    next_obs = np.column_stack([np.cos(theta), np.sin(theta), omega]).astype(np.float32)
    np.testing.assert_allclose(env.hand_reward(next_obs * 0, a, next_obs), expected, rtol=1e-5)


@pytest.mark.parametrize("branch", [0, 1])
@pytest.mark.parametrize("seed", range(12))
def test_reacher_inverse_kinematics_puts_the_fingertip_on_the_target(seed, branch):
    """s_g: MuJoCo's own forward kinematics of either IK pose lands on the target."""
    env = Reacher()
    obs, _ = env.reset(seed=seed)
    goals = env.goal_states(obs[None])[0]
    assert goals.shape == (2, 10)
    goal = goals[branch]
    assert np.sign(goal[3]) == (1, -1)[branch] or abs(goal[3]) < 1e-6  # sin(elbow): one bent each way
    model, data = env.unwrapped.model, env.unwrapped.data
    qpos = data.qpos.copy()
    qpos[:2] = np.arctan2(goal[2:4], goal[0:2])
    data.qpos[:], data.qvel[:] = qpos, 0.0
    mujoco.mj_forward(model, data)
    tip, target = data.body("fingertip").xpos[:2], data.body("target").xpos[:2]
    if np.linalg.norm(target) >= FOREARM - UPPER_ARM:  # reachable (all but 0.25 % of targets)
        np.testing.assert_allclose(tip, target, atol=1e-6)
        assert env.at_goal(env.unwrapped._get_obs().astype(np.float32))
    np.testing.assert_allclose(goal[4:6], obs[4:6])  # the target stays
    np.testing.assert_array_equal(goal[6:], 0.0)  # at rest, fingertip on target


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_reacher_inverse_kinematics_inverts_forward_kinematics(sign):
    rng = np.random.default_rng(0)
    shoulder, elbow = rng.uniform(-np.pi, np.pi, 500), sign * rng.uniform(0.05, np.pi - 0.05, 500)
    q1, q2 = inverse_kinematics(fingertip(shoulder, elbow), sign)
    np.testing.assert_allclose(fingertip(q1, q2), fingertip(shoulder, elbow), atol=1e-9)
    np.testing.assert_allclose(q2, elbow, atol=1e-6)


@pytest.mark.parametrize(("gap", "reached"), [(0.0, True), (0.019, True), (0.021, False), (0.1, False)])
def test_reacher_goal_is_the_fingertip_within_the_radius(gap, reached):
    env = Reacher(goal_radius=0.02)
    obs = np.zeros(10, np.float32)
    obs[8:10] = [gap * 0.6, gap * 0.8]
    assert env.at_goal(obs) is reached


def test_reacher_episode_terminates_with_reward_one_at_the_target():
    env = Reacher()
    obs, _ = env.reset(seed=3)
    goal = env.goal_states(obs[None])[0, 1]
    u = env.unwrapped
    qpos = u.data.qpos.copy()
    qpos[:2] = np.arctan2(goal[2:4], goal[0:2])
    u.set_state(qpos, np.zeros(u.model.nv))
    _, reward, terminated, truncated, info = env.step(np.zeros(2, np.float32))
    assert (reward, terminated, truncated, info["is_success"]) == (1.0, True, False, True)


def test_reacher_hand_reward_is_the_paper_formula():
    gap, a = np.array([[0.3, 0.4], [0.0, 0.0]]), np.array([[0.6, 0.8], [1.0, 0.0]])
    np.testing.assert_allclose(reacher_hand_reward(gap, a, 0.1), [-(0.5 + 0.1), -0.1])


def test_halfcheetah_observation_keeps_x_and_goal_is_x_ten():
    env = HalfCheetah()
    obs, info = env.reset(seed=0)
    assert obs.shape == (18,) and info["x"] == pytest.approx(obs[0])
    goal = env.goal_states(obs[None])[0, 0]
    assert env.goal_states(obs[None]).shape == (1, 1, 18)
    assert goal[0] == 10.0 and not goal[1:].any()  # the rest pose moved to x = 10, at rest
    assert env.at_goal(goal) and not env.at_goal(obs)
    below = goal.copy()
    below[0] = 9.999
    assert not env.at_goal(below)
    np.testing.assert_allclose(env.goal_distance(np.stack([obs, goal])), [10 - obs[0], 0.0], rtol=1e-6)


def test_halfcheetah_reaching_x_ten_ends_the_episode():
    env = HalfCheetah()
    env.reset(seed=0)
    u = env.unwrapped
    qpos = u.data.qpos.copy()
    qpos[0] = 10.5
    u.set_state(qpos, u.data.qvel.copy())
    _, reward, terminated, _, info = env.step(np.zeros(6, np.float32))
    assert (reward, terminated, info["is_success"]) == (1.0, True, True)


def test_halfcheetah_hand_reward_is_progress_minus_action_norm():
    a = np.array([[0.6, 0.8, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0]])
    np.testing.assert_allclose(halfcheetah_hand_reward(np.array([1.0, 2.0]), np.array([1.3, 1.5]), a, 0.1),
                               [0.3 - 0.1, -0.5])  # fmt: skip
    env = HalfCheetah(hand_alpha=0.1)
    np.testing.assert_allclose(env.action_penalty(a), [-0.1, 0.0])


@pytest.mark.parametrize("task", [Pendulum, Reacher, HalfCheetah])
def test_exploration_mode_walks_through_the_goal(task):
    """``goal_terminates=False``: the goal pays but does not end the episode; the horizon is the given one."""
    env = task(max_steps=7, goal_terminates=False)
    env.reset(seed=0)
    env.at_goal = lambda obs: True
    ends = [env.step(env.action_space.sample())[2:4] for _ in range(7)]
    assert ends == [(False, False)] * 6 + [(False, True)]


@pytest.mark.parametrize("task", [Pendulum, Reacher, HalfCheetah])
def test_same_seed_same_episode(task):
    def rollout() -> np.ndarray:
        env = task()
        obs, _ = env.reset(seed=5)
        env.action_space.seed(5)
        return np.stack([obs] + [env.step(env.action_space.sample())[0] for _ in range(20)])

    np.testing.assert_array_equal(rollout(), rollout())


@pytest.mark.parametrize(
    ("env", "obs_dim", "action_dim", "horizon"),
    [("pendulum", 3, 1, 200), ("reacher", 10, 2, 50), ("halfcheetah", 18, 6, 1000)],
)
def test_shipped_env_blocks_build_the_paper_envs(env, obs_dim, action_dim, horizon):
    """Table A.1's dimensions and horizons (Reacher-v5 has 10 dims: v2's constant z offset is gone)."""
    from conftest import ROOT

    from pcrl.envs import make_env, step_schema
    from pcrl.params import load_params

    cfg = load_params(ROOT / "params.yaml").envs[env]
    task = make_env(cfg)
    assert task.observation_space.shape == (obs_dim,) and task.action_space.shape == (action_dim,)
    assert task.env.spec.max_episode_steps == horizon
    schema = step_schema(cfg)
    assert schema.obs_shape == (obs_dim,) and schema.action_dim == action_dim
    assert list(schema.truth) == list(type(task).truth_fields)
    collect = make_env(cfg, max_steps=cfg.collect.steps, goal_terminates=False)
    assert collect.env.spec.max_episode_steps == cfg.collect.steps and not collect.goal_terminates


def test_halfcheetah_keeps_mujocos_known_model_warning_quiet(capfd, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    HalfCheetah()
    assert "settotalmass" not in capfd.readouterr().out
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
