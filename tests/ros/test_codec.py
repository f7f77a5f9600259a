"""The hand-written XCDR1 codec of the hot messages against cyclonedds and rosbags.

:mod:`drillstring_common.ros.codec` must produce the same bytes as the reference encoder
(:func:`msgs.encode`, cyclonedds) and as an independent one (rosbags, Jazzy typestore), decode
anything they produce (both byte orders) to the same message, and reject malformed data with
a ParameterError naming the field, never with a struct/Unicode error or a wrong message.
"""

from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rosbags.typesys import Stores, get_typestore

from drillstring_common.errors import ParameterError
from drillstring_common.ros import codec, msgs

TS = get_typestore(Stores.ROS2_JAZZY)
RB = TS.types
JS = "sensor_msgs/msg/JointState"
F64 = "std_msgs/msg/Float64"

doubles = st.floats(allow_nan=False, width=64)
names = st.text(st.characters(blacklist_characters="\0", blacklist_categories=("Cs",)),
                max_size=12)


@st.composite
def joint_states(draw) -> msgs.JointState:
    n = draw(st.integers(0, 6))
    return msgs.JointState(
        header=msgs.Header(
            stamp=msgs.Time(sec=draw(st.integers(-(2**31), 2**31 - 1)),
                            nanosec=draw(st.integers(0, 2**32 - 1))),
            frame_id=draw(names)),
        name=draw(st.lists(names, min_size=n, max_size=n)),
        position=draw(st.lists(doubles, max_size=n)),
        velocity=draw(st.lists(doubles, max_size=n)),
        effort=draw(st.lists(doubles, max_size=n)),
    )


def rosbags_js(m: msgs.JointState, little_endian: bool = True) -> bytes:
    obj = RB[JS](
        header=RB["std_msgs/msg/Header"](
            stamp=RB["builtin_interfaces/msg/Time"](sec=m.header.stamp.sec,
                                                    nanosec=m.header.stamp.nanosec),
            frame_id=m.header.frame_id),
        name=list(m.name),
        position=np.array(m.position, dtype=np.float64),
        velocity=np.array(m.velocity, dtype=np.float64),
        effort=np.array(m.effort, dtype=np.float64),
    )
    return bytes(TS.serialize_cdr(obj, JS, little_endian=little_endian))


@settings(max_examples=200, deadline=None)
@given(joint_states())
def test_joint_state_bytes_equal_cyclonedds_and_rosbags(m):
    ours = codec.encode(m)
    assert ours == msgs.encode(m)
    assert ours == rosbags_js(m)


@settings(max_examples=200, deadline=None)
@given(joint_states(), st.booleans())
def test_joint_state_decodes_both_byte_orders(m, little):
    data = rosbags_js(m, little_endian=little)
    assert data[1] == (1 if little else 0)
    got = codec.decode(JS, data)
    assert got == msgs.decode(JS, data) == m
    assert type(got) is msgs.JointState and type(got.header.stamp) is msgs.Time


@given(st.floats(width=64))
def test_float64_round_trip(x):
    m = msgs.Float64(data=x)
    data = codec.encode(m)
    assert data == msgs.encode(m) == bytes(TS.serialize_cdr(RB[F64](data=x), F64))
    back = codec.decode(F64, data).data
    assert struct.pack("<d", back) == struct.pack("<d", x)  # NaN payloads and -0.0 included
    big = bytes(TS.serialize_cdr(RB[F64](data=x), F64, little_endian=False))
    assert struct.pack("<d", codec.decode(F64, big).data) == struct.pack("<d", x)


def test_numpy_arrays_encode_like_lists():
    lists = msgs.JointState(name=["a", "b"], position=[1.5, -2.0], velocity=[0.0, 3.0],
                            effort=[])
    arrays = msgs.JointState(name=["a", "b"], position=np.array([1.5, -2.0]),
                             velocity=np.array([0.0, 3.0]), effort=np.array([]))
    assert codec.encode(arrays) == codec.encode(lists) == msgs.encode(lists)


def test_other_types_go_to_the_reference_codec():
    m = msgs.Bool(data=True)
    assert not codec.has_fast_encoder(msgs.Bool)
    assert codec.encode(m) == msgs.encode(m)
    assert codec.decode("std_msgs/msg/Bool", msgs.encode(m)) == m


@pytest.mark.parametrize("msg, field", [
    (msgs.JointState(header=msgs.Header(stamp=msgs.Time(sec=2**31))), "sec"),
    (msgs.JointState(header=msgs.Header(stamp=msgs.Time(nanosec=-1))), "nanosec"),
    (msgs.JointState(name=["ok", 3]), "name"),
    (msgs.JointState(position=[1.0, "x"]), "position"),
    (msgs.Float64(data="1.0"), "data"),
])
def test_unencodable_fields_are_parameter_errors(msg, field):
    with pytest.raises(ParameterError, match="does not fit its ROS type"):
        codec.encode(msg)
    with pytest.raises(ParameterError):  # the reference agrees that it is invalid
        msgs.encode(msg)


GOOD = codec.encode(msgs.JointState(
    header=msgs.Header(stamp=msgs.Time(sec=1, nanosec=2), frame_id="f"),
    name=["table", "bit"], position=[1.0, 2.0], velocity=[3.0, 4.0], effort=[5.0, 6.0]))


@pytest.mark.parametrize("cut", range(4, len(GOOD) - 1, 3))
def test_truncated_joint_state_is_rejected(cut):
    with pytest.raises(ParameterError, match="JointState data of .* malformed CDR"):
        codec.decode(JS, GOOD[:cut])


def test_huge_counts_and_bad_strings_are_rejected():
    name_count = GOOD.index(b"\x02\x00\x00\x00\x06\x00\x00\x00table")
    huge = GOOD[:name_count] + struct.pack("<I", 2**32 - 1) + GOOD[name_count + 4:]
    with pytest.raises(ParameterError, match="JointState.name"):
        codec.decode(JS, huge)
    no_nul = GOOD.replace(b"table\x00", b"tablex")
    with pytest.raises(ParameterError, match="not NUL-terminated"):
        codec.decode(JS, no_nul)
    bad_utf8 = GOOD.replace(b"table", b"t\xffble")
    with pytest.raises(ParameterError, match="not UTF-8"):
        codec.decode(JS, bad_utf8)
    with pytest.raises(ParameterError, match="classic CDR"):
        codec.decode(JS, b"\x00\x07\x00\x00" + GOOD[4:])  # XCDR2 header
