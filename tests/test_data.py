import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from conftest import collect_to

from pcrl.data.trajectories import StepSchema, read_mcap, read_parquet, write_trajectories
from pcrl.errors import DataError

COLUMNS = ["episode", "t", "obs", "action", "reward", "terminated", "truncated"]


def test_mcap_and_parquet_hold_the_same_steps(tiny_data):
    parquet, mcap = read_parquet(tiny_data[0]), read_mcap(tiny_data[1])
    for name in COLUMNS:
        assert np.array_equal(getattr(parquet, name), getattr(mcap, name)), name
        assert getattr(parquet, name).dtype == getattr(mcap, name).dtype, name
    assert parquet.truth.keys() == mcap.truth.keys() == {"row", "col"}
    for name in parquet.truth:
        assert np.array_equal(parquet.truth[name], mcap.truth[name])
    assert parquet.meta == mcap.meta


def test_parquet_layout(tiny_cfg, tiny_data):
    data = read_parquet(tiny_data[0])
    assert len(data) == tiny_cfg.collect.trajectories * tiny_cfg.collect.steps  # exploration never ends early
    assert data.obs.shape == (len(data), 5, 7, 3) and data.obs.dtype == np.float32
    agent = data.obs[..., 2].reshape(len(data), -1).argmax(axis=1)
    assert np.array_equal(agent, data.truth["row"] * 7 + data.truth["col"])  # ground truth = agent layer
    assert data.truncated.sum() == tiny_cfg.collect.trajectories
    schema = pq.read_schema(tiny_data[0])
    obs_type = schema.field("obs").type
    assert pa.types.is_fixed_size_list(obs_type) and obs_type.list_size == 105
    assert obs_type.value_type == pa.float32()


def test_continuous_actions_round_trip(tmp_path):
    schema = StepSchema(obs_shape=(3,), action_dim=2, truth={"angle": "float32"})
    with write_trajectories(tmp_path / "a.parquet", tmp_path / "a.mcap", schema, {"env": "x"}) as w:
        for t in range(5):
            w.add(0, t, np.full(3, t / 7), np.array([t, -t]) / 3, 0.5, False, t == 4, {"angle": t / 9})
    a, b = read_parquet(tmp_path / "a.parquet"), read_mcap(tmp_path / "a.mcap")
    assert a.action.shape == (5, 2) and np.array_equal(a.action, b.action)
    assert np.array_equal(a.truth["angle"], b.truth["angle"]) and np.array_equal(a.obs, b.obs)


def test_collection_is_byte_identical_for_a_seed(tiny_cfg, tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "c").mkdir()
    first, second = collect_to(tiny_cfg, tmp_path / "a"), collect_to(tiny_cfg, tmp_path / "b")
    assert first[0].read_bytes() == second[0].read_bytes()
    assert first[1].read_bytes() == second[1].read_bytes()
    other = collect_to(tiny_cfg.model_copy(update={"seed": 4}), tmp_path / "c")
    assert other[0].read_bytes() != first[0].read_bytes()


def test_failed_write_leaves_no_files(tmp_path):
    schema = StepSchema(obs_shape=(2,), action_dim=None)
    with (
        pytest.raises(RuntimeError),
        write_trajectories(tmp_path / "a.parquet", tmp_path / "a.mcap", schema, {}) as w,
    ):
        w.add(0, 0, np.zeros(2), 1, 0.0, False, False, {})
        raise RuntimeError("killed")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("reader", [read_parquet, read_mcap])
@pytest.mark.parametrize("fraction", [0.0, 0.1, 0.5, 0.9, 0.999])
def test_truncated_files_raise_one_line_naming_the_file(tiny_data, reader, fraction):
    path = tiny_data[0] if reader is read_parquet else tiny_data[1]
    blob = path.read_bytes()
    path.write_bytes(blob[: int(len(blob) * fraction)])
    with pytest.raises(DataError) as err:
        reader(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("reader", [read_parquet, read_mcap])
def test_flipped_bytes_are_detected(tiny_data, reader):
    path = tiny_data[0] if reader is read_parquet else tiny_data[1]
    blob = bytearray(path.read_bytes())
    rng = np.random.default_rng(0)
    for offset in rng.choice(len(blob), size=25, replace=False):
        damaged = bytearray(blob)
        damaged[offset] ^= 0xFF
        path.write_bytes(bytes(damaged))
        try:
            data = reader(path)
        except DataError as err:
            assert str(path) in str(err) and "\n" not in str(err)
            continue
        # a flip the checksums do not cover (e.g. unused padding) must leave the data intact
        path.write_bytes(bytes(blob))
        clean = reader(path)
        for name in COLUMNS:
            assert np.array_equal(getattr(data, name), getattr(clean, name)), (offset, name)


@pytest.mark.parametrize("reader", [read_parquet, read_mcap])
def test_missing_file_names_the_stage_to_run(tmp_path, reader):
    with pytest.raises(DataError, match="file not found.*collect"):
        reader(tmp_path / "nope")
