"""The online schemes (pcrl/rl/rewards/online.py): CPC learnt on the agent's own episodes, the
shaped reward held back until its quality gate opens, and the same bytes for the same seed."""

from __future__ import annotations

import numpy as np
import pytest

from pcrl.config import GeodesicConfig, OnlineConfig
from pcrl.errors import ConfigError
from pcrl.representation import online
from pcrl.representation.geodesic import state_graph
from pcrl.representation.online import AgentWalks
from pcrl.rl import rewards
from pcrl.rl.ppo import RunSpec, RunTrainer, train_run
from pcrl.rl.rewards.online import OnlineRounds

ONLINE = {"every": 1, "steps": 40, "episodes": 60, "held_out": 0.25, "head_every": 2, "head_steps": 300,
          "min_accuracy_ratio": 3.0}
ONLINE_SCHEMES = sorted(rewards.NEEDS_ONLINE)
ROUNDS = 24
"""Rounds the gate tests step through (the gate first opens at round 7 on the tiny maze, at 12
with the corridor's head)."""


CORRIDOR = """
#########
#.......#
#######.#
#.......#
#.#######
#......G#
#########
"""
"""A winding corridor, where steps along it and a state's z can disagree."""
GRAPH = {"method": "graph", "states": 2000, "neighbours": 0, "dimensions": 4, "fit_steps": 3000}
"""The mazes' head (the walk graph's shortest paths), small."""


def online_config(tiny_cfg, head: str):
    """The tiny maze with rounds after every rollout, Φ from ``z``; or, with a ``graph`` head fitted
    online, the corridor."""
    cfg = tiny_cfg.model_copy(update={"online": OnlineConfig.model_validate(ONLINE)})
    if head == "z":
        return cfg
    cpc = cfg.cpc.model_copy(update={"geodesic": GeodesicConfig.model_validate(GRAPH)})
    task = cfg.task.model_copy(update={"maze": CORRIDOR, "max_steps": 40})
    return cfg.model_copy(update={"cpc": cpc, "task": task})


def stack_of(venv) -> list:
    """The wrappers from the learner's env down to the envs."""
    out = [venv]
    while hasattr(out[-1], "venv"):
        out.append(out[-1].venv)
    return out


def shuffled(data):
    """AgentWalks.data with every kept state moved to a random row (the episodes' boundaries kept):
    a window's states are then unrelated draws, nothing to predict."""

    def scrambled(self):
        obs, episode = data(self)
        return obs[np.random.default_rng(0).permutation(len(obs))], episode

    return scrambled


def step_rewards(cfg, scheme: str, vector_steps: int) -> tuple[list[tuple[bool, np.ndarray, np.ndarray]], OnlineRounds]:
    """Builds the scheme's learner and steps its env with random actions: per step, whether the
    gate was open once the step was taken (a round runs inside a rollout's last step, and that
    step's reward is already the new one's), the reward the learner saw and the task's own."""
    run = rewards.build(scheme, RunTrainer(RunSpec(cfg, cfg.ppo, scheme, 0)))
    venv = run.learners[0].model.get_env()
    (rounds,) = [w for w in stack_of(venv) if isinstance(w, OnlineRounds)]
    venv.reset()
    rng = np.random.default_rng(1)
    seen = []
    for _ in range(vector_steps):
        actions = np.array([venv.action_space.sample() for _ in range(venv.num_envs)])
        actions = rng.integers(0, 4, size=venv.num_envs) if actions.ndim == 1 else actions
        _, reward, _, infos = venv.step(actions)
        seen.append((rounds.opened, reward, np.array([i["sparse_reward"] for i in infos])))
    return seen, rounds


@pytest.mark.parametrize(
    ("scheme", "head"), [("embedding_online", "z"), ("potential_online", "z"), ("potential_online", "graph")]
)
def test_no_shaped_reward_is_paid_before_the_gate_opens_and_shaped_ones_after(tiny_cfg, scheme, head):
    online_cfg = online_config(tiny_cfg, head)
    seen, rounds = step_rewards(online_cfg, scheme, vector_steps=ROUNDS * online_cfg.ppo.n_steps)
    before = [(r, s) for opened, r, s in seen if not opened]
    after = [(r, s) for opened, r, s in seen if opened]
    assert before and all(np.array_equal(r, s) for r, s in before)
    assert rounds.opened and after and any(not np.allclose(r, s) for r, s in after)


@pytest.mark.parametrize("scheme", ONLINE_SCHEMES)
def test_an_encoder_that_cannot_learn_keeps_the_reward_sparse_for_the_whole_run(tiny_cfg, scheme, monkeypatch):
    """The same budget as above, on which the gate opens, with the kept states shuffled."""
    online_cfg = online_config(tiny_cfg, "z")
    monkeypatch.setattr(AgentWalks, "data", shuffled(AgentWalks.data))
    seen, rounds = step_rewards(online_cfg, scheme, vector_steps=ROUNDS * online_cfg.ppo.n_steps)
    assert rounds.cpc.rounds == ROUNDS and rounds.last.accuracy is not None  # it measured, every round
    assert not rounds.opened and all(np.array_equal(r, s) for _, r, s in seen)


def test_a_head_that_ranks_steps_worse_than_z_keeps_the_gate_shut(tiny_cfg, monkeypatch):
    """The corridor's run above, its head left as initialised (the fit does nothing): the encoder
    passes its mark, the head fails its own check at every fit, and no shaped reward is paid."""
    monkeypatch.setattr(online, "fit_geodesic", lambda *args, **kwargs: None)
    seen, rounds = step_rewards(online_config(tiny_cfg, "graph"), "potential_online", ROUNDS * tiny_cfg.ppo.n_steps)
    assert rounds.cpc.passes > 0 and rounds.last.head in ("failed", "kept")
    assert not rounds.opened and all(np.array_equal(r, s) for _, r, s in seen)


def test_the_agents_walks_keep_the_latest_episodes_each_with_its_real_last_state():
    walks = AgentWalks(n_envs=2, episodes=2)
    walks.reset(np.array([[0.0], [10.0]]))
    ends = [np.array([False, True]), np.array([True, False]), np.array([False, True]), np.array([False, False])]
    for t, done in enumerate(ends, start=1):
        infos = [{"terminal_observation": np.array([-1.0 * t])}, {"terminal_observation": np.array([-10.0 * t])}]
        walks.step(np.array([[float(t)], [10.0 + t]]), done, infos)
    obs, episode = walks.data()
    assert walks.finished == 3  # the first of them, env 1's [10, -10], no longer kept
    assert obs[:, 0].tolist() == [0.0, 1.0, -2.0, 11.0, 12.0, -30.0] and episode.tolist() == [1, 1, 1, 2, 2, 2]


def test_an_online_run_is_the_same_bytes_for_the_same_seed(tiny_cfg):
    """``potential_online`` with the corridor's head: the rounds, the head's fits and the shaping."""
    scheme, online_cfg = "potential_online", online_config(tiny_cfg, "graph")
    ppo = online_cfg.ppo.model_copy(update={"timesteps": 2048, "eval_every": 1024})
    spec = RunSpec(online_cfg.model_copy(update={"ppo": ppo}), ppo, scheme, 0, progress=False)
    first, second = train_run(spec), train_run(spec)
    assert first.policies == second.policies and first.curve == second.curve
    gate = [row["online_gate"] for row in first.diagnostics]
    assert gate == [row["online_gate"] for row in second.diagnostics] and len(gate) == 2048 // ppo.rollout
    assert gate[0] == 0.0 and gate[-1] == 1.0  # both sides of the gate are in the bytes compared


@pytest.mark.parametrize("scheme", ONLINE_SCHEMES)
def test_an_online_scheme_without_an_online_block_is_refused_naming_the_key(tiny_cfg, scheme):
    ppo = tiny_cfg.ppo.model_copy(update={"schemes": ["sparse", scheme]})
    with pytest.raises(ConfigError, match=rf"^envs\.tiny\.online: {scheme} needs an online block"):
        rewards.check_schemes("tiny", tiny_cfg.model_copy(update={"ppo": ppo}))



def test_the_walk_graph_of_state_numbers_is_the_graph_of_the_states():
    """The online head's graph is built on state numbers instead of the states' rows: the same
    nodes, the same distances."""
    rng = np.random.default_rng(0)
    cells = rng.integers(0, 2, size=(12, 4, 4, 3)).astype(np.float32)  # 12 distinct states, map-like
    walk = rng.integers(0, 12, size=300)
    obs, z = cells[walk], rng.normal(size=(12, 5))[walk]
    gap = np.r_[0, np.ones(299, int)]
    by_rows, by_ids = state_graph(obs, z, gap, 2), state_graph(online.state_ids(obs), z, gap, 2)
    order_rows, order_ids = np.lexsort(by_rows.z.T), np.lexsort(by_ids.z.T)
    np.testing.assert_array_equal(by_rows.z[order_rows], by_ids.z[order_ids])
    np.testing.assert_allclose(
        by_rows.distances[np.ix_(order_rows, order_rows)], by_ids.distances[np.ix_(order_ids, order_ids)]
    )
    assert len(np.unique(online.state_ids(obs))) == len(np.unique(walk))
