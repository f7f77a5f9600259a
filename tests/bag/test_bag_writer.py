"""BagWriter: file layout, rosbag2 metadata, atomic writes, flushing, argument checks."""

from __future__ import annotations

import io
import os
import stat

import pytest
from mcap.reader import NonSeekingReader, make_reader

from drillstring_common.errors import BagError, ParameterError, UnknownNameError
from drillstring_common.ros import typesupport
from drillstring_common.ros.qos import DEFAULT, LATCHED, SENSOR_DATA
from drillstring_sim.bag.qos_yaml import profiles_from_yaml
from drillstring_sim.bag.writer import BagWriter

F64 = "std_msgs/msg/Float64"
JS = "sensor_msgs/msg/JointState"
# Published hashes (shared/design/ros2_interop.md).
HASHES = {
    F64: "RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a",
    JS: "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
}


def _summary(data: bytes):
    return make_reader(io.BytesIO(data), validate_crcs=True).get_summary()


def test_bytesio_round_trip(make_sample):
    buf = io.BytesIO()
    sample = make_sample(buf)
    data = buf.getvalue()
    reader = make_reader(io.BytesIO(data), validate_crcs=True)
    header = reader.get_header()
    assert header.profile == "ros2"
    assert header.library.startswith("drillstring-rig/")
    got = [(c.topic, m.data, m.log_time, m.publish_time) for _, c, m in reader.iter_messages()]
    want = [(t, d, lt, lt) for t, d, lt in sample.messages]
    assert sorted(got, key=lambda x: x[2]) == sorted(want, key=lambda x: x[2])
    # The streaming reader also checks the data-section CRC in DataEnd.
    streamed = list(NonSeekingReader(io.BytesIO(data), validate_crcs=True).iter_messages())
    assert len(streamed) == len(sample.messages)


def test_schemas_channels_and_metadata(make_sample):
    buf = io.BytesIO()
    make_sample(buf)
    summary = _summary(buf.getvalue())
    schemas = {s.name: s for s in summary.schemas.values()}
    assert set(schemas) == {JS, F64, "rosgraph_msgs/msg/Clock"}
    for name, schema in schemas.items():
        assert schema.encoding == "ros2msg"
        assert schema.data.decode() == typesupport.msgdef(name)
    by_topic = {c.topic: c for c in summary.channels.values()}
    expected = {
        "/drillstring/joint_states": (JS, SENSOR_DATA),
        "/drillstring/wob": (F64, LATCHED),
    }
    for topic, (type_name, profile) in expected.items():
        ch = by_topic[topic]
        assert ch.message_encoding == "cdr"
        assert set(ch.metadata) == {"offered_qos_profiles", "topic_type_hash"}
        assert profiles_from_yaml(ch.metadata["offered_qos_profiles"]) == [profile]
        assert ch.metadata["topic_type_hash"] == HASHES[type_name]
        assert summary.schemas[ch.schema_id].name == type_name


def test_one_schema_per_type_and_idempotent_topics(cdr):
    buf = io.BytesIO()
    with BagWriter(buf) as bag:
        a = bag.add_topic("/a", F64, DEFAULT)
        b = bag.add_topic("/b", F64, [DEFAULT, LATCHED])
        assert bag.add_topic("/a", F64, DEFAULT) == a
        assert a != b
        with pytest.raises(BagError, match="already registered"):
            bag.add_topic("/a", JS, DEFAULT)
        with pytest.raises(BagError, match="already registered"):
            bag.add_topic("/a", F64, LATCHED)
        bag.write("/b", cdr.float64(1.0), 1)
    summary = _summary(buf.getvalue())
    assert len(summary.schemas) == 1
    ch_b = summary.channels[b]
    assert profiles_from_yaml(ch_b.metadata["offered_qos_profiles"]) == [DEFAULT, LATCHED]


def test_indexes_and_statistics(make_sample):
    buf = io.BytesIO()
    sample = make_sample(buf, chunk_size=2048)
    summary = _summary(buf.getvalue())
    stats = summary.statistics
    assert stats.message_count == len(sample.messages)
    assert stats.channel_count == 3 and stats.schema_count == 3
    assert stats.chunk_count == len(summary.chunk_indexes) > 1
    assert all(ci.message_index_offsets for ci in summary.chunk_indexes)
    assert stats.message_start_time == 0
    assert stats.message_end_time == (sample.n_js - 1) * 10_000_000


@pytest.mark.parametrize(("compression", "stored"), [("zstd", "zstd"), ("lz4", "lz4"),
                                                     ("none", "")])
def test_compression(make_sample, compression, stored):
    buf = io.BytesIO()
    make_sample(buf, n=5, compression=compression)
    assert {ci.compression for ci in _summary(buf.getvalue()).chunk_indexes} == {stored}


def test_path_is_atomic_and_leaves_no_temp(tmp_path, make_sample):
    path = tmp_path / "run.mcap"
    make_sample(path)
    assert os.listdir(tmp_path) == ["run.mcap"]
    mode = stat.S_IMODE(path.stat().st_mode)
    umask = os.umask(0)
    os.umask(umask)
    assert mode == 0o666 & ~umask  # not mkstemp's 0600


def test_exception_inside_with_leaves_no_file(tmp_path, cdr):
    path = tmp_path / "run.mcap"
    with pytest.raises(RuntimeError, match="boom"), BagWriter(path) as bag:
        bag.add_topic("/a", F64, DEFAULT)
        bag.write("/a", cdr.float64(1.0), 1)
        bag.flush()
        raise RuntimeError("boom")
    assert os.listdir(tmp_path) == []


def test_exception_keeps_existing_target_untouched(tmp_path, cdr):
    path = tmp_path / "run.mcap"
    path.write_bytes(b"previous recording")
    with pytest.raises(KeyboardInterrupt), BagWriter(path) as bag:
        bag.add_topic("/a", F64, DEFAULT)
        raise KeyboardInterrupt
    assert path.read_bytes() == b"previous recording"
    assert os.listdir(tmp_path) == ["run.mcap"]


def test_non_atomic_exception_still_finishes_file(tmp_path, cdr):
    path = tmp_path / "live.mcap"
    with pytest.raises(RuntimeError), BagWriter(path, atomic=False) as bag:
        bag.add_topic("/a", F64, DEFAULT)
        bag.write("/a", cdr.float64(2.5), 7)
        assert path.exists()  # visible while recording
        raise RuntimeError
    with open(path, "rb") as f:
        msgs = list(make_reader(f, validate_crcs=True).iter_messages())
    assert [m.log_time for _, _, m in msgs] == [7]


def test_missing_directory_names_path_and_reason(tmp_path):
    path = tmp_path / "no" / "such" / "run.mcap"
    with pytest.raises(BagError, match="No such file or directory") as info:
        BagWriter(path)
    assert str(path) in str(info.value)
    assert isinstance(info.value, OSError)


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores directory permissions")
def test_unwritable_directory(tmp_path):
    tmp_path.chmod(0o500)
    try:
        with pytest.raises(BagError, match="Permission denied"):
            BagWriter(tmp_path / "run.mcap")
    finally:
        tmp_path.chmod(0o700)


def test_target_is_directory(tmp_path):
    with pytest.raises(BagError, match="is a directory"):
        BagWriter(tmp_path)


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs Linux /dev/full")
def test_disk_full_is_a_clear_error(cdr):
    with (
        pytest.raises(BagError, match="No space left on device") as info,
        BagWriter("/dev/full", atomic=False, flush_interval_s=0) as bag,
    ):
        bag.add_topic("/a", F64, DEFAULT)
        bag.write("/a", cdr.float64(1.0), 1)
    assert "/dev/full" in str(info.value)


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_flush_interval_paces_chunks(cdr):
    clock = FakeClock()
    buf = io.BytesIO()
    with BagWriter(buf, flush_interval_s=1.0, clock=clock) as bag:
        bag.add_topic("/a", F64, DEFAULT)
        for i in range(3):
            bag.write("/a", cdr.float64(i), i)  # same wall second: one open chunk
        size_before = len(buf.getvalue())
        clock.now += 1.0
        bag.write("/a", cdr.float64(3), 3)  # interval elapsed: chunk of 4 goes out
        assert len(buf.getvalue()) > size_before
        bag.write("/a", cdr.float64(4), 4)
        assert not bag.maybe_flush()
        clock.now += 1.5
        assert bag.maybe_flush()  # a recorder's timer flushes a quiet topic
        assert not bag.maybe_flush()  # nothing pending
    chunks = _summary(buf.getvalue()).chunk_indexes
    assert [(c.message_start_time, c.message_end_time) for c in chunks] == [(0, 3), (4, 4)]


def test_flush_interval_none_and_zero(cdr):
    for interval, n_chunks in ((None, 1), (0, 5)):
        buf = io.BytesIO()
        with BagWriter(buf, flush_interval_s=interval) as bag:
            bag.add_topic("/a", F64, DEFAULT)
            for i in range(5):
                bag.write("/a", cdr.float64(i), i)
        assert _summary(buf.getvalue()).statistics.chunk_count == n_chunks


# rcl's rules (rclpy's validate_full_topic_name accepts /a__b, so the bag writer does too)
@pytest.mark.parametrize("topic", ["a", "/a/", "/1a", "/a b", "", "//a"])
def test_bad_topic_names(topic):
    with BagWriter(io.BytesIO()) as bag, pytest.raises(ParameterError, match="topic"):
        bag.add_topic(topic, F64, DEFAULT)


@pytest.mark.parametrize(
    ("data", "needle"),
    [
        (b"", "CDR header"),
        (b"\x00\x01\x00", "CDR header"),
        (b"\x00\x07\x00\x00" + bytes(8), "classic CDR .XCDR1. header"),  # XCDR2: Jazzy drops it
        ("text", "must be bytes"),
    ],
)
def test_bad_payloads(data, needle):
    with BagWriter(io.BytesIO()) as bag:
        bag.add_topic("/a", F64, DEFAULT)
        with pytest.raises(ParameterError, match=needle):
            bag.write("/a", data, 0)


@pytest.mark.parametrize(
    ("log", "pub"), [(-1, None), (1.5, None), (True, None), (2**64, None), (0, -5), (0, 0.0)]
)
def test_bad_times(cdr, log, pub):
    with BagWriter(io.BytesIO()) as bag:
        bag.add_topic("/a", F64, DEFAULT)
        with pytest.raises(ParameterError, match="time_ns"):
            bag.write("/a", cdr.float64(0), log, pub)


def test_unknown_topic_type_and_closed(cdr):
    bag = BagWriter(io.BytesIO())
    with pytest.raises(UnknownNameError, match="not registered"):
        bag.write("/nope", cdr.float64(0), 0)
    with pytest.raises(UnknownNameError):
        bag.add_topic("/a", "std_msgs/msg/NoSuchType", DEFAULT)
    bag.close()
    bag.close()  # idempotent
    with pytest.raises(BagError, match="closed"):
        bag.write("/a", cdr.float64(0), 0)


@pytest.mark.parametrize(
    "kwargs",
    [{"compression": "gzip"}, {"chunk_size": 0}, {"flush_interval_s": -1.0},
     {"flush_interval_s": float("nan")}],
)
def test_bad_constructor_arguments(kwargs, tmp_path):
    with pytest.raises(ParameterError):
        BagWriter(tmp_path / "x.mcap", **kwargs)
    assert os.listdir(tmp_path) == []


def test_publish_time_and_sequence(cdr):
    buf = io.BytesIO()
    with BagWriter(buf) as bag:
        bag.add_topic("/a", F64, DEFAULT)
        bag.write("/a", memoryview(cdr.float64(1.0)), 20, 15, sequence=3)
    [(_, _, m)] = list(make_reader(io.BytesIO(buf.getvalue())).iter_messages())
    assert (m.log_time, m.publish_time, m.sequence) == (20, 15, 3)


def test_package_exports_resolve():
    import drillstring_sim.bag as bag_pkg

    for name in bag_pkg.__all__:
        assert getattr(bag_pkg, name) is not None
    with pytest.raises(AttributeError):
        _ = bag_pkg.no_such_name
