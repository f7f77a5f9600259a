"""BagBlockWriter: whole blocks of rows give byte for byte the file BagWriter writes per message.

The two-path oracle: the same topics and messages written row by row through
``BagWriter.write`` (``flush_interval_s=None``: chunks by size only) and as blocks through
``BagBlockWriter.write_rows`` must give identical files (header, first-chunk schemas and
channels, chunk boundaries, compression, message indexes, statistics, summary, CRCs), for any
chunk size, any split into blocks, any presence pattern and every compression.
"""

from __future__ import annotations

import io
import itertools
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import NonSeekingReader, make_reader

from drillstring_common.errors import BagError, ParameterError, UnknownNameError
from drillstring_common.ros import codec
from drillstring_common.ros.qos import DEFAULT, LATCHED, SENSOR_DATA
from drillstring_sim.bag.block_writer import BagBlockWriter
from drillstring_sim.bag.writer import BagWriter

F64 = "std_msgs/msg/Float64"
JS = "sensor_msgs/msg/JointState"
#: (topic, type, qos): two topics share a type, so one schema serves two channels.
TOPICS = (("/rig/joint_states", JS, SENSOR_DATA), ("/rig/speed", F64, DEFAULT),
          ("/rig/wob", F64, LATCHED))
LAYOUT = codec.JointStateLayout(["table", "pipe", "bit"])


def _rows(n: int, seed: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.integers(0, 3, n)) * 10_000_000  # repeated times too
    v = rng.normal(size=(n, 3))
    return t, {
        "/rig/joint_states": LAYOUT.encode(t, v, 2 * v, -v),
        "/rig/speed": codec.encode_float64_array(v[:, 0]),
        "/rig/wob": codec.encode_float64_array(rng.choice([1e4, 2e4], n)),
    }


def _per_message(t, payloads, present, **kw) -> bytes:
    buf = io.BytesIO()
    with BagWriter(buf, flush_interval_s=None, **kw) as bag:
        for topic, type_name, qos in TOPICS:
            bag.add_topic(topic, type_name, qos)
        for k in range(len(t)):
            for topic, rows in payloads.items():
                if present.get(topic, np.ones(len(t), bool))[k]:
                    bag.write(topic, rows[k].tobytes(), int(t[k]))
    return buf.getvalue()


def _blocks(t, payloads, present, cuts, threads=1, **kw) -> bytes:
    buf = io.BytesIO()
    with BagBlockWriter(buf, threads=threads, **kw) as bag:
        for topic, type_name, qos in TOPICS:
            bag.add_topic(topic, type_name, qos)
        edges = [0, *sorted(cuts), len(t)]
        for a, b in itertools.pairwise(edges):
            bag.write_rows(t[a:b], {k: v[a:b] for k, v in payloads.items()},
                           present={k: v[a:b] for k, v in present.items()})
    return buf.getvalue()


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(0, 120),
    seed=st.integers(0, 2**16),
    chunk_size=st.sampled_from([1, 100, 700, 4096, 1 << 20]),
    compression=st.sampled_from(["zstd", "lz4", "none"]),
    threads=st.sampled_from([0, 1, 2]),
    data=st.data(),
)
def test_blocks_write_the_per_message_file(n, seed, chunk_size, compression, threads, data):
    t, payloads = _rows(n, seed)
    rng = np.random.default_rng(seed + 1)
    present = {"/rig/wob": rng.random(n) < data.draw(st.sampled_from([0.0, 0.1, 1.0]))}
    if data.draw(st.booleans()):
        present["/rig/speed"] = rng.random(n) < 0.5
    cuts = data.draw(st.lists(st.integers(0, n), max_size=4))
    kw = {"chunk_size": chunk_size, "compression": compression}
    assert _blocks(t, payloads, present, cuts, threads, **kw) == \
        _per_message(t, payloads, present, **kw)


def test_many_chunks_many_blocks_and_valid_crcs():
    t, payloads = _rows(3000, 7)
    wob = payloads["/rig/wob"][:, 4:].copy().view("<f8").ravel()
    present = {"/rig/wob": np.r_[True, wob[1:] != wob[:-1]]}  # on change, as a latched topic
    ours = _blocks(t, payloads, present, cuts=[1, 500, 501, 2999], chunk_size=20_000)
    assert ours == _per_message(t, payloads, present, chunk_size=20_000)
    summary = make_reader(io.BytesIO(ours), validate_crcs=True).get_summary()
    assert len(summary.chunk_indexes) > 10
    n = sum(1 for _ in NonSeekingReader(io.BytesIO(ours), validate_crcs=True).iter_messages())
    assert n == summary.statistics.message_count == 2 * 3000 + int(present["/rig/wob"].sum())


def test_chunk_closes_only_past_chunk_size_not_at_it():
    # mcap closes a chunk after the message that takes it *past* chunk_size: probe the sizes
    # where a chunk ends exactly at chunk_size, one byte short and one byte over.
    t, payloads = _rows(8, 3)
    probe = make_reader(io.BytesIO(_blocks(t[:1], {k: v[:1] for k, v in payloads.items()}, {},
                                           []))).get_summary().chunk_indexes[0]
    record = [31 + v.shape[1] for v in payloads.values()]
    first = probe.uncompressed_size - sum(record)  # schema and channel records
    ends = first + np.cumsum(record * 8)
    for size in {int(e) + d for e in ends[:7] for d in (-1, 0, 1)}:
        kw = {"chunk_size": size, "compression": "none"}
        assert _blocks(t, payloads, {}, [3], threads=0, **kw) == \
            _per_message(t, payloads, {}, **kw), size


@pytest.mark.parametrize("chunk_size", [1, 300, 1 << 20])
def test_a_topic_registered_between_blocks_goes_where_bagwriter_puts_it(chunk_size):
    t, payloads = _rows(6, 5)
    js, speed = payloads["/rig/joint_states"], payloads["/rig/speed"]
    ref, ours = io.BytesIO(), io.BytesIO()
    with BagWriter(ref, flush_interval_s=None, chunk_size=chunk_size) as bag:
        bag.add_topic("/rig/joint_states", JS, SENSOR_DATA)
        for k in range(3):
            bag.write("/rig/joint_states", js[k].tobytes(), int(t[k]))
        bag.add_topic("/rig/speed", F64, DEFAULT)  # schema and channel mid-chunk
        for k in range(3, 6):
            bag.write("/rig/joint_states", js[k].tobytes(), int(t[k]))
            bag.write("/rig/speed", speed[k].tobytes(), int(t[k]))
    with BagBlockWriter(ours, chunk_size=chunk_size) as bag:
        bag.add_topic("/rig/joint_states", JS, SENSOR_DATA)
        bag.write_rows(t[:3], {"/rig/joint_states": js[:3]})
        bag.add_topic("/rig/speed", F64, DEFAULT)
        bag.write_rows(t[3:], {"/rig/joint_states": js[3:], "/rig/speed": speed[3:]})
    assert ours.getvalue() == ref.getvalue()


def test_no_messages_is_the_empty_bag_bagwriter_writes():
    t, payloads = _rows(0, 0)
    assert _blocks(t, payloads, {}, []) == _per_message(t, payloads, {})


def _bag(**kw) -> tuple[BagBlockWriter, io.BytesIO]:
    buf = io.BytesIO()
    bag = BagBlockWriter(buf, **kw)
    bag.add_topic("/a", F64, DEFAULT)
    return bag, buf


def _f64(n: int) -> np.ndarray:
    return codec.encode_float64_array(np.arange(n, dtype=float))


@pytest.mark.parametrize(("kwargs", "error", "needle"), [
    ({"payloads": {"/b": _f64(2)}}, UnknownNameError, "not registered"),
    ({"payloads": {"/a": _f64(3)}}, ParameterError, "must be \\(2, L\\) uint8"),
    ({"payloads": {"/a": _f64(2).astype(np.int16)}}, ParameterError, "uint8"),
    ({"payloads": {"/a": _f64(2)[:, :3]}}, ParameterError, "L >= 4"),
    ({"payloads": {"/a": np.zeros((2, 12), np.uint8) + 1}}, ParameterError, "classic CDR"),
    ({"log_time_ns": np.array([-1, 0])}, ParameterError, "log_time_ns -1"),
    ({"log_time_ns": np.array([0.0, 1.0])}, ParameterError, "integer array"),
    ({"publish_time_ns": np.array([0])}, ParameterError, "1 times for 2 rows"),
    ({"present": {"/a": np.array([1, 0])}}, ParameterError, "bool"),
    ({"present": {"/b": np.ones(2, bool)}}, ParameterError, "without payloads"),
    ({"sequence": 2**32}, ParameterError, "sequence"),
])
def test_bad_rows_are_rejected_and_nothing_is_written(kwargs, error, needle):
    bag, _ = _bag()
    args = {"log_time_ns": np.array([0, 1]), "payloads": {"/a": _f64(2)}}
    with pytest.raises(error, match=needle):
        bag.write_rows(**{**args, **kwargs})
    assert bag.message_count == 0
    assert bag.write_rows(**args) == 2  # still usable


def test_absent_rows_are_not_checked_or_written():
    bag, buf = _bag()
    data = _f64(3)
    data[1, :2] = 0xFF  # garbage where there is no message
    assert bag.write_rows(np.array([0, 1, 2]), {"/a": data},
                          present={"/a": np.array([True, False, True])}) == 2
    bag.close()
    got = [(m.log_time, m.data) for _, _, m in make_reader(io.BytesIO(buf.getvalue()))
           .iter_messages()]
    assert got == [(0, data[0].tobytes()), (2, data[2].tobytes())]


def test_publish_time_and_sequence_are_written():
    bag, buf = _bag()
    bag.write_rows(np.array([5, 6]), {"/a": _f64(2)}, publish_time_ns=np.array([3, 4]),
                   sequence=9)
    bag.close()
    got = [(m.log_time, m.publish_time, m.sequence)
           for _, _, m in make_reader(io.BytesIO(buf.getvalue())).iter_messages()]
    assert got == [(5, 3, 9), (6, 4, 9)]


def test_closed_writer_refuses_rows():
    bag, _ = _bag()
    bag.close()
    bag.close()  # idempotent
    with pytest.raises(BagError, match="closed"):
        bag.write_rows(np.array([0]), {"/a": _f64(1)})
    assert bag.closed and "closed" in repr(bag)


@pytest.mark.parametrize("kwargs", [{"compression": "gzip"}, {"chunk_size": 0},
                                    {"threads": -1}])
def test_bad_options(tmp_path, kwargs):
    with pytest.raises(ParameterError):
        BagBlockWriter(tmp_path / "x.mcap", **kwargs)
    assert os.listdir(tmp_path) == []


def test_path_is_atomic(tmp_path):
    path = tmp_path / "run.mcap"
    with pytest.raises(RuntimeError, match="boom"), BagBlockWriter(path) as bag:
        bag.add_topic("/a", F64, DEFAULT)
        bag.write_rows(np.arange(3), {"/a": _f64(3)})
        raise RuntimeError("boom")
    assert os.listdir(tmp_path) == []
    with BagBlockWriter(path) as bag:
        bag.add_topic("/a", F64, DEFAULT)
        bag.write_rows(np.arange(3), {"/a": _f64(3)})
    assert os.listdir(tmp_path) == ["run.mcap"] and bag.path == path


def test_non_atomic_exception_still_finishes_file(tmp_path):
    path = tmp_path / "live.mcap"
    with pytest.raises(RuntimeError), BagBlockWriter(path, atomic=False) as bag:
        bag.add_topic("/a", F64, DEFAULT)
        bag.write_rows(np.array([7]), {"/a": _f64(1)})
        raise RuntimeError
    with open(path, "rb") as f:
        assert [m.log_time for _, _, m in make_reader(f, validate_crcs=True).iter_messages()] \
            == [7]


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs Linux /dev/full")
def test_disk_full_is_a_clear_error():
    with (
        pytest.raises(BagError, match="No space left on device") as info,
        BagBlockWriter("/dev/full", atomic=False, chunk_size=64) as bag,
    ):
        bag.add_topic("/a", F64, DEFAULT)
        bag.write_rows(np.arange(100_000), {"/a": _f64(100_000)})
    assert "/dev/full" in str(info.value) and bag.closed


def test_topic_registration_rules_are_bagwriters():
    bag, _ = _bag()
    assert bag.add_topic("/a", F64, DEFAULT) == 1  # idempotent
    with pytest.raises(BagError, match="already registered"):
        bag.add_topic("/a", F64, LATCHED)
    with pytest.raises(ParameterError, match="must be absolute"):
        bag.add_topic("a", F64, DEFAULT)
    with pytest.raises(UnknownNameError):
        bag.add_topic("/c", "std_msgs/msg/Nope", DEFAULT)
