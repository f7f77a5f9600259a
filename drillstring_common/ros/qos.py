"""The rig's QoS profiles, in ROS terms; the one place they are defined.

Backends map these to DDS (``drillstring_common.ros.dds``) or rclpy QoS, and the
bag writer maps them to rosbag2's ``offered_qos_profiles``. Values follow
rmw's defaults (see ``shared/design/ros2_interop.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from drillstring_common.errors import ParameterError

History = Literal["keep_last", "keep_all"]
Reliability = Literal["reliable", "best_effort"]
Durability = Literal["volatile", "transient_local"]


@dataclass(frozen=True)
class QosProfile:
    """A ROS 2 QoS profile (deadline and liveliness are always rmw defaults).

    Attributes
    ----------
    history : "keep_last" or "keep_all"
    depth : int
        History depth (samples); ignored for keep_all.
    reliability : "reliable" or "best_effort"
    durability : "volatile" or "transient_local"
    lifespan : float, s
        How long a sample stays valid in a writer's history (``inf``, the rmw default, =
        forever); ``/rosout`` keeps 10 s of late-joiner history.
    """

    history: History
    depth: int
    reliability: Reliability
    durability: Durability
    lifespan: float = math.inf

    def __post_init__(self) -> None:
        if self.history not in ("keep_last", "keep_all"):
            raise ParameterError(f"QoS history {self.history!r}: must be keep_last or keep_all")
        if self.reliability not in ("reliable", "best_effort"):
            raise ParameterError(
                f"QoS reliability {self.reliability!r}: must be reliable or best_effort")
        if self.durability not in ("volatile", "transient_local"):
            raise ParameterError(
                f"QoS durability {self.durability!r}: must be volatile or transient_local")
        if self.history == "keep_last" and self.depth < 1:
            raise ParameterError(f"QoS depth {self.depth!r}: keep_last needs depth >= 1")
        if not self.lifespan > 0:
            raise ParameterError(f"QoS lifespan {self.lifespan!r} s: must be > 0 (inf = forever)")


#: rclcpp/rclpy default for publishers and subscriptions.
DEFAULT = QosProfile("keep_last", 10, "reliable", "volatile")
#: ``rclpy.qos.qos_profile_sensor_data``.
SENSOR_DATA = QosProfile("keep_last", 5, "best_effort", "volatile")
#: What rclcpp/rclpy's time source subscribes ``/clock`` with.
CLOCK = QosProfile("keep_last", 1, "best_effort", "volatile")
#: Latched setpoints (WOB, controller enable): late joiners get the last value.
LATCHED = QosProfile("keep_last", 1, "reliable", "transient_local")
#: ``ros_discovery_info`` as rmw_dds_common writes it.
DISCOVERY_WRITER = QosProfile("keep_last", 1, "reliable", "transient_local")
#: ``ros_discovery_info`` readers keep every participant's snapshot.
DISCOVERY_READER = QosProfile("keep_all", 1, "reliable", "transient_local")
#: ``rmw_qos_profile_parameters``: the parameter services' request and reply topics.
PARAMETERS = QosProfile("keep_last", 1000, "reliable", "volatile")
#: ``rmw_qos_profile_parameter_events``: ``/parameter_events``.
PARAMETER_EVENTS = QosProfile("keep_last", 1000, "reliable", "volatile")
#: What rcl offers on ``/rosout``: late joiners get the last 10 s of logs.
ROSOUT = QosProfile("keep_last", 1000, "reliable", "transient_local", lifespan=10.0)


def lossless(offered: QosProfile) -> QosProfile:
    """The reader QoS that matches a publisher offering ``offered`` and never drops.

    Reliability and durability as offered (a RELIABLE reader does not match a BEST_EFFORT
    writer, a TRANSIENT_LOCAL reader does not match a VOLATILE one; TRANSIENT_LOCAL fetches
    the latched value), history KEEP_ALL so a slow take loop queues instead of losing.
    """
    return QosProfile("keep_all", max(offered.depth, 1), offered.reliability, offered.durability)


def accepts(request: QosProfile, offer: QosProfile) -> bool:
    """Whether a reader requesting ``request`` matches a writer offering ``offer``.

    DDS's request/offer rule for the two policies that decide it here: a RELIABLE reader needs
    a RELIABLE writer, a TRANSIENT_LOCAL reader a TRANSIENT_LOCAL writer; the reverse pairs
    match (a BEST_EFFORT reader takes a RELIABLE writer's samples, a VOLATILE reader a latched
    writer's new ones).
    """
    reliability = request.reliability == "best_effort" or offer.reliability == "reliable"
    durability = request.durability == "volatile" or offer.durability == "transient_local"
    return reliability and durability


def adapt_to_offers(offers: list[QosProfile], default: QosProfile = DEFAULT) -> QosProfile:
    """One profile that matches every offer, as rosbag2 adapts its recorder's subscriptions and
    its player's publishers: RELIABLE only if every offer is, TRANSIENT_LOCAL only if every
    offer is, the first offer's history; ``default`` when there is no offer."""
    if not offers:
        return default
    first = offers[0]
    return QosProfile(
        first.history, first.depth,
        "reliable" if all(o.reliability == "reliable" for o in offers) else "best_effort",
        "transient_local" if all(o.durability == "transient_local" for o in offers)
        else "volatile")
