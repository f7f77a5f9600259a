"""The rig's vocabulary in rclpy's types and back: type support, QoS, parameter descriptors.

Used by :mod:`drillstring_common.ros.rclpy_backend` only; everything rclpy is imported inside
the functions, so importing this module needs no ROS install.
"""

from __future__ import annotations

import array
import math
from functools import cache
from typing import Any

from drillstring_common.ros.parameters import ParameterSpec
from drillstring_common.ros.qos import QosProfile


@cache
def type_support(type_name: str) -> type:
    """rclpy's generated class of a ROS type name (its type support)."""
    from rosidl_runtime_py.utilities import get_message

    return get_message(type_name)


def rclpy_qos(profile: QosProfile) -> Any:
    """The ``rclpy.qos.QoSProfile`` for one of the rig's profiles."""
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    extra = {}
    if math.isfinite(profile.lifespan):
        extra["lifespan"] = Duration(nanoseconds=round(profile.lifespan * 1e9))
    return QoSProfile(
        **extra,
        history=HistoryPolicy.KEEP_ALL
        if profile.history == "keep_all"
        else HistoryPolicy.KEEP_LAST,
        depth=profile.depth,
        reliability=ReliabilityPolicy.RELIABLE
        if profile.reliability == "reliable"
        else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL
        if profile.durability == "transient_local"
        else DurabilityPolicy.VOLATILE,
    )


def profile_of(q: Any) -> QosProfile:
    """The rig's :class:`QosProfile` of an rclpy ``QoSProfile`` (a discovered offer)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

    history = "keep_all" if q.history == HistoryPolicy.KEEP_ALL else "keep_last"
    reliable = q.reliability != ReliabilityPolicy.BEST_EFFORT
    latched = q.durability == DurabilityPolicy.TRANSIENT_LOCAL
    return QosProfile(history, max(1, int(q.depth)), "reliable" if reliable else "best_effort",
                      "transient_local" if latched else "volatile")


def rclpy_descriptor(spec: ParameterSpec) -> Any:
    """``rcl_interfaces.msg.ParameterDescriptor`` of a spec (units in the description)."""
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

    d = ParameterDescriptor(name=spec.name, type=spec.type, description=spec.description,
                            additional_constraints=spec.constraints, read_only=spec.read_only)
    if spec.range is not None:
        lo, hi, step = spec.range
        if isinstance(spec.default, float):
            d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                         to_value=float(hi), step=float(step))]
        else:
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi),
                                            step=int(step))]
    return d


def plain_value(value: Any) -> Any:
    """rclpy parameter values as the rig's plain Python values (lists, not arrays)."""
    if isinstance(value, (array.array, tuple)):
        return list(value)
    return value
