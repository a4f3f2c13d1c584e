import numpy as np
import pytest

from pcrl.envs.gridworld import GridWorld
from pcrl.envs.maze import Maze
from pcrl.rl.rewards.cluster import GoalClusterReached, GoalClusterReward, TwoStepPolicy

MAZE = Maze.parse("#######\n#.....#\n#....G#\n#######")
# left half cluster 0, right half (with the goal) cluster 1
CLUSTERS = {(int(r), int(c)): int(c >= 4) for r, c in MAZE.free_cells}


def test_entering_goal_cluster_pays_one_and_ends_the_episode():
    env = GoalClusterReward(GridWorld(MAZE), CLUSTERS, goal_cluster=1)
    env.reset(seed=0, options={"cell": (1, 2)})
    step = env.step(1)
    assert step[1:4] == (0.0, False, False) and step[4]["is_success"] is False  # (1, 3): still cluster 0
    step = env.step(1)
    assert step[1:4] == (1.0, True, False) and step[4]["is_success"] is True  # (1, 4): the task's goal, reached


def test_cluster_reward_replaces_env_reward_and_respects_truncation():
    env = GoalClusterReward(GridWorld(MAZE, max_steps=2), CLUSTERS, goal_cluster=1)
    env.reset(seed=0, options={"cell": (1, 1)})
    assert env.step(3)[1:4] == (0.0, False, False)
    assert env.step(3)[1:4] == (0.0, False, True)


def test_unknown_goal_cluster_is_refused():
    with pytest.raises(ValueError, match="goal_cluster=7 is none of the clusters"):
        GoalClusterReward(GridWorld(MAZE), CLUSTERS, goal_cluster=7)


def test_cell_without_cluster_names_the_fix():
    env = GoalClusterReward(GridWorld(MAZE), {(1, 1): 0, (1, 2): 1}, goal_cluster=1)
    env.reset(seed=0, options={"cell": (1, 1)})
    with pytest.raises(KeyError, match="re-run the cluster stage"):
        env.step(2)


def test_reached_flag_is_sticky_and_resets():
    env = GoalClusterReached(GridWorld(MAZE), CLUSTERS, goal_cluster=1)
    _, info = env.reset(seed=0, options={"cell": (1, 3)})
    assert not info["goal_cluster_reached"]
    flags = [env.step(a)[4]["goal_cluster_reached"] for a in (1, 3, 3)]  # in, out, out
    assert flags == [True, True, True]
    assert not env.reset(seed=0, options={"cell": (1, 1)})[1]["goal_cluster_reached"]


def test_two_step_policy_dispatches_per_episode():
    policy = TwoStepPolicy(lambda obs: np.full(len(obs), 1), lambda obs: np.full(len(obs), 2))
    infos = [{"goal_cluster_reached": f} for f in (False, True, True, False)]
    assert policy(np.zeros((4, 3)), infos).tolist() == [1, 2, 2, 1]
    assert policy(np.zeros((1, 3)), infos[1:2]).tolist() == [2]


def test_cluster_bonus_is_paid_once_per_episode_on_top_of_the_task_reward():
    from pcrl.rl.rewards.cluster_bonus import GoalClusterBonus

    env = GoalClusterBonus(GridWorld(MAZE), CLUSTERS, goal_cluster=1, bonus=0.25)
    env.reset(seed=0, options={"cell": (2, 3)})
    steps = [env.step(a) for a in (1, 3, 1, 1)]  # right into the cluster, back out, in again, to the goal
    assert [s[1] for s in steps] == [0.25, 0.0, 0.0, 1.0]
    assert [s[2] for s in steps] == [False, False, False, True]  # entering the cluster ends nothing
    env.reset(seed=0, options={"cell": (2, 3)})
    assert env.step(1)[1] == 0.25  # a new episode pays again
    env.reset(seed=0, options={"cell": (1, 4)})  # starts inside the cluster: no bonus at all
    assert [env.step(a)[1] for a in (3, 1)] == [0.0, 0.0]


def test_the_first_policy_starts_only_where_the_task_starts_and_never_silently_elsewhere():
    """``task.spawn: far`` with the far cells all in the goal's cluster: an error naming cluster.k,
    not a first policy trained from starts the task never uses."""
    from pcrl.errors import ConfigError
    from pcrl.rl.rewards.cluster import first_policy_starts

    outside = [(1, 1), (1, 2), (2, 2)]
    assert first_policy_starts(outside, {(1, 2), (3, 3)}) == [(1, 2)]
    with pytest.raises(ConfigError, match=r"^cluster\.k: every start of the task"):
        first_policy_starts(outside, {(3, 3)})
