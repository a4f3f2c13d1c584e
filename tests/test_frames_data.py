"""Frame trajectories (the textured Pendulum's): Parquet fixed-size binary, MCAP raw images."""

import base64
import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from mcap.reader import make_reader

from pcrl.data import trajectories as data
from pcrl.data.exploration import random_exploration
from pcrl.data.trajectories import StepSchema, read_mcap, read_parquet, write_trajectories
from pcrl.envs.pendulum import Pendulum
from pcrl.envs.textures import TRUTH, TexturedPendulum
from pcrl.errors import DataError

SIZE = 24


def collect_frames(folder, trajectories=3, steps=12, seed=0):
    env = TexturedPendulum(Pendulum(max_steps=steps, goal_terminates=False), ["bricks", "sand", "cloth"], SIZE)
    schema = StepSchema((SIZE, SIZE, 3), 1, TRUTH, obs_dtype="uint8")
    parquet, mcap = folder / "f.parquet", folder / "f.mcap"
    frames = []

    class Recording:  # the frames as the env produced them, to compare with what was written
        def __init__(self, writer):
            self.writer = writer

        def add(self, episode, t, obs, *rest):
            frames.append(obs.copy())
            self.writer.add(episode, t, obs, *rest)

        def __getattr__(self, name):
            return getattr(self.writer, name)

    with write_trajectories(parquet, mcap, schema, {"env": "frames"}) as writer:
        random_exploration(env, Recording(writer), trajectories, steps, seed, lambda i: {k: i[k] for k in TRUTH}, False)
    return parquet, mcap, np.stack(frames)


def test_frames_read_back_exactly_from_parquet_and_mcap(tmp_path):
    parquet, mcap, frames = collect_frames(tmp_path)
    a, b = read_parquet(parquet), read_mcap(mcap)
    assert a.obs.dtype == np.uint8 and a.obs.shape == (36, SIZE, SIZE, 3)
    assert np.array_equal(a.obs, frames) and np.array_equal(b.obs, frames)
    for column in ("episode", "t", "action", "reward"):
        assert np.array_equal(getattr(a, column), getattr(b, column))
    assert set(a.truth) == set(TRUTH) and a.truth["texture"].dtype == np.int32
    assert np.array_equal(a.truth["texture"], b.truth["texture"])


def test_parquet_stores_a_frame_as_one_fixed_size_binary_value(tmp_path):
    parquet, _, frames = collect_frames(tmp_path)
    column = pq.read_table(parquet)["obs"]
    assert column.type == pa.binary(SIZE * SIZE * 3)
    assert column[5].as_py() == frames[5].tobytes()  # row-major RGB


def test_mcap_observations_are_foxglove_raw_rgb8_images(tmp_path):
    _, mcap, frames = collect_frames(tmp_path)
    with open(mcap, "rb") as f:
        reader = make_reader(f)
        schemas = {c.topic: reader.get_summary().schemas[c.schema_id] for c in reader.get_summary().channels.values()}
        images = [json.loads(m.data) for _, c, m in reader.iter_messages(topics=["/observation"])]
    assert schemas["/observation"].name == "foxglove.RawImage"
    fields = {"timestamp", "frame_id", "width", "height", "encoding", "step", "data"}
    assert set(json.loads(schemas["/observation"].data)["properties"]) >= fields
    assert schemas["/action"].name == "action"  # the other streams keep their plain schemas
    layout = tuple(images[7][k] for k in ("encoding", "width", "height", "step"))
    assert layout == ("rgb8", SIZE, SIZE, 3 * SIZE)
    decoded = np.frombuffer(base64.b64decode(images[7]["data"]), np.uint8).reshape(SIZE, SIZE, 3)
    assert np.array_equal(decoded, frames[7])


def test_state_trajectories_keep_their_float_layout_and_metadata(tmp_path):
    schema = StepSchema((3,), 1, {"theta": "float32"})
    parquet, mcap = tmp_path / "s.parquet", tmp_path / "s.mcap"
    with write_trajectories(parquet, mcap, schema, {"env": "states"}) as writer:
        writer.add(0, 0, np.ones(3), np.zeros(1), 0.0, False, True, {"theta": 0.5})
    table = pq.read_table(parquet)
    assert table["obs"].type == pa.list_(pa.float32(), 3)
    assert "obs_dtype" not in json.loads(table.schema.metadata[b"pcrl"])  # the bytes they always had


def test_an_image_that_does_not_decode_is_named(tmp_path, monkeypatch):
    good = data._raw_image
    short = base64.b64encode(b"a frame too short").decode()
    monkeypatch.setattr(data, "_raw_image", lambda *a: {**good(*a), "data": short})
    _, mcap, _ = collect_frames(tmp_path)
    with pytest.raises(DataError, match=f"{mcap}: corrupt MCAP file .an image does not decode"):
        read_mcap(mcap)
