"""The ROS 2 Jazzy message types the rig uses, as Cyclone DDS ``IdlStruct`` classes.

Every class is ``@final`` with no optional members and no keys, and carries its
ROS DDS type name (``std_msgs::msg::dds_::Float64_``), so it serializes to the
classic CDR (XCDR1) bytes a Jazzy RMW sends and rosbag2 stores. Field names,
order and types follow the Jazzy ``.msg`` definitions exactly; ``byte`` and
``char`` are single unsigned octets (``int`` 0..255 here).

These are the message objects every transport backend hands to and takes from
node code; :func:`encode` gives the bytes for the wire and for MCAP files.

Examples
--------
>>> from drillstring_sim.ros import msgs
>>> data = msgs.encode(msgs.Float64(data=1.5))
>>> data[:4].hex()
'00010000'
>>> msgs.decode("std_msgs/msg/Float64", data)
Float64(data=1.5)
"""

import math
from dataclasses import dataclass, field
from typing import Any

from cyclonedds.idl import IdlStruct, types
from cyclonedds.idl._support import Endianness
from cyclonedds.idl.annotations import final

from drillstring_sim.errors import ParameterError, UnknownNameError

__all__ = [
    "MESSAGE_TYPES",
    "Bool",
    "Clock",
    "DiagnosticArray",
    "DiagnosticStatus",
    "Float64",
    "Float64MultiArray",
    "Gid",
    "Header",
    "JointState",
    "KeyValue",
    "MultiArrayDimension",
    "MultiArrayLayout",
    "NodeEntitiesInfo",
    "ParticipantEntitiesInfo",
    "Time",
    "decode",
    "encode",
    "message_class",
    "stamp",
    "stamp_from_ns",
    "to_nanoseconds",
    "to_seconds",
    "type_name_of",
]

_NS_PER_S = 1_000_000_000
_INT32_MIN, _INT32_MAX = -(2**31), 2**31 - 1


# --- builtin_interfaces -------------------------------------------------------------------------


@final
@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    """``builtin_interfaces/msg/Time``: ``sec`` (int32, s) + ``nanosec`` (uint32, ns, < 1e9)."""

    sec: types.int32 = 0
    nanosec: types.uint32 = 0


# --- std_msgs -----------------------------------------------------------------------------------


@final
@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    """``std_msgs/msg/Header``: acquisition time ``stamp`` and coordinate ``frame_id``."""

    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@final
@dataclass
class Float64(IdlStruct, typename="std_msgs::msg::dds_::Float64_"):
    """``std_msgs/msg/Float64``."""

    data: types.float64 = 0.0


@final
@dataclass
class Bool(IdlStruct, typename="std_msgs::msg::dds_::Bool_"):
    """``std_msgs/msg/Bool``."""

    data: bool = False


@final
@dataclass
class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
    """``std_msgs/msg/MultiArrayDimension``: a ``label``, ``size`` and ``stride`` (uint32)."""

    label: str = ""
    size: types.uint32 = 0
    stride: types.uint32 = 0


@final
@dataclass
class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
    """``std_msgs/msg/MultiArrayLayout``: dimensions, then ``data_offset`` (uint32)."""

    dim: types.sequence[MultiArrayDimension] = field(default_factory=list)
    data_offset: types.uint32 = 0


@final
@dataclass
class Float64MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
    """``std_msgs/msg/Float64MultiArray``: a ``layout`` and ``float64[] data``."""

    layout: MultiArrayLayout = field(default_factory=MultiArrayLayout)
    data: types.sequence[types.float64] = field(default_factory=list)


# --- sensor_msgs / rosgraph_msgs ----------------------------------------------------------------


@final
@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    """``sensor_msgs/msg/JointState``: per joint position (rad), velocity (rad/s), effort (N·m)."""

    header: Header = field(default_factory=Header)
    name: types.sequence[str] = field(default_factory=list)
    position: types.sequence[types.float64] = field(default_factory=list)
    velocity: types.sequence[types.float64] = field(default_factory=list)
    effort: types.sequence[types.float64] = field(default_factory=list)


@final
@dataclass
class Clock(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    """``rosgraph_msgs/msg/Clock``: the simulated time published on ``/clock``."""

    clock: Time = field(default_factory=Time)


# --- diagnostic_msgs ----------------------------------------------------------------------------


@final
@dataclass
class KeyValue(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    """``diagnostic_msgs/msg/KeyValue``."""

    key: str = ""
    value: str = ""


@final
@dataclass
class DiagnosticStatus(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    """``diagnostic_msgs/msg/DiagnosticStatus``; ``level`` is a ROS ``byte`` (0..255)."""

    OK = 0  # class constants, not fields: no annotation
    WARN = 1
    ERROR = 2
    STALE = 3

    level: types.byte = 0
    name: str = ""
    message: str = ""
    hardware_id: str = ""
    values: types.sequence[KeyValue] = field(default_factory=list)


@final
@dataclass
class DiagnosticArray(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    """``diagnostic_msgs/msg/DiagnosticArray``."""

    header: Header = field(default_factory=Header)
    status: types.sequence[DiagnosticStatus] = field(default_factory=list)


# --- rmw_dds_common (graph discovery, ``ros_discovery_info``) -----------------------------------


@final
@dataclass
class Gid(IdlStruct, typename="rmw_dds_common::msg::dds_::Gid_"):
    """``rmw_dds_common/msg/Gid``: Jazzy's ``char[16] data``, the entity's 16-byte DDS GUID."""

    data: types.array[types.uint8, 16] = field(default_factory=lambda: bytes(16))


@final
@dataclass
class NodeEntitiesInfo(IdlStruct, typename="rmw_dds_common::msg::dds_::NodeEntitiesInfo_"):
    """``rmw_dds_common/msg/NodeEntitiesInfo``: one node and the gids of its readers/writers."""

    node_namespace: types.bounded_str[256] = ""
    node_name: types.bounded_str[256] = ""
    reader_gid_seq: types.sequence[Gid] = field(default_factory=list)
    writer_gid_seq: types.sequence[Gid] = field(default_factory=list)


@final
@dataclass
class ParticipantEntitiesInfo(
    IdlStruct, typename="rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"
):
    """``rmw_dds_common/msg/ParticipantEntitiesInfo``: a participant's whole node snapshot."""

    gid: Gid = field(default_factory=Gid)
    node_entities_info_seq: types.sequence[NodeEntitiesInfo] = field(default_factory=list)


#: ROS type name -> message class, for every type the rig uses.
MESSAGE_TYPES: dict[str, type[IdlStruct]] = {
    "builtin_interfaces/msg/Time": Time,
    "std_msgs/msg/Header": Header,
    "std_msgs/msg/Float64": Float64,
    "std_msgs/msg/Bool": Bool,
    "std_msgs/msg/MultiArrayDimension": MultiArrayDimension,
    "std_msgs/msg/MultiArrayLayout": MultiArrayLayout,
    "std_msgs/msg/Float64MultiArray": Float64MultiArray,
    "sensor_msgs/msg/JointState": JointState,
    "rosgraph_msgs/msg/Clock": Clock,
    "diagnostic_msgs/msg/KeyValue": KeyValue,
    "diagnostic_msgs/msg/DiagnosticStatus": DiagnosticStatus,
    "diagnostic_msgs/msg/DiagnosticArray": DiagnosticArray,
    "rmw_dds_common/msg/Gid": Gid,
    "rmw_dds_common/msg/NodeEntitiesInfo": NodeEntitiesInfo,
    "rmw_dds_common/msg/ParticipantEntitiesInfo": ParticipantEntitiesInfo,
}
_TYPE_NAMES: dict[type, str] = {cls: name for name, cls in MESSAGE_TYPES.items()}
for _cls in MESSAGE_TYPES.values():
    # cyclonedds builds its (de)serializers lazily; do it now so a type error shows at import
    # and the first message on a 1 kHz loop is not the slow one
    _cls.__idl__.populate()


def message_class(type_name: str) -> type[IdlStruct]:
    """The class for a ROS type name such as ``"std_msgs/msg/Float64"``.

    Raises
    ------
    UnknownNameError
        If the rig has no class for ``type_name``.
    """
    try:
        return MESSAGE_TYPES[type_name]
    except KeyError:
        known = ", ".join(sorted(MESSAGE_TYPES))
        raise UnknownNameError(
            f"message type {type_name!r} is not one of the rig's message types ({known})"
        ) from None


def type_name_of(msg_or_class: Any) -> str:
    """The ROS type name (``"std_msgs/msg/Float64"``) of a message or message class.

    Raises
    ------
    UnknownNameError
        If the object is not one of this module's message classes (or an instance of one).
    """
    cls = msg_or_class if isinstance(msg_or_class, type) else type(msg_or_class)
    try:
        return _TYPE_NAMES[cls]
    except KeyError:
        raise UnknownNameError(
            f"{cls.__module__}.{cls.__qualname__} is not a drillstring_sim.ros.msgs message class"
        ) from None


def encode(msg: IdlStruct) -> bytes:
    """Serialize to classic CDR, little endian, with the 4-byte header ``00 01 00 00``.

    The result is byte-identical to what ``rosbags`` and ``mcap_ros2`` produce, so it is
    both the DDS payload and rosbag2 MCAP message data.

    Raises
    ------
    UnknownNameError
        If ``msg`` is not an instance of one of this module's classes.
    ParameterError
        If a field value does not fit its ROS type (e.g. ``sec`` outside int32).
    """
    type_name_of(msg)
    try:
        return msg.serialize(use_version_2=False, endianness=Endianness.Little)
    except Exception as exc:  # cyclonedds raises a bare Exception naming the member
        raise ParameterError(
            f"cannot encode {type(msg).__name__} {msg!r}: a field does not fit its ROS type ({exc})"
        ) from exc


def decode(type_name: str, data: bytes | bytearray | memoryview) -> IdlStruct:
    """Deserialize classic CDR bytes (with their 4-byte encapsulation header).

    Parameters
    ----------
    type_name : str
        ROS type name, e.g. ``"sensor_msgs/msg/JointState"``.
    data : bytes-like
        Header ``00 01`` (CDR little endian) or ``00 00`` (CDR big endian), two option
        bytes, then the body. Trailing padding is ignored.

    Raises
    ------
    UnknownNameError
        If ``type_name`` is not one of the rig's types.
    ParameterError
        If the data is not classic CDR (e.g. XCDR2) or is truncated/malformed.
    """
    cls = message_class(type_name)
    raw = bytes(data)
    if len(raw) < 4:
        raise ParameterError(
            f"{type_name} data of {len(raw)} bytes: needs at least the 4-byte CDR header"
        )
    if raw[0] != 0 or raw[1] not in (0, 1):
        raise ParameterError(
            f"{type_name} data encapsulation {raw[:2].hex()}: only classic CDR (XCDR1) is "
            "accepted, header 0001 (little endian) or 0000 (big endian)"
        )
    try:
        return cls.deserialize(raw)
    except Exception as exc:  # struct.error, IndexError, UnicodeDecodeError, ...
        raise ParameterError(
            f"{type_name} data of {len(raw)} bytes is malformed CDR ({type(exc).__name__}: {exc})"
        ) from exc


# --- time stamps --------------------------------------------------------------------------------


def stamp_from_ns(t_ns: int) -> Time:
    """``Time`` from integer nanoseconds; ``nanosec`` is always in [0, 1e9), also for t < 0.

    Raises
    ------
    ParameterError
        If ``sec`` would fall outside int32 (about ±68 years from the epoch).
    """
    sec, nanosec = divmod(int(t_ns), _NS_PER_S)
    if not _INT32_MIN <= sec <= _INT32_MAX:
        raise ParameterError(
            f"time {t_ns} ns: seconds {sec} outside builtin_interfaces/Time int32 range"
        )
    return Time(sec=sec, nanosec=nanosec)


def stamp(t_seconds: float) -> Time:
    """``Time`` from seconds, rounded to the nearest nanosecond.

    ``nanosec`` is always in [0, 1e9): ``stamp(-0.25)`` is ``Time(sec=-1, nanosec=750000000)``,
    as ROS represents negative times. A fraction that rounds up to a whole second carries
    into ``sec``.

    Parameters
    ----------
    t_seconds : float
        Time in s (sim time or seconds since the epoch).

    Raises
    ------
    ParameterError
        If ``t_seconds`` is NaN or infinite, or ``sec`` would fall outside int32.
    """
    if not math.isfinite(t_seconds):
        raise ParameterError(f"time {t_seconds!r} s: must be finite")
    sec = math.floor(t_seconds)
    # t - floor(t) is exact in binary floating point, so only the final rounding loses anything
    nanosec = round((t_seconds - sec) * _NS_PER_S)
    if nanosec >= _NS_PER_S:
        sec, nanosec = sec + 1, nanosec - _NS_PER_S
    if not _INT32_MIN <= sec <= _INT32_MAX:
        raise ParameterError(
            f"time {t_seconds!r} s: seconds {sec} outside builtin_interfaces/Time int32 range"
        )
    return Time(sec=int(sec), nanosec=int(nanosec))


def to_nanoseconds(t: Time) -> int:
    """Integer nanoseconds of a ``Time`` (exact)."""
    return t.sec * _NS_PER_S + t.nanosec


def to_seconds(t: Time) -> float:
    """Seconds of a ``Time`` as a float (the inverse of :func:`stamp` to within 1 ns)."""
    return t.sec + t.nanosec * 1e-9
