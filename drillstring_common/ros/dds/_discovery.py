"""``ros_discovery_info``: how ROS 2 tools learn which nodes own which DDS endpoints.

rmw_dds_common's graph cache: each participant publishes one ``ParticipantEntitiesInfo``
(its gid, and per node the namespace, name and the gids of the node's readers and writers)
on the un-prefixed topic ``ros_discovery_info``, RELIABLE + TRANSIENT_LOCAL + KEEP_LAST 1,
and re-publishes the whole snapshot whenever a node or endpoint comes or goes. A gid is the
entity's 16-byte DDS GUID (rmw_cyclonedds copies ``dds_guid_t.v``; ``Entity.guid.bytes``).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic

from drillstring_common.ros import msgs
from drillstring_common.ros.dds._qos import endpoint_qos
from drillstring_common.ros.qos import DISCOVERY_WRITER

TOPIC = "ros_discovery_info"
TYPE_NAME = "rmw_dds_common/msg/ParticipantEntitiesInfo"

#: (namespace, name, reader gids, writer gids) of one node.
NodeRecord = tuple[str, str, Sequence[bytes], Sequence[bytes]]


def gid_of(entity: object) -> bytes:
    """The rmw gid of a Cyclone entity: its 16 GUID bytes."""
    return entity.guid.bytes  # type: ignore[attr-defined]


class GraphAnnouncer:
    """Publishes this participant's node snapshot on ``ros_discovery_info``."""

    def __init__(self, participant: DomainParticipant) -> None:
        self.gid = gid_of(participant)
        topic = Topic(participant, TOPIC, msgs.ParticipantEntitiesInfo)
        self.writer = DataWriter(participant, topic, endpoint_qos(DISCOVERY_WRITER, TYPE_NAME))

    def publish(self, nodes: Iterable[NodeRecord]) -> msgs.ParticipantEntitiesInfo:
        """Publish the whole snapshot; returns the message sent."""
        info = msgs.ParticipantEntitiesInfo(
            gid=msgs.Gid(data=self.gid),
            node_entities_info_seq=[
                msgs.NodeEntitiesInfo(
                    node_namespace=namespace,
                    node_name=name,
                    reader_gid_seq=[msgs.Gid(data=g) for g in readers],
                    writer_gid_seq=[msgs.Gid(data=g) for g in writers],
                )
                for namespace, name, readers, writers in nodes
            ],
        )
        self.writer.write(info)
        return info
