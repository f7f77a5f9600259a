"""The ``rosbag2`` metadata record a Jazzy ``ros2 bag record`` writes into its MCAP files.

``ros2 bag info`` and ``ros2 bag play`` of a bare ``.mcap`` read the bag's description from
this record (name ``rosbag2``, key ``serialized_metadata``: the ``BagMetadata`` YAML, version
9, as in a bag directory's ``metadata.yaml``); without it ``ros2 bag info`` shows "ROS Distro:
unknown". Jazzy's reader needs every key, so all of them are written: storage, duration,
start, counts, each topic with its type, serialization format, offered QoS profiles (a list of
maps, the same nine keys as the channel metadata) and type hash, compression, the file list,
``custom_data`` and ``ros_distro``. The layout was read off a bag a Jazzy install recorded.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import yaml

NAME = "rosbag2"
KEY = "serialized_metadata"
VERSION = 9
ROS_DISTRO = "jazzy"
#: rosbag2's "no messages" start time (int64 max).
_NO_START = 2**63 - 1


@dataclass(frozen=True)
class TopicRecord:
    """One channel as the metadata describes it.

    Attributes
    ----------
    topic, type_name : str
    offered_qos_yaml : str
        The channel's ``offered_qos_profiles`` text.
    type_hash : str
        ``RIHS01_...``.
    message_count : int
    """

    topic: str
    type_name: str
    offered_qos_yaml: str
    type_hash: str
    message_count: int


def serialized_metadata(file_name: str, topics: Sequence[TopicRecord], start_ns: int | None,
                        end_ns: int | None) -> str:
    """The ``BagMetadata`` YAML for a one-file bag named ``file_name``.

    ``start_ns`` / ``end_ns`` are the first and last log times (None for a bag with no
    message).
    """
    count = sum(t.message_count for t in topics)
    start = _NO_START if start_ns is None else int(start_ns)
    duration = 0 if start_ns is None or end_ns is None else int(end_ns) - int(start_ns)
    doc = {
        "version": VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.topic,
                    "type": t.type_name,
                    "serialization_format": "cdr",
                    "offered_qos_profiles": yaml.safe_load(t.offered_qos_yaml) or [],
                    "type_description_hash": t.type_hash,
                },
                "message_count": t.message_count,
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [{"path": file_name, "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration}, "message_count": count}],
        "custom_data": None,
        "ros_distro": ROS_DISTRO,
    }
    return yaml.safe_dump(doc, sort_keys=False, default_flow_style=False)


def record(file_name: str, channels: Mapping[str, tuple[str, Mapping[str, str]]],
           counts: Mapping[str, int], start_ns: int | None, end_ns: int | None
           ) -> dict[str, str]:
    """The record's data: ``channels`` is topic -> (type name, channel metadata), in channel
    order; ``counts`` messages per topic."""
    topics = [TopicRecord(topic, type_name, meta.get("offered_qos_profiles", "[]"),
                          meta.get("topic_type_hash", ""), int(counts.get(topic, 0)))
              for topic, (type_name, meta) in channels.items()]
    return {KEY: serialized_metadata(file_name, topics, start_ns, end_ns)}
