"""CDR bytes of the rig's messages against two independent encoders, and by hand.

Three encoders must agree byte for byte: ours (cyclonedds ``IdlStruct``), ``rosbags``
(``Typestore.serialize_cdr``) and Foxglove's ``mcap_ros2`` (through its public MCAP writer,
reading the message data back with ``mcap``). Agreement means the same bytes can go on the
wire and into a rosbag2 MCAP file.
"""

from __future__ import annotations

import io
import math
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap_ros2.writer import Writer as McapRos2Writer
from rosbags.typesys import Stores, get_typestore

from drillstring_common.errors import ParameterError, UnknownNameError
from drillstring_common.ros import msgs, typesupport

TS = get_typestore(Stores.ROS2_JAZZY)
RB = TS.types  # rosbags' generated classes, by ROS type name


def rosbags_bytes(type_name: str, obj: object) -> bytes:
    return bytes(TS.serialize_cdr(obj, type_name))


def mcap_ros2_bytes(type_name: str, message: dict) -> bytes:
    """Encode with mcap_ros2 into an in-memory MCAP file and read the message data back."""
    buf = io.BytesIO()
    writer = McapRos2Writer(buf)
    schema = writer.register_msgdef(type_name, typesupport.msgdef(type_name))
    writer.write_message("/t", schema, message, log_time=1, publish_time=1)
    writer.finish()
    buf.seek(0)
    (record,) = [m for _s, _c, m in make_reader(buf).iter_messages()]
    return bytes(record.data)


def rb_time(sec: int, nanosec: int):
    return RB["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def rb_header(sec: int, nanosec: int, frame_id: str):
    return RB["std_msgs/msg/Header"](stamp=rb_time(sec, nanosec), frame_id=frame_id)


def d_header(sec: int, nanosec: int, frame_id: str) -> dict:
    return {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": frame_id}


F64 = np.float64
# (type name, our message, the rosbags object, the mcap_ros2 dict) for the same value
CASES = [
    (
        "std_msgs/msg/Float64",
        msgs.Float64(data=-2.5e-3),
        RB["std_msgs/msg/Float64"](data=-2.5e-3),
        {"data": -2.5e-3},
    ),
    ("std_msgs/msg/Bool", msgs.Bool(data=True), RB["std_msgs/msg/Bool"](data=True), {"data": True}),
    (
        "std_msgs/msg/Header",
        msgs.Header(stamp=msgs.Time(sec=-3, nanosec=999_999_999), frame_id="bit"),
        rb_header(-3, 999_999_999, "bit"),
        d_header(-3, 999_999_999, "bit"),
    ),
    (
        "rosgraph_msgs/msg/Clock",
        msgs.Clock(clock=msgs.Time(sec=12, nanosec=500_000_000)),
        RB["rosgraph_msgs/msg/Clock"](clock=rb_time(12, 500_000_000)),
        {"clock": {"sec": 12, "nanosec": 500_000_000}},
    ),
    (
        "sensor_msgs/msg/JointState",
        msgs.JointState(
            header=msgs.Header(stamp=msgs.Time(sec=7, nanosec=1000), frame_id=""),
            name=["rotary_table", "drill_pipe", "drill_collar", "bit"],
            position=[0.0, 1.25, -3.5, 1e300],
            velocity=[5.2, 5.1, 5.0, 0.0],
            effort=[],
        ),
        RB["sensor_msgs/msg/JointState"](
            header=rb_header(7, 1000, ""),
            name=["rotary_table", "drill_pipe", "drill_collar", "bit"],
            position=np.array([0.0, 1.25, -3.5, 1e300], dtype=F64),
            velocity=np.array([5.2, 5.1, 5.0, 0.0], dtype=F64),
            effort=np.array([], dtype=F64),
        ),
        {
            "header": d_header(7, 1000, ""),
            "name": ["rotary_table", "drill_pipe", "drill_collar", "bit"],
            "position": [0.0, 1.25, -3.5, 1e300],
            "velocity": [5.2, 5.1, 5.0, 0.0],
            "effort": [],
        },
    ),
    (  # controller/state: the labels of the entries live in the one dimension's label
        "std_msgs/msg/Float64MultiArray",
        msgs.Float64MultiArray(
            layout=msgs.MultiArrayLayout(
                dim=[msgs.MultiArrayDimension(label="stamp,command", size=2, stride=2)],
                data_offset=0,
            ),
            data=[33.01, -6.5e3],
        ),
        RB["std_msgs/msg/Float64MultiArray"](
            layout=RB["std_msgs/msg/MultiArrayLayout"](
                dim=[RB["std_msgs/msg/MultiArrayDimension"](label="stamp,command", size=2,
                                                          stride=2)],
                data_offset=0,
            ),
            data=np.array([33.01, -6.5e3], dtype=F64),
        ),
        {
            "layout": {"dim": [{"label": "stamp,command", "size": 2, "stride": 2}],
                       "data_offset": 0},
            "data": [33.01, -6.5e3],
        },
    ),
    (
        "diagnostic_msgs/msg/DiagnosticArray",
        msgs.DiagnosticArray(
            header=msgs.Header(stamp=msgs.Time(sec=1, nanosec=2), frame_id="rig"),
            status=[
                msgs.DiagnosticStatus(
                    level=msgs.DiagnosticStatus.WARN,
                    name="plant",
                    message="stick-slip",
                    hardware_id="sim",
                    values=[msgs.KeyValue("amplitude", "0.9"), msgs.KeyValue("ω", "5 rad/s")],
                ),
                msgs.DiagnosticStatus(level=msgs.DiagnosticStatus.OK, name="pd"),
            ],
        ),
        RB["diagnostic_msgs/msg/DiagnosticArray"](
            header=rb_header(1, 2, "rig"),
            status=[
                RB["diagnostic_msgs/msg/DiagnosticStatus"](
                    level=1,
                    name="plant",
                    message="stick-slip",
                    hardware_id="sim",
                    values=[
                        RB["diagnostic_msgs/msg/KeyValue"](key="amplitude", value="0.9"),
                        RB["diagnostic_msgs/msg/KeyValue"](key="ω", value="5 rad/s"),
                    ],
                ),
                RB["diagnostic_msgs/msg/DiagnosticStatus"](
                    level=0, name="pd", message="", hardware_id="", values=[]
                ),
            ],
        ),
        {
            "header": d_header(1, 2, "rig"),
            "status": [
                {
                    "level": 1,
                    "name": "plant",
                    "message": "stick-slip",
                    "hardware_id": "sim",
                    "values": [
                        {"key": "amplitude", "value": "0.9"},
                        {"key": "ω", "value": "5 rad/s"},
                    ],
                },
                {"level": 0, "name": "pd", "message": "", "hardware_id": "", "values": []},
            ],
        },
    ),
]


@pytest.mark.parametrize(("type_name", "ours", "rosbags_obj", "mcap_dict"), CASES)
def test_three_encoders_agree_and_decode_round_trips(type_name, ours, rosbags_obj, mcap_dict):
    data = msgs.encode(ours)
    assert data[:4] == b"\x00\x01\x00\x00"
    assert data == rosbags_bytes(type_name, rosbags_obj)
    assert data == mcap_ros2_bytes(type_name, mcap_dict)
    assert msgs.decode(type_name, data) == ours
    assert msgs.type_name_of(ours) == type_name
    assert type(ours).__idl_typename__ == typesupport.dds_type_name(type_name)


def test_participant_entities_info_matches_rosbags_jazzy_gid_layout():
    # Jazzy's rmw_dds_common/Gid is char[16] (Humble had 24): 16 octets, no length prefix
    gid = bytes(range(16))
    ours = msgs.ParticipantEntitiesInfo(
        gid=msgs.Gid(data=gid),
        node_entities_info_seq=[
            msgs.NodeEntitiesInfo("/drillstring", "plant", [msgs.Gid(bytes(16))], [])
        ],
    )
    rb_gid = RB["rmw_dds_common/msg/Gid"]
    theirs = RB["rmw_dds_common/msg/ParticipantEntitiesInfo"](
        gid=rb_gid(data=np.frombuffer(gid, dtype=np.uint8)),
        node_entities_info_seq=[
            RB["rmw_dds_common/msg/NodeEntitiesInfo"](
                node_namespace="/drillstring",
                node_name="plant",
                reader_gid_seq=[rb_gid(data=np.zeros(16, dtype=np.uint8))],
                writer_gid_seq=[],
            )
        ],
    )
    data = msgs.encode(ours)
    assert data == rosbags_bytes("rmw_dds_common/msg/ParticipantEntitiesInfo", theirs)
    assert data[4:20] == gid
    assert msgs.decode("rmw_dds_common/msg/ParticipantEntitiesInfo", data) == ours


def test_float64_layout_by_hand():
    # 00 01 00 00: encapsulation CDR_LE, options 0. CDR aligns relative to the first byte
    # after the header, so the double at body offset 0 needs no padding: 12 bytes in all.
    # 1.5 = 0x3FF8000000000000, little endian 00 00 00 00 00 00 f8 3f -- its four leading
    # zero bytes are mantissa, not padding, as 0.1 (0x3FB999999999999A) shows.
    assert msgs.encode(msgs.Float64(data=1.5)) == bytes.fromhex("00010000000000000000f83f")
    assert msgs.encode(msgs.Float64(data=0.1)) == bytes.fromhex("000100009a9999999999b93f")
    assert msgs.encode(msgs.Float64(data=0.1)) == b"\x00\x01\x00\x00" + struct.pack("<d", 0.1)


def test_joint_state_layout_by_hand():
    msg = msgs.JointState(
        header=msgs.Header(stamp=msgs.Time(sec=1, nanosec=2), frame_id="a"),
        name=["x", "yy"],
        position=[1.0],
        velocity=[],
        effort=[2.0, 3.0],
    )
    # offsets count from the first byte after the 4-byte encapsulation header:
    expected = bytes.fromhex(
        "00010000"  # header: CDR little endian, options 0
        "01000000"  # 0: stamp.sec = 1 (int32)
        "02000000"  # 4: stamp.nanosec = 2 (uint32)
        "02000000"  # 8: frame_id length 2 ('a' + NUL)
        "6100"  # 12: 'a' NUL
        "0000"  # 14: pad to 4 for the next uint32
        "02000000"  # 16: name count 2
        "02000000"  # 20: name[0] length 2
        "7800"  # 24: 'x' NUL
        "0000"  # 26: pad
        "03000000"  # 28: name[1] length 3
        "797900"  # 32: 'yy' NUL
        "00"  # 35: pad
        "01000000"  # 36: position count 1; 40 is 8-aligned, no pad before the double
        "000000000000f03f"  # 40: 1.0
        "00000000"  # 48: velocity count 0
        "02000000"  # 52: effort count 2; 56 is 8-aligned
        "0000000000000040"  # 56: 2.0
        "0000000000000840"  # 64: 3.0
    )
    assert msgs.encode(msg) == expected
    assert msgs.decode("sensor_msgs/msg/JointState", expected) == msg


def test_decode_accepts_big_endian_classic_cdr():
    data = bytes.fromhex("00000000") + struct.pack(">d", 1.5)
    assert msgs.decode("std_msgs/msg/Float64", data) == msgs.Float64(data=1.5)


@pytest.mark.parametrize(
    ("data", "rule"),
    [
        (b"\x00\x01", "at least the 4-byte CDR header"),
        (bytes.fromhex("00070000") + bytes(8), "a classic CDR .XCDR1. header"),  # XCDR2 LE
        (bytes.fromhex("00010000") + bytes(3), "malformed CDR"),
    ],
)
def test_decode_rejects_bad_data_naming_the_rule(data, rule):
    with pytest.raises(ParameterError, match=rule.replace("(", r"\(").replace(")", r"\)")):
        msgs.decode("std_msgs/msg/Float64", data)


def test_unknown_types_and_bad_values():
    with pytest.raises(UnknownNameError, match="std_msgs/msg/String"):
        msgs.decode("std_msgs/msg/String", b"\x00\x01\x00\x00")
    with pytest.raises(UnknownNameError):
        msgs.encode(object())
    with pytest.raises(ParameterError, match="does not fit"):
        msgs.encode(msgs.Time(sec=2**31))
    with pytest.raises(ParameterError, match="does not fit"):
        msgs.encode(msgs.Header(frame_id="\ud800"))  # a lone surrogate has no UTF-8 form


# --- property tests -------------------------------------------------------------------------

# any Unicode but NUL (the CDR terminator) and lone surrogates (not encodable as UTF-8)
ros_chars = st.characters(exclude_characters="\x00", exclude_categories=("Cs",))
names_st = st.lists(st.text(ros_chars, max_size=12), max_size=6)
floats_st = st.lists(st.floats(allow_nan=False, width=64), max_size=8)
joint_states = st.builds(
    msgs.JointState,
    header=st.builds(
        msgs.Header,
        stamp=st.builds(
            msgs.Time,
            sec=st.integers(-(2**31), 2**31 - 1),
            nanosec=st.integers(0, 999_999_999),
        ),
        frame_id=st.text(ros_chars, max_size=8),
    ),
    name=names_st,
    position=floats_st,
    velocity=floats_st,
    effort=floats_st,
)


@settings(max_examples=150, deadline=None)
@given(joint_states)
def test_random_joint_states_round_trip_and_match_rosbags(msg):
    data = msgs.encode(msg)
    assert msgs.decode("sensor_msgs/msg/JointState", data) == msg
    theirs = RB["sensor_msgs/msg/JointState"](
        header=rb_header(msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id),
        name=list(msg.name),
        position=np.array(msg.position, dtype=F64),
        velocity=np.array(msg.velocity, dtype=F64),
        effort=np.array(msg.effort, dtype=F64),
    )
    assert data == rosbags_bytes("sensor_msgs/msg/JointState", theirs)


@given(st.lists(st.floats(width=64), max_size=4))
def test_nan_and_inf_survive_byte_exact(values):
    data = msgs.encode(msgs.JointState(position=values))
    assert msgs.encode(msgs.decode("sensor_msgs/msg/JointState", data)) == data


# --- time stamps ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("t", "sec", "nanosec"),
    [
        (0.0, 0, 0),
        (1.5, 1, 500_000_000),
        (-0.25, -1, 750_000_000),  # ROS: nanosec is always the positive part
        (-1.0, -1, 0),
        (1.9999999999, 2, 0),  # rounds up to a whole second: carry into sec
        (-1e-10, 0, 0),  # -0.1 ns rounds to 0, not to (-1, 1e9)
        (2**31 - 1 + 0.5, 2**31 - 1, 500_000_000),
        (-(2.0**31), -(2**31), 0),
        (1_700_000_000.25, 1_700_000_000, 250_000_000),
    ],
)
def test_stamp_rounding(t, sec, nanosec):
    assert msgs.stamp(t) == msgs.Time(sec=sec, nanosec=nanosec)


@pytest.mark.parametrize("t", [math.nan, math.inf, -math.inf, 2.0**31, -(2.0**31) - 1])
def test_stamp_rejects_unrepresentable_times(t):
    with pytest.raises(ParameterError, match="time"):
        msgs.stamp(t)


@given(st.integers(-(2**31) * 10**9, (2**31 - 1) * 10**9 + 999_999_999))
def test_stamp_from_ns_is_exact(t_ns):
    stamp = msgs.stamp_from_ns(t_ns)
    assert 0 <= stamp.nanosec < 10**9
    assert msgs.to_nanoseconds(stamp) == t_ns


@given(st.floats(-1e9, 1e9))
def test_stamp_inverse_within_a_nanosecond(t):
    stamp = msgs.stamp(t)
    assert 0 <= stamp.nanosec < 10**9
    assert abs(msgs.to_seconds(stamp) - t) <= 0.5e-9 + 4 * math.ulp(t) + math.ulp(stamp.sec)
