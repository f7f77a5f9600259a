"""The one description of every ROS 2 interface the rig uses: fields, schema text, type hashes.

Source: ``rosbags``' Jazzy type store (the ``.msg`` definitions a Jazzy install ships), with two
additions so it says what Jazzy itself says:

- the request and response halves of the ``rcl_interfaces`` parameter services (the store has
  messages only), from :data:`SERVICES`;
- ``char`` mapped to ``uint8``, as rosidl maps it (the store keeps ``char``, which changes the
  REP-2011 hash of ``rmw_dds_common/msg/Gid`` and of everything that holds one).

Everything else derives from here: :mod:`drillstring_common.ros.msgs` builds the message classes
from :func:`fields`, the bag writer takes :func:`msgdef` and :func:`type_hash`, the DDS backend
:func:`dds_type_name` and :func:`type_hash`. Tests compare the hashes with those a Jazzy install
publishes.
"""

from __future__ import annotations

from functools import cache, lru_cache
from typing import Any

from drillstring_common.errors import UnknownNameError

#: Services the rig serves (the parameter services every ROS node has), as
#: ``name -> (request fields, response fields)`` in ``.msg`` syntax; types of the same package
#: are named without it, as in the ``.srv`` files.
SERVICES: dict[str, tuple[str, str]] = {
    "rcl_interfaces/srv/ListParameters": (
        "uint64 DEPTH_RECURSIVE=0\nstring[] prefixes\nuint64 depth",
        "ListParametersResult result",
    ),
    "rcl_interfaces/srv/GetParameters": ("string[] names", "ParameterValue[] values"),
    "rcl_interfaces/srv/SetParameters": ("Parameter[] parameters", "SetParametersResult[] results"),
    "rcl_interfaces/srv/SetParametersAtomically": (
        "Parameter[] parameters",
        "SetParametersResult result",
    ),
    "rcl_interfaces/srv/DescribeParameters": (
        "string[] names",
        "ParameterDescriptor[] descriptors",
    ),
    "rcl_interfaces/srv/GetParameterTypes": ("string[] names", "uint8[] types"),
}

#: Every message type the rig publishes, subscribes, records or serves.
RIG_TYPES: tuple[str, ...] = (
    "std_msgs/msg/Float64",
    "std_msgs/msg/Bool",
    "std_msgs/msg/Float64MultiArray",
    "std_msgs/msg/Header",
    "sensor_msgs/msg/JointState",
    "rosgraph_msgs/msg/Clock",
    "diagnostic_msgs/msg/DiagnosticArray",
    "rmw_dds_common/msg/ParticipantEntitiesInfo",
    "rcl_interfaces/msg/Log",
    "rcl_interfaces/msg/ParameterEvent",
    *(f"{srv}_{half}" for srv in SERVICES for half in ("Request", "Response")),
)


def _with_package(value: Any, package: str) -> Any:
    """rosbags' parser files a type of a ``srv`` text under ``pkg/srv/msg/``: point it at the
    package's ``msg`` folder, where the ``.srv`` file's bare type names live."""
    if isinstance(value, (tuple, list)):
        return type(value)(_with_package(v, package) for v in value)
    if isinstance(value, str):
        return value.replace(f"{package}/srv/msg/", f"{package}/msg/")
    return value


def _char_as_uint8(value: Any) -> Any:
    if isinstance(value, (tuple, list)):
        if len(value) == 2 and value[0] == "char" and isinstance(value[1], int):
            return ("uint8", value[1])
        return type(value)(_char_as_uint8(v) for v in value)
    return value


@lru_cache(maxsize=1)
def typestore() -> Any:
    """The Jazzy type store with :data:`SERVICES` added and ``char`` as ``uint8``."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    added: dict[str, Any] = {}
    for name, (request, response) in SERVICES.items():
        package = name.split("/")[0]
        for half, text in (("Request", request), ("Response", response)):
            full = f"{name}_{half}"
            (defs,) = get_types_from_msg(text, full).values()
            added[full] = _with_package(defs, package)
    store.register(added)
    for name, (consts, fields_) in list(store.fielddefs.items()):
        store.fielddefs[name] = (consts, _char_as_uint8(fields_))
    return store


def _check(type_name: str) -> str:
    parts = type_name.split("/") if isinstance(type_name, str) else []
    if len(parts) != 3 or parts[1] not in ("msg", "srv") or not all(parts):
        raise UnknownNameError(
            f"message type {type_name!r}: expected 'pkg/msg/Name', e.g. 'std_msgs/msg/Float64'"
        )
    if type_name not in typestore().fielddefs:
        raise UnknownNameError(f"message type {type_name!r} is not a known Jazzy message type")
    return type_name


def fields(type_name: str) -> tuple[list[tuple[str, str, Any]], list[tuple[str, Any]]]:
    """``(constants, fields)`` of a type in rosbags' field-definition form.

    Constants are ``(name, base type, value)``; fields ``(name, (node type, spec))``.
    """
    return typestore().fielddefs[_check(type_name)]


def dependencies(type_name: str) -> list[str]:
    """``type_name`` and every type its fields use, each once, dependencies first."""
    from rosbags.typesys.base import Nodetype

    order: list[str] = []

    def visit(name: str) -> None:
        if name in order:
            return
        for _fname, (kind, spec) in fields(name)[1]:
            if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
                kind, spec = spec[0]
            if kind == Nodetype.NAME:
                visit(spec)
        order.append(name)

    visit(type_name)
    return order


def dds_type_name(type_name: str) -> str:
    """``std_msgs/msg/Float64`` -> ``std_msgs::msg::dds_::Float64_`` (the ROS 2 DDS mapping);
    service halves keep ``srv``: ``rcl_interfaces::srv::dds_::GetParameters_Request_``."""
    pkg, sub, name = _check(type_name).split("/")
    return f"{pkg}::{sub}::dds_::{name}_"


@cache
def msgdef(type_name: str) -> str:
    """rosbag2 ``ros2msg`` schema text: the .msg text, then each dependency after a ``=`` rule."""
    text, _md5 = typestore().generate_msgdef(_check(type_name), ros_version=2)
    return text


@cache
def type_hash(type_name: str) -> str:
    """REP-2011 type hash, ``RIHS01_<64 hex>``, as a Jazzy install computes it."""
    return typestore().hash_rihs01(_check(type_name))


def schema_name(type_name: str) -> str:
    """rosbag2 MCAP schema name: ``std_msgs/msg/Float64`` (the full name, as rosbag2 writes it)."""
    return _check(type_name)
