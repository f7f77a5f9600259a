"""Publishers and subscriptions of the Cyclone DDS backend (one DataWriter / DataReader each).

Samples are moved as raw classic CDR (:mod:`drillstring_common.ros.dds._raw`) and coded by
:mod:`drillstring_common.ros.codec`, so every sample is decoded, checked and counted on its own.
"""

from __future__ import annotations

import logging
import time
from typing import Any

from cyclonedds.core import DDSException, ReadCondition
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader

from drillstring_common.errors import ParameterError, TransportError
from drillstring_common.ros import cdr, codec, msgs, names
from drillstring_common.ros.dds._discovery import gid_of
from drillstring_common.ros.dds._qos import endpoint_qos
from drillstring_common.ros.dds._raw import take_raw, write_raw
from drillstring_common.ros.endpoints import Callback, Publisher, Subscription
from drillstring_common.ros.qos import QosProfile

_log = logging.getLogger(__name__)
#: Samples taken per reader per dispatch; the spin loop comes back for more.
_TAKE_BATCH = 256


def delete_entity(entity: Any) -> None:
    """Delete a Cyclone entity now. cyclonedds deletes the C entity only in ``__del__`` (at
    garbage collection); doing it at once lets remote peers see the endpoint leave at once.
    A later ``__del__`` is then a no-op."""
    try:
        entity.__del__()
    except DDSException:  # already gone with its parent
        pass


class DdsPublisher(Publisher):
    """A DDS DataWriter for one ROS topic (see :class:`~drillstring_common.ros.endpoints.Publisher`)."""

    def __init__(self, node: Any, topic: str, type_name: str, qos: QosProfile) -> None:
        self.topic, self.type_name, self.qos = topic, type_name, qos
        self._node = node
        self._cls = msgs.message_class(type_name)
        codec.prepare(type_name)
        transport = node._transport
        dds_topic = transport._topic(names.dds_topic_name(topic), type_name)
        try:
            self._writer = DataWriter(transport._participant, dds_topic,
                                      endpoint_qos(qos, type_name))
        except DDSException as exc:
            raise TransportError(f"cannot create DDS writer on {topic!r}: {exc}") from exc
        self.gid = gid_of(self._writer)
        self._closed = False

    def _send(self, msg: Any) -> None:
        write_raw(self._writer._ref, codec.encode(msg))

    def publish_raw(self, data: bytes) -> None:
        """Send already-serialized classic CDR (header included), e.g. bytes from a bag.

        DDS backend only. The bytes are not decoded.

        Raises
        ------
        ParameterError
            If ``data`` does not start with a classic CDR (XCDR1) header.
        TransportError
            If the publisher is closed or Cyclone rejects the sample.
        """
        cdr.byte_order(data, f"raw sample for {self.topic!r}")
        if self._closed:
            raise TransportError(f"publisher on {self.topic!r} is closed")
        write_raw(self._writer._ref, data)

    def matched_count(self) -> int:
        if self._closed:
            return 0
        return self._writer.get_publication_matched_status().current_count

    def wait_for_acks(self, timeout_s: float) -> bool:
        if self._closed:
            raise TransportError(f"publisher on {self.topic!r} is closed")
        # DataWriter.wait_for_acks raises AttributeError on timeout in cyclonedds 11.0.1
        # (it compares with a name the Exception class lacks): call the C layer it wraps
        ret = self._writer._wait_for_acks(self._writer._ref, max(0, int(timeout_s * 1e9)))
        if ret == 0:
            return True
        if ret == DDSException.DDS_RETCODE_TIMEOUT:
            return False
        raise TransportError(f"DDS wait for acks on {self.topic!r} failed: {DDSException(ret)}")

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._node._forget(self)
        delete_entity(self._writer)

    def __repr__(self) -> str:
        return f"<DdsPublisher {self.topic} [{self.type_name}]>"


class _Reader:
    """One DataReader with its ReadCondition."""

    def __init__(self, transport: Any, topic: str, type_name: str, qos: QosProfile) -> None:
        dds_topic = transport._topic(names.dds_topic_name(topic), type_name)
        try:
            self.reader = DataReader(transport._participant, dds_topic,
                                     endpoint_qos(qos, type_name))
            self.condition = ReadCondition(self.reader, transport._any_state)
        except DDSException as exc:
            raise TransportError(f"cannot create DDS reader on {topic!r}: {exc}") from exc
        self.ref = self.reader._ref
        self.gid = gid_of(self.reader)


class DdsSubscription(Subscription):
    """A DDS DataReader for one ROS topic (see
    :class:`~drillstring_common.ros.endpoints.Subscription`)."""

    def __init__(self, node: Any, topic: str, type_name: str, qos: QosProfile,
                 callback: Callback, *, raw: bool = False) -> None:
        if not callable(callback):
            raise ParameterError(f"subscription callback for {topic!r} must be callable")
        self.topic, self.type_name, self.qos = topic, type_name, qos
        self.received_count = 0
        self.invalid_count = 0
        self._node = node
        self._callback = callback
        self._raw = raw
        if not raw:
            codec.prepare(type_name)
        self._any = node._transport._any_state
        self._readers = self._make_readers(node._transport)
        self.gids = [r.gid for r in self._readers]
        self.conditions = [r.condition for r in self._readers]
        self._closed = False

    def _make_readers(self, transport: Any) -> list[_Reader]:
        return [_Reader(transport, self.topic, self.type_name, self.qos)]

    @property
    def gid(self) -> bytes:
        """The rmw gid of the (first) reader."""
        return self.gids[0]

    def _take(self) -> list[tuple[bytes, bool, int, int]]:
        return take_raw(self._readers[0].ref, self._any, _TAKE_BATCH)

    def _drain(self) -> int:
        """Take what is waiting and run the callback per valid message; returns callbacks run."""
        delivered = 0
        for data, valid, source_ns, _handle in self._take():
            if self._closed:
                break
            if not valid:  # a writer unregistered/disposed: state change only, no data
                self.invalid_count += 1
                continue
            msg = self._decode_or_drop(data, source_ns)
            if msg is None:
                continue
            self.received_count += 1
            delivered += 1
            self._callback(msg)
        return delivered

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._node._forget(self)
        for r in self._readers:
            delete_entity(r.reader)

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.topic} [{self.type_name}]>"


class DdsSetpointSubscription(DdsSubscription):
    """A latched setpoint from latched and volatile publishers alike (see
    :meth:`~drillstring_common.ros.transport.Node.create_setpoint_subscription`).

    Two readers: TRANSIENT_LOCAL (matches latched writers and fetches their last value) and
    VOLATILE (matches every writer). A setpoint's newest value is the one that counts, so the
    two readers' samples are merged by source time and a sample no newer than the last one
    taken is dropped: the same sample through the second reader, or a latched value older
    than one already in force.
    """

    def __init__(self, node: Any, topic: str, type_name: str, qos: QosProfile,
                 callback: Callback) -> None:
        self._newest = -1  # source time of the newest sample taken, ns
        super().__init__(node, topic, type_name, qos, callback)

    def _make_readers(self, transport: Any) -> list[_Reader]:
        q = self.qos
        latched = QosProfile(q.history, q.depth, "reliable", "transient_local")
        volatile = QosProfile(q.history, q.depth, "reliable", "volatile")
        return [_Reader(transport, self.topic, self.type_name, p) for p in (latched, volatile)]

    def _take(self) -> list[tuple[bytes, bool, int, int]]:
        samples = [s for r in self._readers for s in take_raw(r.ref, self._any, _TAKE_BATCH)]
        samples.sort(key=lambda s: s[2])  # stable: a writer's samples keep their order
        out = []
        for sample in samples:
            if sample[1]:
                if sample[2] <= self._newest:
                    continue
                self._newest = sample[2]
            out.append(sample)
        return out


#: How often an adaptive subscription looks at discovery for new publishers, s.
_REFRESH_S = 0.2
#: Source times remembered per writer to recognise the same sample through a second reader.
_DUPLICATE_WINDOW = 4096


class DdsAdaptiveSubscription(DdsSubscription):
    """A recorder's subscription: its readers follow the publishers discovery finds, as
    rosbag2's recorder adapts its subscriptions (see :meth:`DdsNode.create_adaptive_subscription`).

    No reader until a publisher appears; then one requesting what every publisher known then
    offers (:func:`~drillstring_common.ros.qos.adapt_to_offers`: RELIABLE only if all are,
    TRANSIENT_LOCAL only if all are, so the latched value is fetched when every publisher
    latches). Beyond rosbag2, a publisher found later that no reader matches (a VOLATILE one
    beside a latched one, a BEST_EFFORT one beside reliable ones) gets a reader of its own
    kind, and a sample that reaches two readers is taken once (per writer and source time).
    Every reader keeps all samples (KEEP_ALL): a slow take loop queues, it does not drop.

    Attributes
    ----------
    offers : list of QosProfile
        What the publishers offered when the readers were made (for the bag's channel).
    """

    def __init__(self, node: Any, topic: str, type_name: str, callback: Callback,
                 *, raw: bool = True) -> None:
        self.offers: list[QosProfile] = []
        self._requests: list[QosProfile] = []
        self._recent: dict[int, tuple[set[int], list[int]]] = {}
        self._next_refresh = 0.0
        from drillstring_common.ros.qos import DEFAULT

        super().__init__(node, topic, type_name, DEFAULT, callback, raw=raw)

    def _make_readers(self, transport: Any) -> list[_Reader]:
        return []  # made as publishers are discovered

    def refresh(self) -> bool:
        """Make readers for publishers no reader matches yet; returns whether it made one."""
        from drillstring_common.ros.qos import accepts, adapt_to_offers, lossless

        transport = self._node._transport
        offers = transport.publications(self.topic)
        missing = [o for o in offers if not any(accepts(r, o) for r in self._requests)]
        if not missing:
            return False
        base = adapt_to_offers(missing if self._requests else offers)
        request = lossless(base)
        reader = _Reader(transport, self.topic, self.type_name, request)
        self._readers.append(reader)
        self._requests.append(request)
        self.offers = offers
        self.gids.append(reader.gid)
        self.conditions.append(reader.condition)
        transport._add_condition(reader.condition)
        return True

    def _take(self) -> list[tuple[bytes, bool, int, int]]:
        now = time.monotonic()
        if now >= self._next_refresh:
            self._next_refresh = now + _REFRESH_S
            if self.refresh():
                self._node._transport._announce()
        if len(self._readers) < 2:
            return super()._take() if self._readers else []
        samples = [s for r in self._readers for s in take_raw(r.ref, self._any, _TAKE_BATCH)]
        samples.sort(key=lambda s: s[2])
        out = []
        for sample in samples:
            _data, valid, source_ns, handle = sample
            if valid:
                seen, order = self._recent.setdefault(handle, (set(), []))
                if source_ns in seen:
                    continue
                seen.add(source_ns)
                order.append(source_ns)
                if len(order) > _DUPLICATE_WINDOW:
                    seen.discard(order.pop(0))
            out.append(sample)
        return out
