"""Trajectory files: a raw MCAP log and a Parquet table, written side by side while collecting.

Parquet (what the later stages read): one row per step with

| column | type | meaning |
|---|---|---|
| ``episode``, ``t`` | int32 | trajectory index and step within it |
| ``obs`` | fixed_size_list<float32>[D] | the state s_t, flattened (shape in the metadata) |
| ``action`` | int64, or fixed_size_list<float32>[A] | a_t |
| ``reward`` | float32 | r_{t+1}, the environment's sparse reward |
| ``terminated``, ``truncated`` | bool | the episode ended after this step |
| ground truth, e.g. ``row``, ``col`` | int32 / float32 | what evaluation needs and the agent never sees |

MCAP (for Foxglove and ``mcap`` tools): the same steps, one JSON-schema channel per stream
(``/observation``, ``/action``, ``/reward``, ``/ground_truth``), zstd chunks, log time = step index
at 10 ms per step (no wall clock, so equal inputs give equal bytes). A frame observation (uint8
``(H, W, 3)``, e.g. the textured Pendulum's) goes to ``/observation`` as a ``foxglove.RawImage``
(``rgb8``, the pixels base64 in JSON as Foxglove reads it), which Foxglove's Image panel shows. Raw
pixels, not PNG: a walk keeps its background, so the chunks' zstd finds each frame in the previous
ones (sizes and times against PNG: docs/design.md, ``bench/frames_collect.py``).

Frames (uint8 ``(H, W, 3)`` observations, e.g. the textured Pendulum's) are stored in ``obs`` as
``fixed_size_binary[H·W·3]``, the pixels in row-major RGB order: one value per row, where a uint8
list would cost Parquet a repetition level per pixel.

Both files carry a ``pcrl`` metadata record (env name, observation shape, row count); the readers
check it, the page/chunk checksums and the step sequence, so a truncated or corrupted file raises
:class:`DataError` with the file's name instead of yielding a silently short data set.
"""

from __future__ import annotations

import base64
import json
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import orjson
import pyarrow as pa
import pyarrow.parquet as pq
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from pcrl.atomic import atomic_paths
from pcrl.errors import DataError, first_line

META_KEY = "pcrl"
ROWS_KEY = "pcrl.rows"  # known only once writing ends, so kept apart from the schema's metadata
STEP_NS = 10_000_000
ROWS_PER_GROUP = 4096
CHANNELS = ("/observation", "/action", "/reward", "/ground_truth")


@dataclass(frozen=True)
class StepSchema:
    """What one step holds: observation shape, action layout and ground-truth fields."""

    obs_shape: tuple[int, ...]
    action_dim: int | None
    """None for a discrete action (int64), else the length of a float32 vector."""
    truth: dict[str, str] = field(default_factory=dict)
    """Ground-truth field name -> ``int32`` or ``float32``."""
    obs_dtype: str = "float32"
    """``float32`` (states) or ``uint8`` (RGB frames ``(H, W, 3)``)."""

    @property
    def frames(self) -> bool:
        """Observations are RGB frames: logged to MCAP as compressed images."""
        return self.obs_dtype == "uint8"

    @property
    def obs_dim(self) -> int:
        return int(np.prod(self.obs_shape))

    def arrow(self, meta: dict[str, Any]) -> pa.Schema:
        action = pa.int64() if self.action_dim is None else pa.list_(pa.float32(), self.action_dim)
        fields = [
            pa.field("episode", pa.int32()),
            pa.field("t", pa.int32()),
            pa.field("obs", pa.binary(self.obs_dim) if self.frames else pa.list_(pa.float32(), self.obs_dim)),
            pa.field("action", action),
            pa.field("reward", pa.float32()),
            pa.field("terminated", pa.bool_()),
            pa.field("truncated", pa.bool_()),
            *(pa.field(k, pa.type_for_alias(v)) for k, v in self.truth.items()),
        ]
        return pa.schema(fields, metadata={META_KEY: json.dumps(meta, sort_keys=True)})


@dataclass
class Trajectories:
    """A whole data set in memory, column by column (row ``i`` is one step)."""

    episode: np.ndarray
    t: np.ndarray
    obs: np.ndarray
    """``(N, *obs_shape)`` float32 (states) or uint8 (frames)."""
    action: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    truth: dict[str, np.ndarray]
    meta: dict[str, Any]

    def __len__(self) -> int:
        return len(self.episode)


class TrajectoryWriter:
    """Streams steps to Parquet and MCAP at once, holding at most one row group in memory.

    Use :func:`write_trajectories`, which makes both files appear atomically.
    """

    def __init__(self, parquet: Path, mcap: Path, schema: StepSchema, meta: dict[str, Any]) -> None:
        self.schema = schema
        self.meta = dict(
            meta, obs_shape=list(schema.obs_shape), action_dim=schema.action_dim, truth=schema.truth
        )
        if schema.frames:  # states keep the metadata (and bytes) they always had
            self.meta["obs_dtype"] = schema.obs_dtype
        self._arrow = schema.arrow(self.meta)
        self._parquet = pq.ParquetWriter(
            parquet,
            self._arrow,
            compression="zstd",
            write_page_checksum=True,
            # dictionary-encoding every float of every state costs more than it saves
            use_dictionary=[f.name for f in self._arrow if f.name != "obs"],
        )
        self._mcap_file = open(mcap, "wb")  # noqa: SIM115 - closed in close()
        self._mcap = Writer(self._mcap_file, compression=CompressionType.ZSTD)
        self._mcap.start(profile="", library="pcrl")
        self._channels = {
            topic: self._mcap.register_channel(
                topic, "json", self._mcap.register_schema(name, "jsonschema", s)
            )
            for topic, (name, s) in _json_schemas(schema).items()
        }
        self._rows: list[dict[str, Any]] = []
        self._obs: list[np.ndarray] = []
        self.n_rows = 0
        self.n_rewarded = 0

    def add(
        self,
        episode: int,
        t: int,
        obs: np.ndarray,
        action: Any,
        reward: float,
        terminated: bool,
        truncated: bool,
        truth: dict[str, Any],
    ) -> None:
        obs = np.asarray(obs, self.schema.obs_dtype).ravel()
        row = {
            "episode": int(episode),
            "t": int(t),
            "action": int(action)
            if self.schema.action_dim is None
            else np.asarray(action, np.float32).ravel().tolist(),
            "reward": float(np.float32(reward)),
            "terminated": bool(terminated),
            "truncated": bool(truncated),
            **{k: _cast(v, self.schema.truth[k]) for k, v in truth.items()},
        }
        log_time = self.n_rows * STEP_NS
        key = {"episode": row["episode"], "t": row["t"]}
        payloads = {
            "/observation": {**key, **_raw_image(obs, self.schema.obs_shape, log_time)}
            if self.schema.frames
            else {**key, "obs": obs},
            "/action": {**key, "action": row["action"]},
            "/reward": {**key, **{k: row[k] for k in ("reward", "terminated", "truncated")}},
            "/ground_truth": {**key, **{k: row[k] for k in self.schema.truth}},
        }
        for topic, payload in payloads.items():
            self._mcap.add_message(
                self._channels[topic],
                log_time=log_time,
                publish_time=log_time,
                data=orjson.dumps(payload, option=orjson.OPT_SERIALIZE_NUMPY),
                sequence=self.n_rows,
            )
        # Buffer observations as arrays: Python lists of floats take many times the memory.
        self._obs.append(obs.copy())
        self._rows.append(row)
        self.n_rows += 1
        self.n_rewarded += row["reward"] > 0
        if len(self._rows) >= ROWS_PER_GROUP:
            self._flush()

    def _flush(self) -> None:
        if self._rows:
            columns = {name: [r[name] for r in self._rows] for name in self._rows[0]}
            flat = np.concatenate(self._obs)
            if self.schema.frames:
                kind, buffer = pa.binary(self.schema.obs_dim), pa.py_buffer(flat.tobytes())
                obs = pa.FixedSizeBinaryArray.from_buffers(kind, len(self._obs), [None, buffer])
            else:
                obs = pa.FixedSizeListArray.from_arrays(pa.array(flat), self.schema.obs_dim)
            arrays = [obs if f.name == "obs" else pa.array(columns[f.name], f.type) for f in self._arrow]
            self._parquet.write_table(pa.Table.from_arrays(arrays, schema=self._arrow))
            self._rows, self._obs = [], []

    def close(self) -> None:
        self._flush()
        meta = dict(self.meta, rows=self.n_rows)
        self._parquet.add_key_value_metadata({ROWS_KEY: str(self.n_rows)})
        self._parquet.close()
        self._mcap.add_metadata(META_KEY, {"json": json.dumps(meta, sort_keys=True)})
        self._mcap.finish()
        self._mcap_file.close()


@contextmanager
def write_trajectories(
    parquet: str | Path, mcap: str | Path, schema: StepSchema, meta: dict[str, Any]
) -> Iterator[TrajectoryWriter]:
    """Opens a :class:`TrajectoryWriter`; both files appear under their names only on success."""
    with atomic_paths(parquet, mcap) as (tmp_parquet, tmp_mcap):
        writer = TrajectoryWriter(tmp_parquet, tmp_mcap, schema, meta)
        try:
            yield writer
        finally:
            writer.close()


def read_parquet(path: str | Path) -> Trajectories:
    """Reads and checks a trajectory Parquet file.

    Raises:
        DataError: missing, truncated or corrupt file, or a step sequence that does not add up.
    """
    path = Path(path)
    try:
        pf = pq.ParquetFile(path, page_checksum_verification=True)
        meta = json.loads(pf.schema_arrow.metadata[META_KEY.encode()])
        meta["rows"] = int(pf.metadata.metadata[ROWS_KEY.encode()])
        table = pf.read()
    except FileNotFoundError:
        raise DataError(f"{path}: file not found (run the collect stage)") from None
    except Exception as err:  # pyarrow raises many types for damaged bytes
        raise DataError(f"{path}: corrupt or truncated Parquet file ({first_line(err)})") from None
    return _checked(path, table, meta)


def read_mcap(path: str | Path) -> Trajectories:
    """Reads the MCAP log back into the same columns as :func:`read_parquet`.

    Raises:
        DataError: missing, truncated or corrupt file (chunk CRCs are verified).
    """
    path = Path(path)
    streams: dict[str, list[dict[str, Any]]] = {c: [] for c in CHANNELS}
    meta: dict[str, Any] | None = None
    try:
        with open(path, "rb") as f:
            reader = make_reader(f, validate_crcs=True)
            for _, channel, message in reader.iter_messages(log_time_order=False):
                streams[channel.topic].append(orjson.loads(message.data))
            for record in reader.iter_metadata():
                if record.name == META_KEY:
                    meta = json.loads(record.metadata["json"])
    except FileNotFoundError:
        raise DataError(f"{path}: file not found (run the collect stage)") from None
    except Exception as err:
        raise DataError(f"{path}: corrupt or truncated MCAP file ({first_line(err)})") from None
    if meta is None:
        raise DataError(f"{path}: corrupt or truncated MCAP file (no '{META_KEY}' metadata)")
    lengths = {c: len(v) for c, v in streams.items()}
    if len(set(lengths.values())) != 1:
        raise DataError(f"{path}: corrupt MCAP file (channel message counts differ: {lengths})")
    obs, act, rew, truth = (streams[c] for c in CHANNELS)
    try:
        states = [_decoded_image(m) if "encoding" in m else m["obs"] for m in obs]
    except Exception as err:
        raise DataError(f"{path}: corrupt MCAP file (an image does not decode: {first_line(err)})") from None
    try:  # messages of any shape: each a JSON object with its stream's fields
        truth_keys = [k for k in (truth[0] if truth else {}) if k not in ("episode", "t")]
        columns = {
            "episode": [m["episode"] for m in obs],
            "t": [m["t"] for m in obs],
            "obs": states,
            "action": [m["action"] for m in act],
            **{k: [m[k] for m in rew] for k in ("reward", "terminated", "truncated")},
            **{k: [m[k] for m in truth] for k in truth_keys},
        }
        steps = list(zip(columns["episode"], columns["t"]))
        in_step = all([(m["episode"], m["t"]) for m in stream] == steps for stream in (act, rew, truth))
    except (KeyError, TypeError, IndexError) as err:
        raise DataError(f"{path}: corrupt MCAP file (a message without its fields: {first_line(err)})") from None
    if not in_step:
        raise DataError(f"{path}: corrupt MCAP file (streams out of step)")
    try:
        schema = _schema_from_meta(meta)
        table = pa.Table.from_pydict(columns, schema=schema)
    except Exception as err:
        raise DataError(f"{path}: corrupt MCAP file ({first_line(err)})") from None
    return _checked(path, table, meta)


def _schema_from_meta(meta: dict[str, Any]) -> pa.Schema:
    """The columns a ``pcrl`` metadata record describes.

    Raises:
        ValueError: not such a record (or KeyError, TypeError, AttributeError for one of another shape).
    """
    shape, action_dim, truth = meta["obs_shape"], meta["action_dim"], meta["truth"]
    dtype = meta.get("obs_dtype", "float32")
    if not (isinstance(shape, list) and shape and all(map(_is_positive, shape))) or dtype not in ("float32", "uint8"):
        raise ValueError(f"obs_shape {str(shape)[:40]} of {str(dtype)[:20]}: not a shape of float32 or uint8")
    if not (action_dim is None or _is_positive(action_dim)) or not set(truth.values()) <= {"int32", "float32"}:
        raise ValueError(f"action_dim {str(action_dim)[:20]} or truth types {str(truth)[:60]} of no step")
    return StepSchema(tuple(shape), action_dim, truth, dtype).arrow({k: v for k, v in meta.items() if k != "rows"})


def _is_positive(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value > 0


def _checked(path: Path, table: pa.Table, meta: dict[str, Any]) -> Trajectories:
    try:
        wanted = {f.name: f.type for f in _schema_from_meta(meta)}
    except Exception as err:  # a record of any shape
        raise DataError(f"{path}: corrupt file (its '{META_KEY}' metadata: {first_line(err)})") from None
    found = {f.name: f.type for f in table.schema}
    if found != wanted or len(table.schema) != len(wanted):  # a name twice, too
        name = next((n for n in [*wanted, *found] if found.get(n) != wanted.get(n)), table.column_names[0])
        raise DataError(f"{path}: not a trajectory table (column {name!r}: {found.get(name)}, not {wanted.get(name)})")
    if nulls := [c for c in table.column_names if table[c].null_count]:
        raise DataError(f"{path}: corrupt file (empty cells in column {nulls[0]!r})")
    expected = meta.get("rows")
    if expected != table.num_rows:
        raise DataError(f"{path}: truncated file ({table.num_rows} steps, metadata says {expected})")
    episode = table["episode"].to_numpy()
    t = table["t"].to_numpy()
    if len(episode):
        starts = np.r_[True, episode[1:] != episode[:-1]]
        ok = (
            (episode[starts] == np.arange(starts.sum())).all()
            and (t[starts] == 0).all()
            and (t[~starts] == t[np.flatnonzero(~starts) - 1] + 1).all()
        )
        if not ok:
            raise DataError(f"{path}: corrupt file (episode/step numbering is broken)")
    obs_shape = tuple(meta["obs_shape"])
    obs_col = table["obs"].combine_chunks()
    if pa.types.is_fixed_size_binary(obs_col.type):  # frames
        size = obs_col.type.byte_width
        pixels = np.frombuffer(obs_col.buffers()[1], np.uint8)[obs_col.offset * size :]
        obs = pixels[: len(table) * size].reshape(len(table), *obs_shape)
    else:
        obs = obs_col.values.to_numpy(zero_copy_only=False).reshape(len(table), *obs_shape)
    action_col = table["action"].combine_chunks()
    if pa.types.is_fixed_size_list(action_col.type):
        action = action_col.values.to_numpy(zero_copy_only=False).reshape(len(table), -1)
    else:
        action = action_col.to_numpy(zero_copy_only=False)
    core = {"episode", "t", "obs", "action", "reward", "terminated", "truncated"}
    return Trajectories(
        episode=episode,
        t=t,
        obs=obs,
        action=action,
        reward=table["reward"].to_numpy(),
        terminated=table["terminated"].to_numpy(zero_copy_only=False),
        truncated=table["truncated"].to_numpy(zero_copy_only=False),
        truth={c: table[c].to_numpy() for c in table.column_names if c not in core},
        meta=meta,
    )


def _raw_image(obs: np.ndarray, shape: tuple[int, ...], log_time: int) -> dict[str, Any]:
    """A frame ``(H, W, 3)`` as a ``foxglove.RawImage`` message."""
    height, width, _ = shape
    return {
        "timestamp": {"sec": log_time // 1_000_000_000, "nsec": log_time % 1_000_000_000},
        "frame_id": "camera",
        "width": width,
        "height": height,
        "encoding": "rgb8",
        "step": 3 * width,
        "data": base64.b64encode(obs.tobytes()).decode(),
    }


def _decoded_image(message: dict[str, Any]) -> bytes:
    pixels = base64.b64decode(message["data"], validate=True)
    if message["encoding"] != "rgb8" or len(pixels) != message["height"] * message["step"]:
        raise ValueError(f"{message['encoding']} image of {len(pixels)} bytes: not {message['height']} rows of rgb8")
    return pixels


IMAGE_SCHEMA = {
    "timestamp": {
        "type": "object",
        "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}},
    },
    "frame_id": {"type": "string"},
    "width": {"type": "integer"},
    "height": {"type": "integer"},
    "encoding": {"type": "string"},
    "step": {"type": "integer"},
    "data": {"type": "string", "contentEncoding": "base64"},
}
"""Foxglove's ``foxglove.RawImage`` in JSON Schema (bytes as base64, as Foxglove's JSON does)."""


def _json_schemas(schema: StepSchema) -> dict[str, tuple[str, bytes]]:
    num = {"type": "number"}
    key = {"episode": {"type": "integer"}, "t": {"type": "integer"}}
    action = {"type": "integer"} if schema.action_dim is None else {"type": "array", "items": num}
    truth = {k: ({"type": "integer"} if v.startswith("int") else num) for k, v in schema.truth.items()}
    props = {
        "/observation": {**key, **IMAGE_SCHEMA} if schema.frames else {**key, "obs": {"type": "array", "items": num}},
        "/action": {**key, "action": action},
        "/reward": {
            **key,
            "reward": num,
            "terminated": {"type": "boolean"},
            "truncated": {"type": "boolean"},
        },
        "/ground_truth": {**key, **truth},
    }
    names = {topic: topic.strip("/") for topic in props}
    if schema.frames:
        names["/observation"] = "foxglove.RawImage"
    return {
        topic: (names[topic], json.dumps({"type": "object", "properties": p, "required": list(p)}).encode())
        for topic, p in props.items()
    }


def _cast(value: Any, kind: str) -> int | float:
    return int(value) if kind.startswith("int") else float(np.float32(value))


def sample_rows(n_rows: int, n: int, seed: int) -> np.ndarray:
    """``min(n, n_rows)`` distinct row indices, drawn with ``seed``, in increasing order."""
    rng = np.random.default_rng(seed)
    return np.sort(rng.choice(n_rows, size=min(n, n_rows), replace=False))
