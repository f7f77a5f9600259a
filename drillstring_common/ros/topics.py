"""The rig's topics: one table of relative names, types and QoS, shared by every node,
the offline simulator's bags, the recorder and replay.

Names are relative; they resolve under the node namespace (``/drillstring`` by
default), so ``joint_states`` becomes ``/drillstring/joint_states`` and a rig
started in ``/rig2`` keeps its traffic apart. ``/clock`` and ``/diagnostics``
are absolute, as ROS tools expect them.
"""

from __future__ import annotations

from dataclasses import dataclass

from drillstring_common.ros.qos import CLOCK, DEFAULT, LATCHED, QosProfile

DEFAULT_NAMESPACE = "/drillstring"
#: The rig's node names (the params file's node keys), and their names in the default
#: namespace (what a scenario's params file is read for, by rcl's node matching).
PLANT_NODE = "drillstring_plant"
CONTROLLER_NODE = "drillstring_controller"
#: The live views beside them (drillstring-foxglove, drillstring-console).
FOXGLOVE_NODE = "drillstring_foxglove"
CONSOLE_NODE = "drillstring_console"
PLANT_FQN = f"{DEFAULT_NAMESPACE}/{PLANT_NODE}"
CONTROLLER_FQN = f"{DEFAULT_NAMESPACE}/{CONTROLLER_NODE}"


@dataclass(frozen=True)
class TopicSpec:
    """A topic: relative (or absolute) ROS name, ROS type name, QoS its publisher offers."""

    name: str
    type_name: str
    qos: QosProfile

    def resolve(self, namespace: str = DEFAULT_NAMESPACE) -> str:
        """Fully qualified name under ``namespace``."""
        if self.name.startswith("/"):
            return self.name
        ns = namespace.rstrip("/")
        return f"{ns}/{self.name}"


JOINT_STATES = TopicSpec("joint_states", "sensor_msgs/msg/JointState", DEFAULT)
TABLE_VELOCITY = TopicSpec("table_velocity", "std_msgs/msg/Float64", DEFAULT)
BIT_VELOCITY = TopicSpec("bit_velocity", "std_msgs/msg/Float64", DEFAULT)
TABLE_TORQUE = TopicSpec("table_torque", "std_msgs/msg/Float64", DEFAULT)
WOB = TopicSpec("wob", "std_msgs/msg/Float64", LATCHED)
CONTROLLER_ENABLE = TopicSpec("controller/enable", "std_msgs/msg/Bool", LATCHED)
CONTROLLER_STATE = TopicSpec("controller/state", "std_msgs/msg/Float64MultiArray", DEFAULT)
#: drillstring-observer's bit-speed estimate (rad/s), one per joint_states sample.
BIT_VELOCITY_ESTIMATE = TopicSpec("bit_velocity_estimate", "std_msgs/msg/Float64", DEFAULT)
CLOCK_TOPIC = TopicSpec("/clock", "rosgraph_msgs/msg/Clock", CLOCK)
DIAGNOSTICS = TopicSpec("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", DEFAULT)
#: Lockstep peers (the launcher) ack sample t_k: header stamp = t_k, frame_id = peer name.
#: Infrastructure of the lockstep clock, so not in :data:`ALL_TOPICS`.
LOCKSTEP_ACK = TopicSpec("lockstep/ack", "std_msgs/msg/Header", DEFAULT)
#: The lockstep plant holds at sample t_k: it has the command, and some peer's acks do not
#: cover t_k yet (header stamp = t_k, frame_id = the plant's name). Latched, so a peer that
#: matches late still hears it; a peer that acks ahead learns from it where the plant is
#: without taking a message every step.
LOCKSTEP_HOLD = TopicSpec("lockstep/hold", "std_msgs/msg/Header", LATCHED)

#: What ``drillstring-sim`` writes: exactly what a recording of the live rig's plant holds.
PLANT_OUTPUTS = (JOINT_STATES, TABLE_VELOCITY, BIT_VELOCITY, TABLE_TORQUE, WOB)
#: Everything the recorder takes by default.
ALL_TOPICS = (
    JOINT_STATES,
    TABLE_VELOCITY,
    BIT_VELOCITY,
    TABLE_TORQUE,
    WOB,
    CONTROLLER_ENABLE,
    CONTROLLER_STATE,
    CLOCK_TOPIC,
    DIAGNOSTICS,
)
