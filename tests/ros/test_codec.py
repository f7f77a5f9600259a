"""The transports' codec (rosbags' generated serialisers) against cyclonedds and rosbags' own.

:mod:`drillstring_common.ros.codec` must give, for every message type the rig uses, the bytes
of the reference encoder (:func:`msgs.encode`, cyclonedds), decode them and cyclonedds'
big-endian bytes to what the reference decoder gives (the msgs classes, lists for sequences),
and for JointState and Float64 also match rosbags' standard Jazzy store fed its own objects.
Values that do not fit their ROS type are ParameterErrors on encode wherever cyclonedds rejects
them too; malformed bytes are ParameterErrors on decode, never a rosbags/struct/Unicode error.
"""

from __future__ import annotations

import struct

import numpy as np
import pytest
from cyclonedds.idl._support import Endianness
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.base import Nodetype

from drillstring_common.errors import ParameterError, UnknownNameError
from drillstring_common.ros import codec, msgs, typesupport

TS = get_typestore(Stores.ROS2_JAZZY)  # rosbags' standard store, not the project's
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


def cyclonedds_big_endian(m) -> bytes:
    return m.serialize(use_version_2=False, endianness=Endianness.Big)


# --- every type: random messages from the one description, against cyclonedds -------------

_INTS = {"byte": (0, 255), "uint8": (0, 255), "int8": (-(2**7), 2**7 - 1),
         "int16": (-(2**15), 2**15 - 1), "uint16": (0, 2**16 - 1),
         "int32": (-(2**31), 2**31 - 1), "uint32": (0, 2**32 - 1),
         "int64": (-(2**63), 2**63 - 1), "uint64": (0, 2**64 - 1)}


def _value(kind, spec) -> st.SearchStrategy:
    """Values of one field as the msgs classes hold them (what cyclonedds decodes to)."""
    if kind == Nodetype.BASE:
        base, bound = spec
        if base == "string":
            return st.text(st.characters(blacklist_characters="\0", blacklist_categories=("Cs",)),
                           max_size=bound or 8)
        if base == "bool":
            return st.booleans()
        if base in ("float32", "float64"):
            return st.floats(allow_nan=False, width=32 if base == "float32" else 64)
        return st.integers(*_INTS[base])
    if kind == Nodetype.NAME:
        return message(spec)
    (sub_kind, sub_spec), size = spec
    if kind == Nodetype.ARRAY:
        if sub_kind == Nodetype.BASE and sub_spec[0] in ("uint8", "byte"):
            return st.binary(min_size=size, max_size=size)
        return st.lists(_value(sub_kind, sub_spec), min_size=size, max_size=size)
    return st.lists(_value(sub_kind, sub_spec), max_size=size or 4)


def message(type_name: str) -> st.SearchStrategy:
    cls = msgs.message_class(type_name)
    fields = {name: _value(*desc) for name, desc in typesupport.fields(type_name)[1]}
    return st.builds(cls, **fields)


@pytest.mark.parametrize("type_name", sorted(msgs.MESSAGE_TYPES))
def test_every_type_matches_cyclonedds_both_ways(type_name):
    @settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(message(type_name))
    def check(m):
        data = codec.encode(m)
        assert data == msgs.encode(m)
        for raw in (data, cyclonedds_big_endian(m)):
            got = codec.decode(type_name, raw)
            assert got == msgs.decode(type_name, raw) == m
            assert type(got) is type(m)

    check()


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
    assert type(got.position) is list and all(type(x) is float for x in got.position)


@given(st.floats(width=64))
def test_float64_round_trip(x):
    m = msgs.Float64(data=x)
    data = codec.encode(m)
    assert data == msgs.encode(m) == bytes(TS.serialize_cdr(RB[F64](data=x), F64))
    back = codec.decode(F64, data).data
    assert struct.pack("<d", back) == struct.pack("<d", x)  # NaN payloads and -0.0 included
    big = bytes(TS.serialize_cdr(RB[F64](data=x), F64, little_endian=False))
    assert struct.pack("<d", codec.decode(F64, big).data) == struct.pack("<d", x)


def test_numpy_arrays_and_other_sequences_encode_like_lists():
    lists = msgs.JointState(name=["a", "b"], position=[1.5, -2.0], velocity=[0.0, 3.0],
                            effort=[1.0, 2.0])
    v = np.array([[1.5, 0.0, 1.0], [-2.0, 3.0, 2.0]])
    arrays = msgs.JointState(name=("a", "b"), position=v[:, 0],  # a strided column
                             velocity=np.array([0, 3], dtype=np.int32),
                             effort=np.array([1.0, 2.0], dtype=np.float32))
    ints = msgs.JointState(name=["a", "b"], position=(1.5, -2.0), velocity=[0, 3],
                           effort=[True, 2])
    assert codec.encode(arrays) == codec.encode(ints) == codec.encode(lists) \
        == msgs.encode(lists)


def test_byte_fields_are_octets():
    # rosbags' store holds ROS byte as int8; the msgs classes (and cyclonedds) as 0..255
    m = msgs.DiagnosticStatus(level=200)
    assert codec.encode(m) == msgs.encode(m)
    assert codec.decode("diagnostic_msgs/msg/DiagnosticStatus", codec.encode(m)).level == 200
    p = msgs.ParameterValue(byte_array_value=[0, 127, 128, 255])
    back = codec.decode("rcl_interfaces/msg/ParameterValue", codec.encode(p))
    assert back.byte_array_value == [0, 127, 128, 255]


@pytest.mark.parametrize("msg, needle", [
    (msgs.JointState(header=msgs.Header(stamp=msgs.Time(sec=2**31))), "struct.error"),
    (msgs.JointState(header=msgs.Header(stamp=msgs.Time(nanosec=-1))), "struct.error"),
    (msgs.JointState(header=msgs.Header(frame_id=3)), "AttributeError"),
    (msgs.JointState(name=["ok", 3]), "AttributeError"),
    (msgs.JointState(position=[1.0, "x"]), "real number"),
    (msgs.JointState(position=[1.0, None]), "real number"),
    (msgs.JointState(velocity=3.0), "TypeError"),
    (msgs.Float64(data="1.0"), "not a float"),
    (msgs.Bool(data=None), None),
    (msgs.DiagnosticStatus(level=256), "outside 0..255"),
    (msgs.DiagnosticStatus(level=-1), "outside 0..255"),
    (msgs.ParameterValue(integer_array_value=[1.5]), "integer"),
    (msgs.ParameterValue(byte_array_value=[256]), "OverflowError"),
    (msgs.GetParameterTypes_Response(types=[-1]), "OverflowError"),
    (msgs.NodeEntitiesInfo(node_name="n" * 257), "bound 256"),
    (msgs.ParameterDescriptor(integer_range=[msgs.IntegerRange()] * 2), "bound 1"),
    (msgs.Gid(data=b"short"), "array length"),
    (msgs.DiagnosticArray(status=[msgs.DiagnosticStatus(values=[msgs.KeyValue(key=1)])]),
     "AttributeError"),
])
def test_unencodable_fields_are_parameter_errors(msg, needle):
    if needle is None:  # cyclonedds packs None as false: so do we
        assert codec.encode(msg) == msgs.encode(msg)
        return
    with pytest.raises(ParameterError, match="does not fit its ROS type") as err:
        codec.encode(msg)
    assert needle in str(err.value)
    with pytest.raises(ParameterError):  # the reference agrees that it is invalid
        msgs.encode(msg)


def test_bytes_are_not_a_float64_sequence():
    # cyclonedds takes b"12345678" as eight integers; as raw memory it would be one double
    with pytest.raises(ParameterError, match="bytes for a float64 sequence"):
        codec.encode(msgs.JointState(position=b"12345678"))


def test_only_rig_messages_are_encoded_and_decoded():
    with pytest.raises(UnknownNameError):
        codec.encode(RB[F64](data=1.0))  # a rosbags object: not a msgs message
    with pytest.raises(UnknownNameError):
        codec.decode("std_msgs/msg/String", b"\x00\x01\x00\x00" + bytes(8))
    with pytest.raises(UnknownNameError):
        codec.prepare("std_msgs/msg/Nope")


GOOD = codec.encode(msgs.JointState(
    header=msgs.Header(stamp=msgs.Time(sec=1, nanosec=2), frame_id="f"),
    name=["table", "bit"], position=[1.0, 2.0], velocity=[3.0, 4.0], effort=[5.0, 6.0]))


@pytest.mark.parametrize("cut", range(4, len(GOOD) - 1, 3))
def test_truncated_joint_state_is_rejected(cut):
    with pytest.raises(ParameterError, match="JointState data of .* malformed CDR"):
        codec.decode(JS, GOOD[:cut])


def test_huge_counts_bad_strings_and_trailing_bytes_are_rejected():
    name_count = GOOD.index(b"\x02\x00\x00\x00\x06\x00\x00\x00table")
    huge = GOOD[:name_count] + struct.pack("<I", 2**32 - 1) + GOOD[name_count + 4:]
    with pytest.raises(ParameterError, match="Invalid sequence length 4294967295"):
        codec.decode(JS, huge)
    with pytest.raises(ParameterError, match="Missing string terminator"):
        codec.decode(JS, GOOD.replace(b"table\x00", b"tablex"))
    with pytest.raises(ParameterError, match="utf-8"):
        codec.decode(JS, GOOD.replace(b"table", b"t\xffble"))
    with pytest.raises(ParameterError, match="classic CDR"):
        codec.decode(JS, b"\x00\x07\x00\x00" + GOOD[4:])  # XCDR2 header
    with pytest.raises(ParameterError, match="4-byte CDR header"):
        codec.decode(F64, b"\x00\x01")
    assert codec.decode(JS, GOOD + bytes(3)) == codec.decode(JS, GOOD)  # alignment padding
    with pytest.raises(ParameterError, match="size mismatch"):
        codec.decode(JS, GOOD + bytes(4))  # more than padding: not this message


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(["sensor_msgs/msg/JointState", "diagnostic_msgs/msg/DiagnosticArray",
                        "rcl_interfaces/msg/ParameterEvent", "std_msgs/msg/Float64MultiArray"]),
       st.data())
def test_mangled_bytes_decode_or_raise_parameter_error(type_name, data):
    good = codec.encode(data.draw(message(type_name)))
    at = data.draw(st.integers(4, len(good)))
    junk = data.draw(st.binary(max_size=8))
    mangled = good[:at] + junk + good[at + data.draw(st.integers(0, 8)):]
    try:
        got = codec.decode(type_name, mangled)
    except ParameterError:
        return
    assert type(got) is msgs.message_class(type_name)
