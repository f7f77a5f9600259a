"""The Cyclone DDS backend: ROS 2 nodes, publishers and subscriptions without rclpy.

One :class:`DdsTransport` is one DDS participant (as one rclpy context is for rmw), holding
any number of nodes. Endpoints follow the ROS 2 DDS mapping (``rt`` + absolute topic,
``pkg::msg::dds_::Name_`` types, XCDR1, rmw's QoS), and the node graph is announced on
``ros_discovery_info``, so ``ros2 node list`` / ``ros2 topic info -v`` on a Jazzy machine show
these nodes like any other.

Spinning waits on one WaitSet holding a ReadCondition per subscription and a GuardCondition
for :meth:`DdsTransport.interrupt`, and runs callbacks in the caller's thread.
"""

from __future__ import annotations

import atexit
import logging
import threading
import time
import weakref
from dataclasses import dataclass
from typing import Any

from cyclonedds.core import (
    DDSException,
    GuardCondition,
    InstanceState,
    ReadCondition,
    SampleState,
    ViewState,
    WaitSet,
)
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from drillstring_sim.errors import ParameterError, TransportError
from drillstring_sim.ros import codec, msgs, names
from drillstring_sim.ros.dds import config
from drillstring_sim.ros.dds._discovery import GraphAnnouncer, gid_of
from drillstring_sim.ros.dds._qos import endpoint_qos, participant_qos
from drillstring_sim.ros.dds._raw import check_classic_cdr, take_raw, write_raw
from drillstring_sim.ros.qos import QosProfile
from drillstring_sim.ros.transport import (
    Callback,
    Node,
    Publisher,
    Subscription,
    Transport,
    resolve_domain_id,
)

_log = logging.getLogger(__name__)
_ANY_STATE = SampleState.Any | ViewState.Any | InstanceState.Any
#: Samples taken per subscription per dispatch; the spin loop comes back for more.
_TAKE_BATCH = 256
#: Longest single WaitSet wait (ns): Python handles Ctrl-C only between waits.
_MAX_WAIT_NS = 1_000_000_000


# Transports still open at interpreter exit are closed then, so peers see this participant
# leave at once instead of after its 10 s liveliness lease.
_open_transports: weakref.WeakSet[DdsTransport] = weakref.WeakSet()


@atexit.register
def _close_all() -> None:
    for transport in list(_open_transports):
        transport.close()


@dataclass(frozen=True)
class RawSample:
    """What a raw subscription's callback gets (see :meth:`DdsNode.create_raw_subscription`).

    Attributes
    ----------
    data : bytes
        The sample as it arrived: classic CDR with its 4-byte header (possibly zero-padded
        to a multiple of 4 bytes by the writer).
    source_timestamp_ns : int
        The writer's timestamp, ns since the Unix epoch.
    """

    data: bytes
    source_timestamp_ns: int


def _delete(entity: Any) -> None:
    # cyclonedds deletes the C entity only in __del__ (at garbage collection); do it now so
    # remote peers see the endpoint leave at once. A later __del__ is then a no-op.
    try:
        entity.__del__()
    except DDSException:  # already gone with its parent
        pass


class DdsPublisher(Publisher):
    """A DDS DataWriter for one ROS topic (see :class:`~drillstring_sim.ros.transport.Publisher`)."""

    def __init__(self, node: DdsNode, topic: str, type_name: str, qos: QosProfile) -> None:
        self.topic, self.type_name, self.qos = topic, type_name, qos
        self._node = node
        self._cls = msgs.message_class(type_name)
        dds_topic = node._transport._topic(topic, type_name)
        try:
            self._writer = DataWriter(
                node._transport._participant, dds_topic, endpoint_qos(qos, type_name)
            )
        except DDSException as exc:
            raise TransportError(f"cannot create DDS writer on {topic!r}: {exc}") from exc
        self.gid = gid_of(self._writer)
        self._closed = False
        self._fast = codec.has_fast_encoder(self._cls)

    def _send(self, msg: Any) -> None:
        if self._fast:  # the hot types: the project's own XCDR1 encoder, same bytes, 5x faster
            write_raw(self._writer._ref, codec.encode(msg))
            return
        try:
            self._writer.write(msg)
        except DDSException as exc:
            raise TransportError(f"DDS write on {self.topic!r} failed: {exc}") from exc
        except Exception as exc:  # cyclonedds raises a bare Exception for a bad field value
            raise ParameterError(
                f"cannot publish {msg!r} on {self.topic!r}: a field does not fit its type ({exc})"
            ) from exc

    def publish_raw(self, data: bytes) -> None:
        """Send already-serialized classic CDR (header included), e.g. bytes from a bag.

        DDS backend only. The bytes are not decoded; Cyclone checks them against the type.

        Raises
        ------
        ParameterError
            If ``data`` does not start with a classic CDR (XCDR1) header.
        TransportError
            If the publisher is closed or Cyclone rejects the sample.
        """
        check_classic_cdr(data, f"raw sample for {self.topic!r}")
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
        _delete(self._writer)

    def __repr__(self) -> str:
        return f"<DdsPublisher {self.topic} [{self.type_name}]>"


class DdsSubscription(Subscription):
    """A DDS DataReader for one ROS topic (see
    :class:`~drillstring_sim.ros.transport.Subscription`)."""

    def __init__(
        self,
        node: DdsNode,
        topic: str,
        type_name: str,
        qos: QosProfile,
        callback: Callback,
        *,
        raw: bool = False,
    ) -> None:
        if not callable(callback):
            raise ParameterError(f"subscription callback for {topic!r} must be callable")
        self.topic, self.type_name, self.qos = topic, type_name, qos
        self.received_count = 0
        self.invalid_count = 0
        self._node = node
        self._callback = callback
        self._raw = raw
        self._logged_malformed = False
        transport = node._transport
        dds_topic = transport._topic(topic, type_name)
        try:
            self._reader = DataReader(
                transport._participant, dds_topic, endpoint_qos(qos, type_name)
            )
            self._condition = ReadCondition(self._reader, _ANY_STATE)
        except DDSException as exc:
            raise TransportError(f"cannot create DDS reader on {topic!r}: {exc}") from exc
        self._reader_ref = self._reader._ref
        self.gid = gid_of(self._reader)
        self._closed = False

    def _drain(self) -> int:
        """Take what is waiting and run the callback per valid message; returns callbacks run."""
        samples = take_raw(self._reader_ref, _ANY_STATE, _TAKE_BATCH)
        delivered = 0
        for data, valid, source_ns in samples:
            if self._closed:
                break
            if not valid:  # a writer unregistered/disposed: state change only, no data
                self.invalid_count += 1
                continue
            try:
                if self._raw:
                    check_classic_cdr(data, f"sample on {self.topic!r}")
                    msg = RawSample(data, source_ns)
                else:
                    msg = codec.decode(self.type_name, data)
            except ParameterError as exc:
                self.invalid_count += 1
                if not self._logged_malformed:
                    self._logged_malformed = True
                    _log.warning("dropping malformed sample on %s: %s", self.topic, exc)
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
        _delete(self._reader)

    def __repr__(self) -> str:
        return f"<DdsSubscription {self.topic} [{self.type_name}]>"


class DdsNode(Node):
    """A ROS node on a :class:`DdsTransport` (see :class:`~drillstring_sim.ros.transport.Node`)."""

    _transport: DdsTransport

    def __init__(self, transport: DdsTransport, name: str, namespace: str) -> None:
        super().__init__(transport, name, namespace)
        self._publishers: list[DdsPublisher] = []
        self._subscriptions: list[DdsSubscription] = []
        self._closed = False

    def _check_open(self) -> None:
        if self._closed:
            raise TransportError(f"node {self.fully_qualified_name} is closed")

    def create_publisher(self, topic: str, msg_type_name: str, qos: QosProfile) -> DdsPublisher:
        self._check_open()
        pub = DdsPublisher(self, self.resolve_topic_name(topic), msg_type_name, qos)
        self._publishers.append(pub)
        self._transport._announce()
        return pub

    def create_subscription(
        self, topic: str, msg_type_name: str, qos: QosProfile, callback: Callback
    ) -> DdsSubscription:
        self._check_open()
        sub = DdsSubscription(self, self.resolve_topic_name(topic), msg_type_name, qos, callback)
        self._subscriptions.append(sub)
        self._transport._attach(sub)
        self._transport._announce()
        return sub

    def create_raw_subscription(
        self, topic: str, msg_type_name: str, qos: QosProfile, callback: Callback
    ) -> DdsSubscription:
        """Like :meth:`create_subscription`, but ``callback`` gets a :class:`RawSample` (the
        CDR bytes as received and the source timestamp) instead of a decoded message.

        DDS backend only; for recorders. Samples without a classic CDR header are counted
        in ``invalid_count`` and dropped; the body is not decoded.
        """
        self._check_open()
        sub = DdsSubscription(
            self, self.resolve_topic_name(topic), msg_type_name, qos, callback, raw=True
        )
        self._subscriptions.append(sub)
        self._transport._attach(sub)
        self._transport._announce()
        return sub

    def _forget(self, endpoint: DdsPublisher | DdsSubscription) -> None:
        if isinstance(endpoint, DdsSubscription):
            self._subscriptions.remove(endpoint)
            self._transport._detach(endpoint)
        else:
            self._publishers.remove(endpoint)
        if not self._closed:
            self._transport._announce()

    def _record(self) -> tuple[str, str, list[bytes], list[bytes]]:
        return (
            self.namespace,
            self.name,
            [s.gid for s in self._subscriptions],
            [p.gid for p in self._publishers],
        )

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for endpoint in [*self._publishers, *self._subscriptions]:
            endpoint.close()
        self._transport._forget(self)


class DdsTransport(Transport):
    """ROS 2 over Cyclone DDS: one participant, any number of nodes.

    Parameters
    ----------
    domain_id : int, optional
        ROS domain id; default ``$ROS_DOMAIN_ID`` or 0.
    network : bool, optional
        ``True`` to use Cyclone's network defaults instead of loopback-only discovery
        (default: ``$DRILLSTRING_DDS_NETWORK``); a set ``CYCLONEDDS_URI`` always wins.
        See :mod:`drillstring_sim.ros.dds.config`.

    Attributes
    ----------
    config : ConfigChoice
        The Cyclone configuration in effect (``.source`` is "user", "network" or "loopback").
    participant_gid : bytes
        The participant's 16-byte GUID, as announced on ``ros_discovery_info``.
    """

    backend = "dds"

    def __init__(
        self,
        domain_id: int | None = None,
        *,
        network: bool | None = None,
    ) -> None:
        self.domain_id = resolve_domain_id(domain_id)
        self.config = config.ensure_domain(self.domain_id, network=network)
        try:
            self._participant = DomainParticipant(self.domain_id, qos=participant_qos())
            self._waitset = WaitSet(self._participant)
            self._guard = GuardCondition(self._participant)
            self._waitset.attach(self._guard)
            self._graph = GraphAnnouncer(self._participant)
        except DDSException as exc:
            raise TransportError(
                f"cannot join DDS domain {self.domain_id} ({self.config.source} config): {exc}"
            ) from exc
        self.participant_gid = self._graph.gid
        self._nodes: list[DdsNode] = []
        self._subs: tuple[DdsSubscription, ...] = ()
        self._topics: dict[str, tuple[Topic, str]] = {}
        self._lock = threading.Lock()
        self._closed = False
        _open_transports.add(self)
        self._announce()

    # --- entities ---------------------------------------------------------------------------

    def create_node(self, name: str, namespace: str = "/") -> DdsNode:
        if self._closed:
            raise TransportError("DDS transport is closed")
        node = DdsNode(self, name, namespace)
        self._nodes.append(node)
        self._announce()
        return node

    def _topic(self, ros_topic: str, type_name: str) -> Topic:
        known = self._topics.get(ros_topic)
        if known is not None:
            if known[1] != type_name:
                raise TransportError(
                    f"topic {ros_topic!r} already carries {known[1]} in this process; "
                    f"cannot also use it for {type_name}"
                )
            return known[0]
        topic = Topic(
            self._participant, names.dds_topic_name(ros_topic), msgs.message_class(type_name)
        )
        self._topics[ros_topic] = (topic, type_name)
        return topic

    def _attach(self, sub: DdsSubscription) -> None:
        self._waitset.attach(sub._condition)
        self._subs = (*self._subs, sub)

    def _detach(self, sub: DdsSubscription) -> None:
        self._waitset.detach(sub._condition)
        self._subs = tuple(s for s in self._subs if s is not sub)

    def _forget(self, node: DdsNode) -> None:
        self._nodes.remove(node)
        self._announce()

    def _announce(self) -> None:
        if self._closed:
            return
        with self._lock:
            self._graph.publish([node._record() for node in self._nodes])

    @property
    def nodes(self) -> tuple[DdsNode, ...]:
        """The open nodes, in creation order."""
        return tuple(self._nodes)

    # --- spinning ---------------------------------------------------------------------------

    def _dispatch(self) -> int:
        count = 0
        for sub in self._subs:  # a snapshot: callbacks may add or close subscriptions
            if not sub._closed:
                count += sub._drain()
        return count

    def _wait(self, deadline: float) -> int | None:
        """Wait for data until ``deadline``: callbacks run, or None once interrupted/expired."""
        remaining_ns = int((deadline - time.monotonic()) * 1e9)
        if remaining_ns <= 0:
            return None
        if not self._waitset.wait(min(remaining_ns, _MAX_WAIT_NS)):
            return 0
        # the guard condition is the interrupt flag itself: take() reads and resets it, so an
        # interrupt() racing with the wake-up is neither lost nor left set
        if self._guard.take():
            return None
        return self._dispatch()

    def spin_once(self, timeout_s: float = 0.0) -> int:
        self._check_open()
        count = self._dispatch()
        if count or timeout_s <= 0:
            return count
        deadline = time.monotonic() + timeout_s
        while not count:  # a data-less sample (writer gone) wakes the wait but runs nothing
            ran = self._wait(deadline)
            if ran is None:
                break
            count += ran
        return count

    def spin_until(self, deadline: float) -> int:
        self._check_open()
        wait = self._wait
        count = self._dispatch()
        while (ran := wait(deadline)) is not None:
            count += ran
        return count

    def interrupt(self) -> None:
        if not self._closed:
            self._guard.set(True)

    def _check_open(self) -> None:
        if self._closed:
            raise TransportError("DDS transport is closed")

    def close(self) -> None:
        if self._closed:
            return
        for node in list(self._nodes):
            node.close()
        self._closed = True
        _open_transports.discard(self)
        _delete(self._participant)  # deletes every reader, writer and condition with it

    def __repr__(self) -> str:
        state = "closed" if self._closed else f"{len(self._nodes)} nodes"
        return f"<DdsTransport domain {self.domain_id} ({self.config.source}), {state}>"
