"""Files written by BagWriter, read back by three independent readers and by our own."""

from __future__ import annotations

import io

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from drillstring_common.errors import BagError
from drillstring_common.ros.qos import DEFAULT, LATCHED, SENSOR_DATA
from drillstring_sim.bag.reader import open_bag, read_bag
from drillstring_sim.bag.writer import BagWriter

JS_TOPIC, WOB_TOPIC = "/drillstring/joint_states", "/drillstring/wob"


def test_mcap_reader_with_crcs(sample_bag):
    path, sample = sample_bag
    with open(path, "rb") as f:
        got = [(c.topic, m.data, m.log_time) for _, c, m in
               make_reader(f, validate_crcs=True).iter_messages(log_time_order=False)]
    assert got == sample.messages


def test_mcap_ros2_decodes_written_values(sample_bag):
    from mcap_ros2.reader import read_ros2_messages

    path, sample = sample_bag
    js = [m.ros_msg for m in read_ros2_messages(str(path), topics=[JS_TOPIC])]
    wob = [m.ros_msg.data for m in read_ros2_messages(str(path), topics=[WOB_TOPIC])]
    assert len(js) == sample.n_js
    assert wob == [w for _, w in sample.wob]
    i = 7
    assert list(js[i].name) == ["rotary_table", "drill_pipe", "drill_collar", "bit"]
    assert js[i].header.stamp.sec == 0 and js[i].header.stamp.nanosec == i * 10_000_000
    assert list(js[i].position) == [0.01 * i * k for k in range(4)]
    assert list(js[i].effort) == [1000.0 + i, 0.0, 0.0, -500.0 - i]


def test_rosbags_reads_bare_mcap(sample_bag):
    path, sample = sample_bag
    with AnyReader([path]) as reader:
        topics = reader.topics
        assert topics[JS_TOPIC].msgtype == "sensor_msgs/msg/JointState"
        assert topics[JS_TOPIC].msgcount == sample.n_js
        assert topics[WOB_TOPIC].msgcount == len(sample.wob)
        [conn] = [c for c in reader.connections if c.topic == WOB_TOPIC]
        [qos] = conn.ext.offered_qos_profiles
        assert (qos.reliability.name, qos.durability.name, qos.depth) == (
            "RELIABLE", "TRANSIENT_LOCAL", 1,
        )
        values = [
            reader.deserialize(raw, c.msgtype).data
            for c, _, raw in reader.messages(connections=[conn])
        ]
    assert values == [w for _, w in sample.wob]


def test_own_reader_and_info(sample_bag):
    path, sample = sample_bag
    got = [(m.topic, m.data, m.log_time_ns) for m in read_bag(path)]
    assert sorted(got, key=lambda x: x[2]) == sorted(sample.messages, key=lambda x: x[2])
    info = open_bag(path)
    assert not info.recovered
    assert info.counts == {"/clock": sample.n_js, JS_TOPIC: sample.n_js, WOB_TOPIC: 2}
    assert info.types[WOB_TOPIC] == "std_msgs/msg/Float64"
    assert info.qos[WOB_TOPIC][0].to_profile() == LATCHED
    assert info.qos[JS_TOPIC][0].to_profile() == SENSOR_DATA
    assert info.start_ns == 0 and info.end_ns == (sample.n_js - 1) * 10_000_000
    assert info.duration_ns == info.end_ns
    assert info.topic(JS_TOPIC).type_hash.startswith("RIHS01_")
    with pytest.raises(KeyError, match="topics: /clock"):
        info.topic("/nope")


def test_topic_filter(sample_bag):
    path, sample = sample_bag
    assert {m.topic for m in read_bag(path, WOB_TOPIC)} == {WOB_TOPIC}
    assert len(list(read_bag(path, [JS_TOPIC, "/absent"]))) == sample.n_js


def test_reads_rosbags_written_bag(tmp_path, cdr):
    # The other direction: an MCAP written by rosbags' rosbag2 writer (metadata v9).
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )
    from rosbags.rosbag2 import StoragePlugin, Writer

    inf = QosTime(9223372036, 854775807)
    qos = Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL,
              inf, inf, QosLiveliness.AUTOMATIC, inf, False)
    with Writer(tmp_path / "bag", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection(WOB_TOPIC, "std_msgs/msg/Float64", typestore=cdr.store,
                                offered_qos_profiles=[qos])
        w.write(conn, 5, cdr.float64(3.0))
    [mcap_file] = (tmp_path / "bag").glob("*.mcap")
    info = open_bag(mcap_file)
    assert info.counts == {WOB_TOPIC: 1}
    assert info.qos[WOB_TOPIC][0].to_profile() == LATCHED
    assert [m.data for m in read_bag(mcap_file)] == [cdr.float64(3.0)]


def test_not_mcap_and_missing(tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"definitely not an mcap file")
    with pytest.raises(BagError, match="not an MCAP file"):
        open_bag(junk)
    with pytest.raises(BagError, match="not an MCAP file"):
        read_bag(junk)  # eager: fails at the call, not at next()
    with pytest.raises(BagError, match="No such file"):
        read_bag(tmp_path / "missing.mcap")
    with pytest.raises(BagError, match="not an MCAP file"):
        open_bag(tmp_path)  # a directory is the bag of its one .mcap file: junk here
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="no .mcap file"):
        open_bag(tmp_path / "empty")


def test_a_ros2_bag_record_directory_is_read_through_its_metadata(tmp_path, sample_bag):
    import shutil

    src, _ = sample_bag
    d = tmp_path / "rec"
    d.mkdir()
    shutil.copy(src, d / "rec_0.mcap")
    (d / "other.mcap").write_bytes(b"")  # not listed: ignored
    (d / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n"
        "  relative_file_paths:\n    - rec_0.mcap\n")
    assert open_bag(d).counts == open_bag(src).counts
    assert [m.data for m in read_bag(d)] == [m.data for m in read_bag(src)]
    (d / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: sqlite3\n"
        "  relative_file_paths:\n    - rec_0.db3\n")
    with pytest.raises(BagError, match="sqlite3"):
        open_bag(d)


def test_wrong_profile(tmp_path):
    from mcap.writer import Writer

    path = tmp_path / "foxglove.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="test")
        w.finish()
    with pytest.raises(BagError, match="profile ''"):
        open_bag(path)


def test_damaged_chunk_in_complete_file(tmp_path, make_sample):
    path = tmp_path / "run.mcap"
    make_sample(path, compression="none")
    with open(path, "rb") as f:
        ci = make_reader(f).get_summary().chunk_indexes[0]
    raw = bytearray(path.read_bytes())
    raw[ci.chunk_start_offset + ci.chunk_length - 20] ^= 0xFF  # inside the chunk's records
    path.write_bytes(bytes(raw))
    with pytest.raises(BagError, match="damaged"):
        list(read_bag(path))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(
        st.tuples(
            st.sampled_from(["/a", "/b/c", "/drillstring/wob"]),
            st.floats(allow_nan=False),
            st.integers(0, 2**63),
        ),
        max_size=40,
    ),
    st.sampled_from(["zstd", "lz4", "none"]),
    st.integers(64, 4096),
)
def test_round_trip_property(cdr, messages, compression, chunk_size):
    buf = io.BytesIO()
    with BagWriter(buf, compression=compression, chunk_size=chunk_size,
                   flush_interval_s=None) as bag:
        for topic in ("/a", "/b/c", "/drillstring/wob"):
            bag.add_topic(topic, "std_msgs/msg/Float64", DEFAULT)
        for topic, x, t in messages:
            bag.write(topic, cdr.float64(x), t)
    reader = make_reader(io.BytesIO(buf.getvalue()), validate_crcs=True)
    got = [(c.topic, m.data, m.log_time) for _, c, m in reader.iter_messages(
        log_time_order=False)]
    assert got == [(topic, cdr.float64(x), t) for topic, x, t in messages]
    decoded = [np.frombuffer(d[4:], "<f8")[0] for _, d, _ in got]
    assert decoded == [x for _, x, _ in messages]
