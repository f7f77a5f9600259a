"""The rig's QoS profiles, in ROS terms; the one place they are defined.

Backends map these to DDS (``drillstring_sim.ros.dds``) or rclpy QoS, and the
bag writer maps them to rosbag2's ``offered_qos_profiles``. Values follow
rmw's defaults (see ``shared/design/ros2_interop.md``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

History = Literal["keep_last", "keep_all"]
Reliability = Literal["reliable", "best_effort"]
Durability = Literal["volatile", "transient_local"]


@dataclass(frozen=True)
class QosProfile:
    """A ROS 2 QoS profile (deadline, lifespan and liveliness are always rmw defaults).

    Attributes
    ----------
    history : "keep_last" or "keep_all"
    depth : int
        History depth (samples); ignored for keep_all.
    reliability : "reliable" or "best_effort"
    durability : "volatile" or "transient_local"
    """

    history: History
    depth: int
    reliability: Reliability
    durability: Durability

    def __post_init__(self) -> None:
        if self.history not in ("keep_last", "keep_all"):
            raise ValueError(f"QoS history {self.history!r}: must be keep_last or keep_all")
        if self.reliability not in ("reliable", "best_effort"):
            raise ValueError(f"QoS reliability {self.reliability!r}: must be reliable or best_effort")
        if self.durability not in ("volatile", "transient_local"):
            raise ValueError(f"QoS durability {self.durability!r}: must be volatile or transient_local")
        if self.history == "keep_last" and self.depth < 1:
            raise ValueError(f"QoS depth {self.depth!r}: keep_last needs depth >= 1")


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
