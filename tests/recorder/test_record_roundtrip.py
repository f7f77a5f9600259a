"""Recorder round trip: a rig-like publisher (project transport, child process) -> the recorder
(child process, launched as the launcher does) -> three independent readers.

The file is read by ``mcap``'s readers with CRC validation, by ``mcap_ros2``'s decoder and by
``rosbags`` (bare ``.mcap``); all must agree with what was published: counts, values, log
times (sim time: sample k and the command for it at t_k, latched values sent before the
first /clock at 0), publish times (header stamps), channel QoS and type hashes.
"""

from __future__ import annotations

import signal
from collections import defaultdict

import pytest
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap_ros2.reader import read_ros2_messages
from rec_helpers import ProcGroup, recorder_args, start_publisher
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from drillstring_common.ros.topics import ALL_TOPICS
from drillstring_sim.bag.qos_yaml import OfferedQos, parse_offered_qos

pytestmark = [pytest.mark.dds, pytest.mark.timeout(90)]

NS = "/drillstring"
N = 500
DT = 1_000_000  # ns per step
# Hashes a Jazzy install publishes (design doc), not computed by the project
FLOAT64_HASH = "RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a"
JOINT_STATE_HASH = "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"


def expected_counts() -> dict[str, int]:
    per_step = ("/clock", "joint_states", "table_velocity", "bit_velocity", "table_torque")
    counts = {f"{NS}/{n}" if not n.startswith("/") else n: N for n in per_step}
    counts["/diagnostics"] = len(range(0, N, 100))
    counts[f"{NS}/wob"] = 1
    counts[f"{NS}/controller/enable"] = 1
    return counts


def padded_equal(received: bytes, own: bytes) -> bool:
    """A writer may pad the CDR payload to a multiple of 4 with zero bytes."""
    return received[: len(own)] == own and set(received[len(own):]) <= {0}


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("rec") / "run.mcap"
    group = ProcGroup()
    try:
        pub = start_publisher(group, N, 0.002, DT)
        rec = group(recorder_args(out))
        rec.expect("ready", timeout=30)
        pub.send("go")
        pub.expect("sent", timeout=40)
        rc = rec.stop(signal.SIGINT)
        pub.send("quit")
        yield out, rc, rec
    finally:
        group.close()


def test_recorder_exits_cleanly_and_reports(recording):
    _, rc, rec = recording
    assert rc == 0, rec.stderr
    assert rec.stdout == ["ready"]
    total = sum(expected_counts().values())
    assert f"received {total}, written {total}, clock sim" in rec.stderr


def test_mcap_reader_with_crc_validation(recording):
    out, _, _ = recording
    with open(out, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        header = reader.get_header()
        summary = reader.get_summary()
        assert header.profile == "ros2"
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == sum(expected_counts().values())
        per_topic = defaultdict(int)
        for _, channel, _ in reader.iter_messages():
            per_topic[channel.topic] += 1
    assert dict(per_topic) == expected_counts()
    with open(out, "rb") as f:  # data section and summary CRCs, record by record
        records = list(StreamReader(f, validate_crcs=True).records)
    assert type(records[-1]).__name__ == "Footer"


def test_mcap_ros2_decoder_sees_the_published_values(recording):
    out, _, _ = recording
    got = defaultdict(list)
    for m in read_ros2_messages(str(out)):
        got[m.channel.topic].append(m)
    assert {t: len(v) for t, v in got.items()} == expected_counts()
    for k, m in enumerate(got[f"{NS}/joint_states"]):
        js = m.ros_msg
        assert list(js.position) == [0.001 * k, 0.5, -0.25, 1.0 + k]
        assert list(js.effort) == [1000.0 + k, 0.0, 0.0, -2.5 * k]
        assert (js.header.stamp.sec, js.header.stamp.nanosec) == divmod(k * DT, 10**9)
        assert m.log_time_ns == k * DT and m.publish_time_ns == k * DT
    for topic, scale in (("table_velocity", 0.5), ("bit_velocity", 0.25), ("table_torque", -1.0)):
        msgs = got[f"{NS}/{topic}"]
        assert [m.ros_msg.data for m in msgs] == [scale * k for k in range(N)]
        # sim time: the message sent after /clock = t_k (the command for sample k) logs t_k
        assert [m.log_time_ns for m in msgs] == [k * DT for k in range(N)]
        assert all(m.publish_time_ns == m.log_time_ns for m in msgs)
    clocks = got["/clock"]
    assert [m.log_time_ns for m in clocks] == [k * DT for k in range(N)]
    (wob,) = got[f"{NS}/wob"]
    (enable,) = got[f"{NS}/controller/enable"]
    assert wob.ros_msg.data == 5.0e4 and enable.ros_msg.data is True
    # latched before any /clock: sim time 0 (use_sim_time semantics)
    assert wob.log_time_ns == 0 and enable.log_time_ns == 0
    diags = got["/diagnostics"]
    assert [d.ros_msg.status[0].message for d in diags] == [f"step {k}" for k in range(0, N, 100)]
    assert [d.publish_time_ns for d in diags] == [k * DT for k in range(0, N, 100)]


def test_rosbags_reads_the_bare_mcap(recording):
    out, _, _ = recording
    got = defaultdict(list)
    with AnyReader([out]) as reader:
        topics = {c.topic: c for c in reader.connections}
        for conn, t, raw in reader.messages():
            got[conn.topic].append((t, reader.deserialize(raw, conn.msgtype)))
    assert {t: len(v) for t, v in got.items()} == expected_counts()
    assert topics[f"{NS}/wob"].msgtype == "std_msgs/msg/Float64"
    js = got[f"{NS}/joint_states"]
    assert [float(m.position[0]) for _, m in js] == [0.001 * k for k in range(N)]
    assert [float(m.data) for _, m in got[f"{NS}/table_torque"]] == [-1.0 * k for k in range(N)]
    assert [t for t, _ in got[f"{NS}/table_torque"]] == [k * DT for k in range(N)]


def test_channel_metadata_carries_the_offered_qos_and_hashes(recording):
    out, _, _ = recording
    specs = {s.resolve(NS): s for s in ALL_TOPICS}
    with open(out, "rb") as f:
        summary = make_reader(f).get_summary()
    seen = set()
    for ch in summary.channels.values():
        spec = specs[ch.topic]
        seen.add(ch.topic)
        assert ch.message_encoding == "cdr"
        assert parse_offered_qos(ch.metadata["offered_qos_profiles"]) == [
            OfferedQos.from_profile(spec.qos)
        ]
        schema = summary.schemas[ch.schema_id]
        assert schema.name == spec.type_name and schema.encoding == "ros2msg"
        if spec.type_name == "std_msgs/msg/Float64":
            assert ch.metadata["topic_type_hash"] == FLOAT64_HASH
        if spec.type_name == "sensor_msgs/msg/JointState":
            assert ch.metadata["topic_type_hash"] == JOINT_STATE_HASH
            assert "MSG: std_msgs/Header" in schema.data.decode()
    assert set(expected_counts()) <= seen


def test_payloads_are_the_cdr_bytes_an_independent_encoder_produces(recording):
    out, _, _ = recording
    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    with open(out, "rb") as f:
        data = defaultdict(list)
        for _, channel, message in make_reader(f).iter_messages():
            data[channel.topic].append(message.data)
    for k in (0, 1, N // 2, N - 1):
        own = store.serialize_cdr(T["std_msgs/msg/Float64"](data=-1.0 * k), "std_msgs/msg/Float64")
        assert padded_equal(data[f"{NS}/table_torque"][k], bytes(own))
        stamp = T["builtin_interfaces/msg/Time"](sec=0, nanosec=k * DT)
        own = store.serialize_cdr(T["rosgraph_msgs/msg/Clock"](clock=stamp),
                                  "rosgraph_msgs/msg/Clock")
        assert padded_equal(data["/clock"][k], bytes(own))
    (enable,) = data[f"{NS}/controller/enable"]
    assert padded_equal(enable, b"\x00\x01\x00\x00\x01")
