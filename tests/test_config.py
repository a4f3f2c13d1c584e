import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import ROOT, shipped_params
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pcrl.envs import KINDS
from pcrl.errors import ConfigError
from pcrl.params import dump_params, load_params

PARAMS = shipped_params()


def write(tmp_path: Path, params: dict) -> Path:
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(params))
    return path


def with_change(key: str, value) -> dict:
    params = yaml.safe_load(yaml.safe_dump(PARAMS))
    *parents, last = key.split(".")
    node = params
    for p in parents:
        node = node[p]
    if value is KeyError:
        del node[last]
    else:
        node[last] = value
    return params


def test_shipped_params_are_valid():
    params = load_params(ROOT / "params.yaml")  # the workspace's, on whatever env it was switched to
    committed = subprocess.run(["git", "show", "HEAD:params.yaml"], cwd=ROOT, capture_output=True, text=True)
    assert committed.returncode != 0 or yaml.safe_load(committed.stdout)["env"] == "umaze"  # the default env
    assert set(params.envs) >= {"umaze", "four_rooms", "block_maze", "pendulum", "reacher", "halfcheetah"}
    kinds = {params.envs[e].kind for e in params.envs}
    assert kinds >= {"gridworld", "pendulum", "reacher", "halfcheetah", "antmaze"} and kinds <= set(KINDS)


TEMPORAL = {"method": "temporal", "dimensions": 16, "fit_steps": 60000, "batch_size": 512, "learning_rate": 3e-4,
            "discount": 0.99, "expectile": 0.9, "future_goals": 0.625, "target_rate": 0.005}  # fmt: skip


NOT_WHOLE = "is not a whole number of rollouts"


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("env", "nosuch", "env: unknown environment 'nosuch'"),
        ("envs.umaze.collect.trajectories", -5, "envs.umaze.collect.trajectories: .*greater than 0"),
        ("envs.umaze.collect.steps", "many", "envs.umaze.collect.steps: .*integer"),
        ("envs.umaze.cpc.epochs", 1.5, "envs.umaze.cpc.epochs"),
        ("envs.umaze.cpc.encoder", "transformer", "envs.umaze.cpc.encoder"),
        ("envs.umaze.cpc.leraning_rate", 0.1, "envs.umaze.cpc.leraning_rate: Extra inputs"),
        ("envs.umaze.ppo.timesteps", KeyError, "envs.umaze.ppo.timesteps: Field required"),
        ("envs.umaze.ppo.batch_size", 1000, r"envs.umaze.ppo.batch_size: 1000 does not divide n_steps \* n_envs"),
        ("envs.umaze.ppo.timesteps", 150000, f"envs.umaze.ppo.timesteps: 150000 {NOT_WHOLE} .* try 149504 or 150528"),
        ("envs.antmaze.walker.timesteps", 800000, f"envs.antmaze.walker.timesteps: 800000 {NOT_WHOLE} .* 802816"),
        ("envs.umaze.ppo.eval_every", 100, f"envs.umaze.ppo.eval_every: 100 {NOT_WHOLE} .* try 1024$"),
        ("envs.umaze.task.maze", "#####\n#...#\n#####", "envs.umaze.task.maze: .*exactly one goal"),
        ("envs.umaze.task.maze", "#######\n#.#.#G#\n#######", r"envs.umaze.task.maze: .*cell \(row, col\) \(1, 1\) "),
        ("envs.antmaze.task.thin_walls", [[[1.0, 1.0], [1.0, 1.0]]], "envs.antmaze.task.thin_walls: antmaze thin wall"),
        ("envs.pendulum.textures.held_out", "sand", "envs.pendulum.textures.held_out: 'sand' is also a training"),
        ("envs.pendulum.textures.held_out", "stripes", "envs.pendulum.textures.held_out: 'stripes' is not a texture"),
        ("seeds", [], "seeds: .*at least 1"),
        ("seeds", [0, 0], "seeds: 0 listed more than once"),
        ("seeds", [3, 1, 3, 1, 2], "seeds: 1, 3 listed more than once"),
        ("seeds", list(range(1000)), "seeds: .*at most 100"),
        ("ppo_presets.ppo2.n_epochs", "four", r"ppo_presets.ppo2.n_epochs: .*integer \(got 'four'\)"),
        ("ppo_presets.spare", {"gama": 0.9}, "ppo_presets.spare.gama: not a ppo setting"),
        ("ppo_presets.spare", {"gamma": 1.5}, r"ppo_presets.spare.gamma: .*1"),
        ("envs.umaze.ppo.workers", 1000, "envs.umaze.ppo.workers: .*less than or equal to 256"),
        ("envs.umaze.ppo.potential_scale", 1.0e25, "envs.umaze.ppo.potential_scale: .*less than or equal to 1000"),
        ("envs.umaze.ppo.schemes", [], "envs.umaze.ppo.schemes: .*at least 1"),
        ("envs.pendulum.kind", "cartpole", "envs.pendulum: 'cartpole' is not one of 'antmaze', 'gridworld', "),
        ("envs.antmaze.cpc.geodesic", {"method": "tsne"}, "envs.antmaze.cpc.geodesic: 'tsne' is not one of 'graph'"),
        ("envs.antmaze.cpc.geodesic", {**TEMPORAL, "discount": 1.0}, "geodesic.discount: .*less than 1"),
        ("envs.umaze.ppo.preset", "ppo3", r"envs.umaze.ppo.preset: 'ppo3' is not one of ppo_presets \('ppo2'\)"),
        ("envs.umaze.cpc.geodesic.fit_steps", 0, "envs.umaze.cpc.geodesic.fit_steps: .*greater than 0"),
        ("envs.umaze.cpc.geodesic.discount", 0.9, "envs.umaze.cpc.geodesic.discount: Extra inputs"),
        ("envs.pendulum.task.goal_angle", -0.1, "envs.pendulum.task.goal_angle: .*greater than 0"),
        ("envs.pendulum.task.maze", "#G#", "envs.pendulum.task.maze: Extra inputs"),
        ("envs.reacher.task.goal_radius", "near", "envs.reacher.task.goal_radius"),
        ("envs.halfcheetah.cpc.window_stride", 0, "envs.halfcheetah.cpc.window_stride: .*greater than 0"),
        ("envs.halfcheetah.task.hand_alpha", -1.0, "envs.halfcheetah.task.hand_alpha"),
    ],
)
def test_bad_params_name_the_key(tmp_path, key, value, message):
    with pytest.raises(ConfigError, match=message) as err:
        load_params(write(tmp_path, with_change(key, value)))
    assert "\n" not in str(err.value) and str(err.value).startswith(str(tmp_path))


def test_unreadable_params_file(tmp_path):
    (tmp_path / "params.yaml").write_text("env: [unclosed")
    with pytest.raises(ConfigError, match="cannot read params"):
        load_params(tmp_path / "params.yaml")
    with pytest.raises(ConfigError, match="cannot read params"):
        load_params(tmp_path / "missing.yaml")


LEAVES = [
    "envs.umaze.seed",
    "envs.umaze.collect.trajectories",
    "envs.umaze.collect.steps",
    "envs.umaze.cpc.epochs",
    "envs.umaze.cpc.batch_size",
    "envs.umaze.cpc.learning_rate",
    "envs.umaze.cluster.k",
    "envs.umaze.distance.pairs",
    "envs.umaze.ppo.timesteps",
    "envs.umaze.ppo.n_envs",
    "envs.umaze.ppo.gamma",
    "envs.umaze.ppo.schemes",
    "envs.umaze.task.max_steps",
    "envs.umaze.task.maze",
    "envs.pendulum.task.hold_steps",
    "envs.reacher.task.goal_radius",
    "envs.halfcheetah.task.goal_x",
    "envs.halfcheetah.cpc.window_stride",
    "envs.reacher.ppo.log_std_init",
    "seeds",
    "env",
]
VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True),
    st.text(max_size=30),
    st.lists(st.integers(-3, 3), max_size=3),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=2),
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(key=st.sampled_from(LEAVES), value=VALUES)
def test_any_params_validate_or_fail_on_one_line_naming_the_key(tmp_path, key, value):
    try:
        load_params(write(tmp_path, with_change(key, value)))
    except ConfigError as err:
        text = str(err)
        assert "\n" not in text
        # the reported key is the changed one, or lies on its path
        reported = text.split(": ")[1]
        if {key.rpartition(".")[2], reported.rpartition(".")[2]} <= ROLLOUT_KEYS:  # keys checked together
            reported = reported.rpartition(".")[0]
        assert key.startswith(reported) or reported.startswith(key), (key, text)


ROLLOUT_KEYS = {"timesteps", "eval_every", "batch_size", "n_steps", "n_envs"}
"""The ppo keys checked against one another (budgets in whole rollouts of ``n_steps * n_envs``)."""


def test_a_smoke_run_may_lower_timesteps_alone(tmp_path):
    ppo = load_params(write(tmp_path, with_change("envs.umaze.ppo.timesteps", 5120))).envs["umaze"].ppo
    assert ppo.eval_every > ppo.timesteps and ppo.eval_steps == [5120]


def test_evaluations_fall_every_eval_every_and_at_the_end(tmp_path):
    raw = with_change("envs.umaze.ppo.timesteps", 5 * 1024)
    raw["envs"]["umaze"]["ppo"]["eval_every"] = 2 * 1024
    assert load_params(write(tmp_path, raw)).envs["umaze"].ppo.eval_steps == [2048, 4096, 5120]


def test_a_ppo_preset_replaces_the_blocks_settings_and_runs_record_them(tmp_path):
    raw = with_change("envs.umaze.ppo.preset", "ppo2")
    umaze = load_params(write(tmp_path, raw)).envs["umaze"].ppo
    preset = PARAMS["ppo_presets"]["ppo2"]
    assert umaze.preset == "ppo2" and umaze.model_dump() | preset == umaze.model_dump()  # every preset value
    assert (umaze.n_epochs, umaze.batch_size, umaze.clip_range_vf) == (4, 256, 0.2)  # PPO2's, not the block's
    assert umaze.timesteps == PARAMS["envs"]["umaze"]["ppo"]["timesteps"]  # what the preset leaves alone
    assert load_params(ROOT / "params.yaml").envs["umaze"].ppo.n_epochs == PARAMS["envs"]["umaze"]["ppo"]["n_epochs"]
    raw["ppo_presets"]["ppo2"]["n_epochs"] = 0  # a bad preset value is refused, named in the preset
    with pytest.raises(ConfigError, match=r"ppo_presets\.ppo2\.n_epochs: .*greater than 0"):
        load_params(write(tmp_path, raw))


def test_no_key_of_any_block_has_a_default():
    """A key deleted from a user's block is an error naming it, never a value the schema picks."""
    import typing

    from pydantic import BaseModel

    from pcrl.params import Params

    seen, defaults = set(), []

    def walk(model: type[BaseModel], path: str) -> None:
        if model in seen:
            return
        seen.add(model)
        for name, field in model.model_fields.items():
            if not field.is_required():
                defaults.append(f"{path}{model.__name__}.{name}")
            for inner in [field.annotation, *typing.get_args(field.annotation)]:
                for leaf in [inner, *typing.get_args(inner)]:
                    if isinstance(leaf, type) and issubclass(leaf, BaseModel):
                        walk(leaf, path)

    walk(Params, "")
    from pcrl.envs import KINDS

    for kind in KINDS.values():
        walk(kind.config, "")
    assert len(seen) > 15 and defaults == []


@pytest.mark.parametrize(
    ("message", "reported"),
    [
        ("cpc.held_out: too few windows", "envs.four_rooms.cpc.held_out: too few windows"),
        ("ppo.backend: ray needs Ray installed", "envs.four_rooms.ppo.backend: ray needs Ray installed"),
        ("textures.cpc.min_accuracy_ratio: low", "envs.four_rooms.textures.cpc.min_accuracy_ratio: low"),
        ("RAY_ADDRESS=1.2.3.4:5: no Ray cluster answers", None),
        ("models/four_rooms/clusters.json: not a cluster table", None),
        ("params.yaml: envs.umaze.cpc.epochs: must be", None),
        ("cell (row, col) (1, 2): no cluster", None),
        ("seeds: 0 listed more than once", None),
    ],
)
def test_a_stage_error_naming_a_key_of_the_env_block_gets_its_whole_path(tmp_path, message, reported):
    from pcrl.cli import qualified

    params = load_params(write(tmp_path, with_change("env", "four_rooms")))
    assert qualified(message, params) == (reported or message)
    assert qualified(message, None) == message


def test_a_dvc_round_trip_of_the_shipped_params_changes_nothing_and_one_value_one_line(tmp_path):
    """``dvc exp run -S key=value`` rewrites params.yaml through DVC's YAML writer: the shipped file is
    already in its form, so a value set by ``-S`` changes that line only."""
    from dvc.utils.hydra import apply_overrides

    copy = tmp_path / "params.yaml"
    shipped = (ROOT / "params.yaml").read_text()
    copy.write_text(shipped)
    apply_overrides(copy, ["env=umaze"])
    assert copy.read_text() == shipped
    apply_overrides(copy, ["envs.umaze.ppo.timesteps=20480"])
    changed = [(a, b) for a, b in zip(shipped.splitlines(), copy.read_text().splitlines(), strict=True) if a != b]
    assert changed == [("      timesteps: 153600", "      timesteps: 20480")]


def test_a_yaml_alias_bomb_is_refused_at_once_before_dvc_reads_it(tmp_path):
    """Nine levels of nine aliases (9⁹ values once expanded): one line naming the line, in the
    loader (and so in ``python -m pcrl.params``, which ``make repro`` runs before ``dvc repro``)."""
    text = "a0: &a0 [x, x, x, x, x, x, x, x, x]\n"
    text += "".join(f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]\n" for i in range(1, 10))
    bomb = tmp_path / "params.yaml"
    bomb.write_text(text)
    with pytest.raises(ConfigError, match=r"params\.yaml: line 2: YAML aliases \(\*a0\) are not allowed"):
        load_params(bomb)
    done = subprocess.run([sys.executable, "-m", "pcrl.params", str(bomb)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 1 and done.stderr.startswith("params: error: ") and len(done.stderr.splitlines()) == 1


def test_params_with_one_block_in_two_places_are_written_out_and_read_back(tmp_path):
    """A block copied into two envs (as the studies copy AntMaze's head into a maze) is the same
    object twice: PyYAML's dumper would write an alias, which the loader refuses."""
    params = yaml.safe_load(yaml.safe_dump(PARAMS))
    params["envs"]["umaze"]["cpc"]["geodesic"] = params["envs"]["antmaze"]["cpc"]["geodesic"]
    path = tmp_path / "params.yaml"
    path.write_text(dump_params(params))
    loaded = load_params(path)
    assert loaded.envs["umaze"].cpc.geodesic == loaded.envs["antmaze"].cpc.geodesic
    assert list(yaml.safe_load(path.read_text())) == list(params)  # the keys keep their order
