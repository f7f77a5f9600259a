"""ROS 2 message type metadata: DDS type names, rosbag2 schema text, REP-2011 hashes.

The definitions come from ``rosbags``' Jazzy type store, so the schema text
and ``RIHS01_`` hashes are those a Jazzy install publishes; nothing here is
hand-copied.
"""

from __future__ import annotations

from functools import cache, lru_cache

from drillstring_sim.errors import UnknownNameError

#: Every message type the rig publishes or records.
RIG_TYPES: tuple[str, ...] = (
    "std_msgs/msg/Float64",
    "std_msgs/msg/Bool",
    "std_msgs/msg/Float64MultiArray",
    "std_msgs/msg/MultiArrayLayout",
    "std_msgs/msg/MultiArrayDimension",
    "std_msgs/msg/Header",
    "builtin_interfaces/msg/Time",
    "sensor_msgs/msg/JointState",
    "rosgraph_msgs/msg/Clock",
    "diagnostic_msgs/msg/DiagnosticArray",
    "diagnostic_msgs/msg/DiagnosticStatus",
    "diagnostic_msgs/msg/KeyValue",
    "rmw_dds_common/msg/ParticipantEntitiesInfo",
    "rmw_dds_common/msg/NodeEntitiesInfo",
    "rmw_dds_common/msg/Gid",
)


@lru_cache(maxsize=1)
def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def _check(type_name: str) -> str:
    parts = type_name.split("/")
    if len(parts) != 3 or parts[1] != "msg" or not all(parts):
        raise UnknownNameError(
            f"message type {type_name!r}: expected 'pkg/msg/Name', e.g. 'std_msgs/msg/Float64'"
        )
    if type_name not in _typestore().types:
        raise UnknownNameError(f"message type {type_name!r} is not a known Jazzy message type")
    return type_name


def dds_type_name(type_name: str) -> str:
    """``std_msgs/msg/Float64`` -> ``std_msgs::msg::dds_::Float64_`` (the ROS 2 DDS mapping)."""
    pkg, sub, name = _check(type_name).split("/")
    return f"{pkg}::{sub}::dds_::{name}_"


@cache
def msgdef(type_name: str) -> str:
    """rosbag2 ``ros2msg`` schema text: the .msg text, then each dependency after a ``=`` rule."""
    text, _md5 = _typestore().generate_msgdef(_check(type_name), ros_version=2)
    return text


@cache
def type_hash(type_name: str) -> str:
    """REP-2011 type hash, ``RIHS01_<64 hex>``."""
    return _typestore().hash_rihs01(_check(type_name))


def schema_name(type_name: str) -> str:
    """rosbag2 MCAP schema name: ``std_msgs/msg/Float64`` (the full name, as rosbag2 writes it)."""
    return _check(type_name)
