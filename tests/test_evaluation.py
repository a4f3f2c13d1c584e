import gymnasium as gym
import numpy as np
import pytest
from conftest import ROOT

from pcrl.envs import make_env, tracked_fields
from pcrl.envs.gridworld import GridWorld
from pcrl.envs.maze import MOVES, Maze
from pcrl.params import load_params
from pcrl.rl.evaluation import evaluate

MAZE = Maze.parse("#######\n#.#...#\n#.#.#.#\n#...#G#\n#######")


def shortest_path_policy(obs, infos):
    """Moves to the neighbour closest to the goal (an oracle that always succeeds)."""
    dist = MAZE.path_lengths()[MAZE.index[MAZE.goal]]
    actions = []
    for info in infos:
        options = [(dist[MAZE.index[MAZE.step(info["cell"], a)]], a) for a in range(len(MOVES))]
        actions.append(min(options)[1])
    return np.array(actions)


def test_oracle_succeeds_everywhere_in_the_fewest_steps():
    ev = evaluate(shortest_path_policy, lambda: GridWorld(MAZE), episodes=30, seed=0)
    starts = [GridWorld(MAZE).reset(seed=i)[1]["cell"] for i in range(30)]
    optimal = np.mean([MAZE.path_lengths()[MAZE.index[s], MAZE.index[MAZE.goal]] for s in starts])
    assert ev.success_rate == 1.0 and ev.sparse_return == 1.0
    assert ev.mean_steps == ev.steps_to_goal == optimal


def test_a_policy_that_never_moves_fails_with_full_horizon():
    ev = evaluate(lambda obs, infos: np.zeros(len(obs), int), lambda: GridWorld(MAZE, max_steps=7), 10, 0)
    assert (ev.success_rate, ev.sparse_return, ev.mean_steps, ev.steps_to_goal) == (0.0, 0.0, 7.0, None)


def test_same_seed_same_numbers():
    rng = np.random.default_rng(0)
    table = rng.integers(4, size=(5, 7))
    act = lambda obs, infos: np.array([table[i["cell"]] for i in infos])  # noqa: E731
    a = evaluate(act, lambda: GridWorld(MAZE), 20, seed=5)
    b = evaluate(act, lambda: GridWorld(MAZE), 20, seed=5)
    assert a == b


class ScriptedEnv(gym.Env):
    """A tiny fake task: the episode ends after ``ends_at`` steps, terminated or truncated, and
    reports ``is_success`` True from step ``succeeds_at`` on (never if None)."""

    observation_space = gym.spaces.Box(0.0, 1.0, (1,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def __init__(self, ends_at: int, terminates: bool, succeeds_at: int | None) -> None:
        self.ends_at, self.terminates, self.succeeds_at = ends_at, terminates, succeeds_at
        self.t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1, np.float32), {"is_success": False}

    def step(self, action):
        self.t += 1
        success = self.succeeds_at is not None and self.t >= self.succeeds_at
        end = self.t >= self.ends_at
        info = {"is_success": success, "x": 10.0 * self.t}  # x: a truth field that grows each step
        return np.zeros(1, np.float32), float(success), end and self.terminates, end and not self.terminates, info


def scripted(*kinds: dict):
    """A ``make_env`` that hands out the scripted envs in turn (episode i gets ``kinds[i]``)."""
    made = iter(kinds)
    return lambda: ScriptedEnv(**next(made))


def test_only_episodes_the_env_calls_successful_count():
    falls = {"ends_at": 3, "terminates": True, "succeeds_at": None}  # ends early: fell over, no goal
    reaches = {"ends_at": 2, "terminates": True, "succeeds_at": 2}
    times_out = {"ends_at": 5, "terminates": False, "succeeds_at": None}
    act = lambda obs, infos: np.zeros(len(obs), int)  # noqa: E731
    ev = evaluate(act, scripted(falls, reaches, times_out, reaches), episodes=4, seed=0)
    assert ev.success_rate == 0.5 and ev.steps_to_goal == 2.0
    assert ev.sparse_return == 0.5 and ev.mean_steps == (3 + 2 + 5 + 2) / 4
    only_falls = evaluate(act, scripted(falls, falls), episodes=2, seed=0)
    assert (only_falls.success_rate, only_falls.steps_to_goal) == (0.0, None)


def test_tracked_fields_are_recorded_where_each_episode_ends():
    """The mean over episodes of the field on each episode's last step: not the first, not the
    running value of the longest episode."""
    short = {"ends_at": 2, "terminates": True, "succeeds_at": 2}
    long = {"ends_at": 6, "terminates": False, "succeeds_at": None}
    act = lambda obs, infos: np.zeros(len(obs), int)  # noqa: E731
    ev = evaluate(act, scripted(short, long, long), episodes=3, seed=0, tracked=("x",))
    assert ev.at_end == {"x": (20.0 + 60.0 + 60.0) / 3}
    assert ev.as_dict()["end_x"] == ev.at_end["x"]
    untracked = evaluate(act, scripted(short), episodes=1, seed=0)
    assert list(untracked.as_dict()) == ["success_rate", "sparse_return", "mean_steps", "steps_to_goal"]


def test_halfcheetah_tracks_x_and_the_mazes_track_nothing():
    assert tracked_fields(ENVS["halfcheetah"]) == ("x",)
    assert tracked_fields(ENVS["umaze"]) == tracked_fields(ENVS["antmaze"]) == ()
    make = lambda: make_env(ENVS["halfcheetah"], max_steps=5)  # noqa: E731
    ev = evaluate(lambda obs, infos: np.ones((len(obs), 6)), make, episodes=2, seed=0, tracked=("x",))
    env = make()
    env.reset(seed=0)
    for _ in range(5):
        obs, *_ = env.step(np.ones(6))
    env.reset(seed=1)
    for _ in range(5):
        other, *_ = env.step(np.ones(6))
    assert ev.at_end["x"] == pytest.approx((obs[0] + other[0]) / 2)


def test_an_env_without_is_success_is_refused():
    class Silent(ScriptedEnv):
        def step(self, action):
            obs, reward, terminated, truncated, _ = super().step(action)
            return obs, reward, terminated, truncated, {}

    with pytest.raises(KeyError, match="Silent does not report info\\['is_success'\\]"):
        evaluate(lambda obs, infos: np.zeros(len(obs), int), lambda: Silent(1, True, 1), episodes=1, seed=0)


ENVS = load_params(ROOT / "params.yaml").envs


def still_walker(states: np.ndarray, commands: np.ndarray) -> np.ndarray:
    """AntMaze's low level without the trained walker: zero torques (the envs only need stepping)."""
    return np.zeros((len(states), 8))


@pytest.mark.parametrize("goal_terminates", [True, False])
@pytest.mark.parametrize("name", sorted(ENVS))
def test_every_env_reports_is_success_on_every_step(name, goal_terminates):
    """A bool on every step (and after reset), True exactly when the sparse reward pays; an episode
    the goal ends is a success."""
    cfg = ENVS[name]
    walker, extra = (still_walker, {"low_level_steps": 1}) if cfg.kind == "antmaze" else (None, {})
    env = make_env(cfg, walker, max_steps=8, goal_terminates=goal_terminates, **extra)
    env.action_space.seed(0)
    _, info = env.reset(seed=0)
    assert type(info["is_success"]) is bool
    for _ in range(20):
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert type(info["is_success"]) is bool, type(info["is_success"])
        assert info["is_success"] == (reward == 1.0)
        assert info["is_success"] or not terminated
        if terminated or truncated:
            env.reset()
    env.reset(seed=0)
    _, reward, terminated, _, info = step_onto_the_goal(env, cfg.kind)
    assert info["is_success"] is True and reward == 1.0 and terminated == goal_terminates  # and it does say True


def step_onto_the_goal(env, kind: str):
    """Puts the env's state next to (or at) its goal and takes the step that reaches it."""
    if kind == "gridworld":
        maze = env.maze
        cell, action = next((tuple(c), a) for c in maze.free_cells for a in range(4)
                            if maze.step(tuple(c), a) == maze.goal and tuple(c) != maze.goal)  # fmt: skip
        env.reset(seed=0, options={"cell": cell})
        return env.step(action)
    if kind == "antmaze":
        env.reset(seed=0, options={"xy": (0.0, 0.0)})  # the goal square's centre
        return env.step(np.array([1.0, 0.0]))
    sim = env.unwrapped
    if kind == "pendulum":
        for _ in range(env.hold_steps - 1):
            sim.state = np.array([0.0, 0.0])
            env.step(np.zeros(1))
        sim.state = np.array([0.0, 0.0])  # upright at rest, for the hold's last step
        return env.step(np.zeros(1))
    qpos, qvel = sim.data.qpos.copy(), np.zeros_like(sim.data.qvel)
    if kind == "halfcheetah":
        qpos[0] = env.goal_x + 1.0
    else:  # reacher: the arm posed on its target by inverse kinematics
        from pcrl.envs.reacher import inverse_kinematics

        q1, q2 = inverse_kinematics(qpos[None, 2:4])
        qpos[:2] = q1[0], q2[0]
    sim.set_state(qpos, qvel)
    return env.step(np.zeros(env.action_space.shape, np.float32))
