"""The ROS 2 Jazzy message classes the rig uses, built from their one description.

Each class is generated from :mod:`drillstring_common.ros.typesupport` (the Jazzy definitions)
as a Cyclone DDS ``IdlStruct``: ``@final``, keyless, no optional members, the ROS DDS type
name (``std_msgs::msg::dds_::Float64_``), fields in ``.msg`` order with ROS defaults (0, "",
empty sequences, nested defaults) and the ``.msg`` constants as class attributes
(``DiagnosticStatus.WARN``). So they serialize to the classic CDR (XCDR1) bytes a Jazzy RMW
sends and rosbag2 stores. ``byte`` and ``char`` are single unsigned octets (``int`` 0..255), a
``uint8[N]`` array is ``bytes``.

Classes are module attributes by their short name (``msgs.Float64``, ``msgs.JointState``,
``msgs.GetParameters_Request``) and by ROS type name through :func:`message_class`. These are
the message objects every transport backend hands to and takes from node code; :func:`encode`
gives the bytes for the wire and for MCAP files.

Examples
--------
>>> from drillstring_common.ros import msgs
>>> data = msgs.encode(msgs.Float64(data=1.5))
>>> data[:4].hex()
'00010000'
>>> msgs.decode("std_msgs/msg/Float64", data)
Float64(data=1.5)
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

from cyclonedds.idl import IdlMeta, IdlStruct, types
from cyclonedds.idl._support import Endianness
from cyclonedds.idl.annotations import final

from drillstring_common.errors import ParameterError, UnknownNameError
from drillstring_common.ros import cdr, typesupport
from drillstring_common.timebase import NS_PER_S, ns_to_s, s_to_ns

_INT32_MIN, _INT32_MAX = -(2**31), 2**31 - 1

#: rosbags base type -> cyclonedds annotation (ROS ``char`` is uint8 in typesupport already).
_BASE = {
    "bool": bool,
    "byte": types.byte,
    "uint8": types.uint8,
    "int8": types.int8,
    "int16": types.int16,
    "uint16": types.uint16,
    "int32": types.int32,
    "uint32": types.uint32,
    "int64": types.int64,
    "uint64": types.uint64,
    "float32": types.float32,
    "float64": types.float64,
}
_BASE_DEFAULT = {"bool": False, "float32": 0.0, "float64": 0.0}

#: ROS type name -> message class, for every type the rig uses and their dependencies.
MESSAGE_TYPES: dict[str, type[IdlStruct]] = {}


def _annotation(kind: Any, spec: Any) -> tuple[Any, Any]:
    """(cyclonedds annotation, default or default factory) for one field spec of rosbags."""
    from rosbags.typesys.base import Nodetype

    if kind == Nodetype.BASE:
        name, bound = spec
        if name == "string":
            return (types.bounded_str[bound] if bound else str), ""
        return _BASE[name], _BASE_DEFAULT.get(name, 0)
    if kind == Nodetype.NAME:
        cls = MESSAGE_TYPES[spec]
        return cls, dataclasses.field(default_factory=cls)
    (sub_kind, sub_spec), size = spec
    sub, sub_default = _annotation(sub_kind, sub_spec)
    if kind == Nodetype.ARRAY:
        if sub in (types.uint8, types.byte):
            return types.array[sub, size], dataclasses.field(default_factory=lambda: bytes(size))
        if isinstance(sub_default, dataclasses.Field):
            factory = sub_default.default_factory
            return types.array[sub, size], dataclasses.field(
                default_factory=lambda: [factory() for _ in range(size)])
        return types.array[sub, size], dataclasses.field(default_factory=lambda: [sub_default] * size)
    seq = types.sequence[sub, size] if size else types.sequence[sub]
    return seq, dataclasses.field(default_factory=list)


def _build(type_name: str, request_header: bool = False) -> type[IdlStruct]:
    consts, fields = typesupport.fields(type_name)
    short = type_name.rsplit("/", 1)[1]
    bases = (IdlStruct,)
    namespace = IdlMeta.__prepare__(short, bases, typename=typesupport.dds_type_name(type_name))
    if request_header:  # rmw_cyclonedds' cdds_request_header_t, ahead of the message
        namespace["__annotations__"].update(rmw_client_id=types.uint64, rmw_sequence=types.int64)
        namespace.update(rmw_client_id=0, rmw_sequence=0)
    for fname, (kind, spec) in fields:
        annotation, default = _annotation(kind, spec)
        namespace["__annotations__"][fname] = annotation
        namespace[fname] = default
    namespace["__doc__"] = f"``{type_name}`` (generated from its Jazzy definition)."
    namespace["__module__"] = __name__
    cls = IdlMeta(short, bases, namespace)
    for cname, _ctype, value in consts:  # after the dataclass fields: never a field
        setattr(cls, cname, value)
    cls = final(dataclasses.dataclass(cls))
    # cyclonedds builds its (de)serializers lazily; do it now so a type error shows at import
    # and the first message on a 1 kHz loop is not the slow one
    cls.__idl__.populate()
    return cls


for _root in typesupport.RIG_TYPES:
    for _name in typesupport.dependencies(_root):
        if _name not in MESSAGE_TYPES:
            MESSAGE_TYPES[_name] = _build(_name)
            globals()[_name.rsplit("/", 1)[1]] = MESSAGE_TYPES[_name]
_TYPE_NAMES: dict[type, str] = {cls: name for name, cls in MESSAGE_TYPES.items()}

__all__ = [  # noqa: PLE0604 (the generated class names)
    "MESSAGE_TYPES",
    *sorted(n.rsplit("/", 1)[1] for n in MESSAGE_TYPES),
    "decode",
    "encode",
    "message_class",
    "stamp",
    "stamp_from_ns",
    "to_nanoseconds",
    "to_seconds",
    "type_name_of",
]


@functools.cache
def service_wire_class(type_name: str) -> type[IdlStruct]:
    """The DDS topic type of a service half (``pkg/srv/Name_Request``): the message with the
    16-byte request header of the ROS service mapping in front, so that Cyclone's check of
    incoming samples against the type accepts what a ROS client sends. Same DDS type name;
    the rig's code never builds these, it handles the header as bytes
    (:mod:`drillstring_common.ros.dds._service`)."""
    message_class(type_name)
    return _build(type_name, request_header=True)


def message_class(type_name: str) -> type[IdlStruct]:
    """The class for a ROS type name such as ``"std_msgs/msg/Float64"``.

    Raises
    ------
    UnknownNameError
        If the rig has no class for ``type_name``.
    """
    try:
        return MESSAGE_TYPES[type_name]
    except (KeyError, TypeError):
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
            f"{cls.__module__}.{cls.__qualname__} is not a drillstring_common.ros.msgs message class"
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
    cdr.byte_order(raw, f"{type_name} data")
    try:
        return cls.deserialize(raw)
    except Exception as exc:  # struct.error, IndexError, UnicodeDecodeError, ...
        raise ParameterError(
            f"{type_name} data of {len(raw)} bytes is malformed CDR ({type(exc).__name__}: {exc})"
        ) from exc


# --- time stamps --------------------------------------------------------------------------------


def stamp_from_ns(t_ns: int) -> Any:
    """``Time`` from integer nanoseconds; ``nanosec`` is always in [0, 1e9), also for t < 0.

    Raises
    ------
    ParameterError
        If ``sec`` would fall outside int32 (about ±68 years from the epoch).
    """
    sec, nanosec = divmod(int(t_ns), NS_PER_S)
    if not _INT32_MIN <= sec <= _INT32_MAX:
        raise ParameterError(
            f"time {t_ns} ns: seconds {sec} outside builtin_interfaces/Time int32 range"
        )
    return Time(sec=sec, nanosec=nanosec)  # noqa: F821 (generated above)


def stamp(t_seconds: float) -> Any:
    """``Time`` from seconds: :func:`~drillstring_common.timebase.s_to_ns` (the one s -> ns
    conversion, to the nearest nanosecond) then :func:`stamp_from_ns`.

    ``nanosec`` is always in [0, 1e9): ``stamp(-0.25)`` is ``Time(sec=-1, nanosec=750000000)``,
    as ROS represents negative times.

    Raises
    ------
    ParameterError
        If ``t_seconds`` is NaN or infinite, or ``sec`` would fall outside int32.
    """
    if isinstance(t_seconds, bool) or not isinstance(t_seconds, (int, float)) \
            or not math.isfinite(t_seconds):
        raise ParameterError(f"time {t_seconds!r} s: must be finite")
    return stamp_from_ns(s_to_ns(t_seconds))


def to_nanoseconds(t: Any) -> int:
    """Integer nanoseconds of a ``Time`` (exact)."""
    return t.sec * NS_PER_S + t.nanosec


def to_seconds(t: Any) -> float:
    """Seconds of a ``Time`` as :func:`drillstring_common.timebase.ns_to_s` gives them (the one
    ns -> s conversion), the inverse of :func:`stamp` to within 1 ns."""
    return ns_to_s(to_nanoseconds(t))
