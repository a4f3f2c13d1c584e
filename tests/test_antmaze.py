"""AntMaze: the map and its walls, the direction field, bad maps, resets, batched stepping."""

import math

import mujoco
import numpy as np
import pytest

from pcrl.envs.antmaze import OBS_DIM, AntMaze, MazeGeometry, batched_vec_env, share_simulator, step_batch
from pcrl.errors import MazeError

SMALL_U = {
    "layout": "#####\n#S..#\n#G..#\n#####",
    "cell_size": 4.0,
    "thin_walls": (((-2.0, 2.0), (6.0, 2.0)),),
    "thin_wall_thickness": 0.2,
    "goal_size": 2.0,
    "ant_radius": 0.5,
    "resolution": 0.25,
    "keep_clear": 1.5,
    "clear_cost": 4.0,
}
"""A small U of 4 m cells: two corridors joined at the right, the thin wall between them from the
left border to the right column (start centre (0, 4), 4 m from the goal as the crow flies)."""
ENV = {"low_level_steps": 10, "max_steps": 600, "start_noise": 0.75, "contact_forces": True, "wall_height": 1.5,
       "recover_fallen": True}


def geometry(**overrides) -> MazeGeometry:
    return MazeGeometry(**{**SMALL_U, **overrides})


def ant(policy, geo: MazeGeometry | None = None, **overrides) -> AntMaze:
    return AntMaze(policy, geo if geo is not None else geometry(), **{**ENV, **overrides})


def still(state: np.ndarray, command: np.ndarray) -> np.ndarray:
    return np.zeros((len(state), 8))


def scripted(state: np.ndarray, command: np.ndarray) -> np.ndarray:
    """A deterministic stand-in for the walker: depends on both the state and the command."""
    return np.tanh(state[:, 7:15] + np.cos(command)[:, None])


def push(env: AntMaze, force: np.ndarray, steps: int) -> np.ndarray:
    """Pushes the torso with a constant world force for ``steps`` Ant steps; its xy path."""
    xfrc = env.sim.batch.bind("xfrc_applied")
    torso = mujoco.mj_name2id(env.sim.model, mujoco.mjtObj.mjOBJ_BODY, "torso")
    path = []
    for _ in range(steps):
        xfrc[env.index, torso, :3] = force
        env.sim.step(np.zeros((1, 8)), [env.index])
        path.append(env.sim.qpos[env.index, :2].copy())
    return np.array(path)


@pytest.mark.parametrize("thin", [True, False])
def test_the_thin_wall_is_solid(thin):
    geo = geometry() if thin else geometry(thin_walls=())
    env = ant(still, geo)
    env.reset(seed=0, options={"xy": (0.0, 3.5)})
    path = push(env, np.array([0.0, -15.0, 0.0]), 300)  # 15 N (1.7 g) towards the wall for 15 s
    if thin:
        assert path[:, 1].min() > 2.0 + 0.1  # never through the wall's far face
    else:
        assert path[-1, 1] < 1.0  # the same push crosses where there is no wall


def test_the_direction_field_leads_every_free_point_to_the_goal():
    g = geometry()
    angle, free, h, w = g.direction_field, g.free, *g.free.shape
    goal = g.free & g.in_goal(g.grid_xy.reshape(-1, 2)).reshape(h, w)
    assert np.isfinite(g.goal_field[free]).all() and not np.isnan(angle[free]).any()
    for r0, c0 in np.argwhere(free):
        r, c = r0, c0
        for _ in range(h * w):
            if goal[r, c]:
                break
            r, c = r - round(math.sin(angle[r, c])), c + round(math.cos(angle[r, c]))
            assert free[r, c]
        assert goal[r, c], f"from grid point {(r0, c0)}"


def test_path_distance_goes_round_the_thin_wall():
    g = geometry()
    start, goal = np.array([[0.0, 3.5]]), np.array([[0.0, 0.0]])
    assert g.path_distance(start, goal)[0] > 3 * np.hypot(*(start - goal)[0])
    to_square = g.goal_distance(start)[0]  # to the goal square's edge, the centre is ≤ √2 further
    assert to_square < g.path_distance(start, goal)[0] <= to_square + math.sqrt(2) + g.resolution
    assert geometry(thin_walls=()).path_distance(start, goal)[0] == pytest.approx(3.5, abs=0.2)
    assert g.hand_reward(np.array([[8.0, 4.0]]), np.array([[8.0, 3.0]]))[0] > 0  # down, through the gap


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"layout": "#####\n#S..#\n#...#\n#####"}, "exactly one goal"),
        ({"layout": "#####\n#...#\n#G..#\n#####"}, "no start cell"),
        ({"start_cells": [(0, 0)]}, r"start cell \(row, col\) \(0, 0\) is a wall"),
        ({"thin_walls": [((-2.0, 2.0), (10.0, 2.0))]}, r"start cell \(row, col\) \(1, 1\) cannot reach the goal"),
        ({"thin_walls": [((1.0, 1.0), (1.0, 1.0))]}, "zero length"),
    ],
)
def test_bad_maps_say_what_is_wrong(kwargs, message):
    with pytest.raises(MazeError, match=message):
        geometry(**kwargs)


def test_the_goal_square_is_at_the_origin_and_pays_once_reached():
    env = ant(still, low_level_steps=2, max_steps=3)
    obs, info = env.reset(seed=0)
    assert obs.shape == (OBS_DIM,) == env.observation_space.shape == (107,)
    assert not info["is_success"] and 3.0 < info["y"] < 5.0  # the start cell above the thin wall
    env.reset(seed=0, options={"xy": (0.5, -0.5)})
    obs, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0]))
    assert (reward, terminated, truncated, info["is_success"]) == (1.0, True, False, True)
    assert np.any(obs[29:] != 0)  # the feet's contact forces are fresh, not mj_step's stale zeros
    explore = ant(still, low_level_steps=2, max_steps=3, goal_terminates=False)
    explore.reset(seed=0, options={"xy": (0.5, -0.5)})
    results = [explore.step(np.array([0.0, 1.0]))[1:4] for _ in range(3)]
    assert results == [(1.0, False, False), (1.0, False, False), (1.0, False, True)]


def test_reset_is_deterministic_for_a_seed():
    a, b = ant(scripted), ant(scripted)
    assert np.array_equal(a.reset(seed=5)[0], b.reset(seed=5)[0])
    assert not np.array_equal(a.reset(seed=5)[0], a.reset(seed=6)[0])
    a.reset(seed=5)
    b.reset(seed=5)
    for action in ([1.0, 0.0], [0.0, -1.0]):
        assert np.array_equal(a.step(np.array(action))[0], b.step(np.array(action))[0])


def test_batched_steps_equal_single_steps():
    """Envs on one simulator, stepped together, walk exactly as each env alone on its own."""
    single = [ant(scripted, low_level_steps=3, max_steps=1000) for _ in range(3)]
    batch = [ant(scripted, low_level_steps=3, max_steps=1000) for _ in range(3)]
    share_simulator(batch)
    assert len({id(e.sim) for e in batch}) == 1 and len({id(e.sim) for e in single}) == 3
    for i, (s, b) in enumerate(zip(single, batch)):
        assert np.array_equal(s.reset(seed=i)[0], b.reset(seed=i)[0])
    rng = np.random.default_rng(0)
    for t in range(40):
        actions = rng.uniform(-1, 1, (3, 2))
        live = [0, 2] if t % 5 == 4 else [0, 1, 2]  # now and then a subset, as an evaluation steps its live episodes
        expected = [single[i].step(actions[i]) for i in live]
        got = step_batch([batch[i] for i in live], actions[live], scripted)
        for (o1, r1, te1, tr1, i1), (o2, r2, te2, tr2, i2) in zip(expected, got):
            assert np.array_equal(o1, o2) and (r1, te1, tr1, i1) == (r2, te2, tr2, i2)


def test_batched_vec_env_autoresets():
    venv = batched_vec_env([ant(still, low_level_steps=1, max_steps=2) for _ in range(2)], still)
    venv.seed(0)
    obs = venv.reset()
    assert obs.shape == (2, OBS_DIM)
    venv.step(np.zeros((2, 2)))
    _, rewards, dones, infos = venv.step(np.zeros((2, 2)))
    assert dones.all() and all(i["TimeLimit.truncated"] and "terminal_observation" in i for i in infos)


@pytest.mark.parametrize("recover", [True, False])
def test_a_flipped_ant_is_reported_and_righted_if_asked(recover):
    env = ant(still, low_level_steps=2, recover_fallen=recover)
    env.reset(seed=0, options={"xy": (4.0, 4.0)})
    env.sim.qpos[env.index, 2:7] = [0.3, 0.0, 1.0, 0.0, 0.0]  # on its back, 0.3 m up: "healthy" to Ant-v5
    env.sim.batch.forward([env.index])
    obs, _, _, _, info = env.step(np.array([1.0, 0.0]))
    assert info["fallen"]
    upright = 1 - 2 * (obs[4] ** 2 + obs[5] ** 2)
    assert (upright > 0.9) if recover else (upright < 0)
    assert np.hypot(obs[0] - 4.0, obs[1] - 4.0) < 0.5  # where it lay
    assert not env.step(np.array([1.0, 0.0]))[4]["fallen"] or not recover


@pytest.mark.parametrize("thin", [True, False])
def test_regions_count_the_pieces_of_free_space_each_label_covers(thin):
    g = geometry() if thin else geometry(thin_walls=())
    rng = np.random.default_rng(0)
    free = g.grid_xy[g.free]
    xy = free[rng.integers(len(free), size=1500)] + rng.uniform(-0.1, 0.1, size=(1500, 2))
    labels = np.where(xy[:, 0] < 5.0, 0, 1)  # 0: the left two cells, above and below the thin wall
    lone = np.argmin(np.hypot(xy[:, 0] - 1.0, xy[:, 1] - 4.0))
    labels[lone] = 2  # one state of another cluster among 0's: smaller than the ant, no piece
    # the thin wall cuts 0 in two; the right column joins both rows through the passage
    assert g.regions(xy, labels, 4) == ([2, 1, 0, 0] if thin else [1, 1, 0, 0])


@pytest.mark.parametrize(
    "layout", ["#####\n#S..#\n#G..#\n#####", "#######\n#S#...#\n#.#.#.#\n#...#G#\n#######", "S...\n.##.\n...G"]
)
def test_merged_wall_boxes_are_the_solid_of_one_box_per_wall_cell(layout):
    """The walls the simulator gets (cells merged into rectangles) cover exactly the wall cells."""
    geo = geometry(layout=layout, thin_walls=())
    cells = [(r, c) for r in range(-1, geo.maze.shape[0] + 1) for c in range(-1, geo.maze.shape[1] + 1)
             if not geo.maze.is_free(r, c)]  # fmt: skip
    assert len(geo.boxes) < len(cells)
    points = np.random.default_rng(0).uniform(-30, 30, (4000, 2))
    inside_box = np.zeros(len(points), bool)
    for centre, half, _ in geo.boxes:
        inside_box |= np.all(np.abs(points - centre) < half, axis=1)
    inside_cell = np.zeros(len(points), bool)
    for centre in geo.cell_center(np.array(cells)):
        inside_cell |= np.all(np.abs(points - centre) < geo.cell_size / 2, axis=1)
    assert np.array_equal(inside_box, inside_cell)
    area = sum(4 * h[0] * h[1] for _, h, _ in geo.boxes)
    assert area == pytest.approx(len(cells) * geo.cell_size**2)  # no two boxes overlap
