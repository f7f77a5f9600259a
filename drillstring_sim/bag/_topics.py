"""A bag's topics, shared by both bag writers: rosbag2 channel metadata, one schema per type.

A topic is registered once: its schema (``pkg/msg/Type``, ``ros2msg``, the full msgdef text)
once per type, its channel with ``offered_qos_profiles`` and ``topic_type_hash`` metadata
(``shared/design/ros2_interop.md``). Registering the same topic again with the same type and
QoS returns the same channel; with another type or QoS it is an error.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Protocol

from drillstring_common.errors import BagError, ParameterError, UnknownNameError
from drillstring_common.ros.names import validate_full_topic_name
from drillstring_common.ros.qos import QosProfile
from drillstring_common.ros.typesupport import msgdef, schema_name, type_hash
from drillstring_sim.bag.qos_yaml import dump_offered_qos


class McapSink(Protocol):
    """What registers schemas and channels in an MCAP file (``mcap.writer.Writer`` does)."""

    def register_schema(self, name: str, encoding: str, data: bytes) -> int: ...

    def register_channel(
        self, topic: str, message_encoding: str, schema_id: int, metadata: dict[str, str]
    ) -> int: ...


def topic_entry(
    topic: str, type_name: str, qos: QosProfile | Iterable[QosProfile]
) -> tuple[str, str, str, bytes, dict[str, str]]:
    """``(topic, schema name, schema encoding, schema data, channel metadata)`` of a ROS topic.

    Raises
    ------
    ParameterError
        If ``topic`` is not a fully qualified ROS name or ``qos`` holds a non-profile.
    UnknownNameError
        If ``type_name`` is not a known message type.
    """
    validate_full_topic_name(topic)  # rcl's rules, as ros2 bag record has them
    profiles = [qos] if isinstance(qos, QosProfile) else list(qos)
    for p in profiles:
        if not isinstance(p, QosProfile):
            raise ParameterError(f"qos {p!r} for {topic}: must be a QosProfile")
    metadata = {
        "offered_qos_profiles": dump_offered_qos(profiles),
        "topic_type_hash": type_hash(type_name),
    }
    return topic, schema_name(type_name), "ros2msg", msgdef(type_name).encode(), metadata


class TopicTable:
    """Channels by topic and schemas by content, registered in ``sink`` once each."""

    def __init__(self, sink: McapSink) -> None:
        self._sink = sink
        self._schemas: dict[tuple[str, str, bytes], int] = {}
        self._channels: dict[str, tuple[int, str, str, dict[str, str]]] = {}

    def __len__(self) -> int:
        return len(self._channels)

    def register(
        self,
        topic: str,
        schema: str,
        schema_encoding: str,
        schema_data: bytes,
        metadata: Mapping[str, str],
        message_encoding: str = "cdr",
    ) -> int:
        """The channel id of ``topic``, registering schema and channel on first use.

        Raises
        ------
        BagError
            If the encoding is not ``cdr``, or the topic is registered with another type or
            metadata. ``OSError`` from the sink propagates.
        """
        if message_encoding != "cdr":
            raise BagError(
                f"topic {topic}: message encoding {message_encoding!r}; rosbag2 needs every "
                "channel in one serialization format, 'cdr'"
            )
        known = self._channels.get(topic)
        if known is not None:
            if known[1:] == (schema, message_encoding, dict(metadata)):
                return known[0]
            raise BagError(
                f"topic {topic} is already registered with type {known[1]} and other QoS or "
                f"hash; cannot register it again as {schema}"
            )
        key = (schema, schema_encoding, schema_data)
        schema_id = self._schemas.get(key)
        if schema_id is None:
            schema_id = self._sink.register_schema(schema, schema_encoding, schema_data)
            self._schemas[key] = schema_id
        channel_id = self._sink.register_channel(
            topic, message_encoding, schema_id, dict(metadata)
        )
        self._channels[topic] = (channel_id, schema, message_encoding, dict(metadata))
        return channel_id

    def described(self) -> dict[str, tuple[str, dict[str, str]]]:
        """topic -> (type name, channel metadata), in registration order (for the rosbag2
        metadata record)."""
        return {topic: (schema, meta) for topic, (_id, schema, _enc, meta)
                in self._channels.items()}

    def topic_of(self) -> dict[int, str]:
        """channel id -> topic."""
        return {cid: topic for topic, (cid, *_rest) in self._channels.items()}

    def channel_id(self, topic: str) -> int:
        """The id of a registered topic.

        Raises
        ------
        UnknownNameError
            If the topic was not registered.
        """
        try:
            return self._channels[topic][0]
        except (KeyError, TypeError):
            raise UnknownNameError(
                f"topic {topic!r} is not registered in this bag; call add_topic first"
            ) from None
