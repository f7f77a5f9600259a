"""The Cyclone DDS backend: ROS 2 nodes, topics, services, parameters and logs without rclpy.

One :class:`DdsTransport` is one DDS participant (as one rclpy context is for rmw), holding
any number of nodes. Endpoints follow the ROS 2 DDS mapping (``rt`` + absolute topic,
``pkg::msg::dds_::Name_`` types, XCDR1, rmw's QoS; services as ``rq``/``rr`` topic pairs), and
the node graph is announced on ``ros_discovery_info``, so ``ros2 node list``, ``ros2 topic
info -v``, ``ros2 node info`` and ``ros2 param`` on a Jazzy machine treat these nodes like any
other.

Spinning waits on one WaitSet holding a ReadCondition per reader and a GuardCondition for
:meth:`DdsTransport.interrupt`, and runs callbacks in the caller's thread.
"""

from __future__ import annotations

import atexit
import logging
import sys
import threading
import time
import weakref
from typing import Any

from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication
from cyclonedds.core import (
    DDSException,
    GuardCondition,
    InstanceState,
    SampleState,
    ViewState,
    WaitSet,
)
from cyclonedds.domain import DomainParticipant
from cyclonedds.topic import Topic

from drillstring_common.errors import TransportError
from drillstring_common.ros import msgs, names, qos, rosout, topics
from drillstring_common.ros.clock import NodeClock
from drillstring_common.ros.dds import config
from drillstring_common.ros.dds._discovery import GraphAnnouncer
from drillstring_common.ros.dds._pubsub import (
    DdsAdaptiveSubscription,
    DdsPublisher,
    DdsSetpointSubscription,
    DdsSubscription,
    delete_entity,
)
from drillstring_common.ros.dds._qos import participant_qos, profile_of
from drillstring_common.ros.dds._service import DdsClient, DdsService, Handler, service_id
from drillstring_common.ros.endpoints import Callback, RawSample
from drillstring_common.ros.parameters import (
    USE_SIM_TIME,
    OnChange,
    OnSet,
    ParameterSpec,
    ParameterTable,
    Value,
)
from drillstring_common.ros.qos import QosProfile
from drillstring_common.ros.ros_args import RosArgs
from drillstring_common.ros.transport import Node, Transport, resolve_domain_id

__all__ = ["DdsClient", "DdsNode", "DdsPublisher", "DdsService", "DdsSubscription", "DdsTransport",
           "RawSample"]

_log = logging.getLogger(__name__)
_ANY_STATE = SampleState.Any | ViewState.Any | InstanceState.Any
#: Longest single WaitSet wait (ns): Python handles Ctrl-C only between waits.
_MAX_WAIT_NS = 1_000_000_000


# Transports still open at interpreter exit are closed then, so peers see this participant
# leave at once instead of after its 10 s liveliness lease.
_open_transports: weakref.WeakSet[DdsTransport] = weakref.WeakSet()


@atexit.register
def _close_all() -> None:
    for transport in list(_open_transports):
        transport.close()


class DdsNode(Node):
    """A ROS node on a :class:`DdsTransport` (see :class:`~drillstring_common.ros.transport.Node`)."""

    _transport: DdsTransport

    def __init__(self, transport: DdsTransport, name: str, namespace: str) -> None:
        super().__init__(transport, name, namespace)
        self._publishers: list[DdsPublisher] = []
        self._subscriptions: list[DdsSubscription] = []
        self._services: list[DdsService] = []
        self._clients: list[DdsClient] = []
        self.parameters: ParameterTable | None = None
        self._logger: logging.Logger | None = None
        self._clock = NodeClock()
        self._clock_sub: DdsSubscription | None = None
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

    def _add(self, sub: DdsSubscription) -> DdsSubscription:
        self._subscriptions.append(sub)
        self._transport._attach(sub)
        self._transport._announce()
        return sub

    def create_subscription(self, topic: str, msg_type_name: str, qos: QosProfile,
                            callback: Callback) -> DdsSubscription:
        self._check_open()
        return self._add(DdsSubscription(self, self.resolve_topic_name(topic), msg_type_name,
                                         qos, callback))

    def create_setpoint_subscription(self, topic: str, msg_type_name: str,
                                     callback: Callback) -> DdsSubscription:
        self._check_open()
        return self._add(DdsSetpointSubscription(self, self.resolve_topic_name(topic),
                                                 msg_type_name, qos.LATCHED, callback))

    def create_adaptive_subscription(self, topic: str, msg_type_name: str, callback: Callback,
                                     *, raw: bool = True) -> DdsSubscription:
        """Subscribe as a recorder does: with readers that adapt to the publishers discovery
        finds (rosbag2's rule; see :class:`~drillstring_common.ros.dds._pubsub.DdsAdaptiveSubscription`).
        ``raw`` hands the callback :class:`RawSample` objects."""
        self._check_open()
        return self._add(DdsAdaptiveSubscription(self, self.resolve_topic_name(topic),
                                                 msg_type_name, callback, raw=raw))

    def create_raw_subscription(self, topic: str, msg_type_name: str, qos: QosProfile,
                                callback: Callback) -> DdsSubscription:
        """Like :meth:`create_subscription`, but ``callback`` gets a :class:`RawSample` (the
        CDR bytes as received and the source timestamp) instead of a decoded message.

        DDS backend only; for recorders. Samples without a classic CDR header are counted
        in ``invalid_count`` and dropped; the body is not decoded.
        """
        self._check_open()
        return self._add(DdsSubscription(self, self.resolve_topic_name(topic), msg_type_name,
                                         qos, callback, raw=True))

    def create_service(self, service: str, srv_type_name: str, handler: Handler,
                       qos: QosProfile = qos.PARAMETERS) -> DdsService:
        """Serve ``srv_type_name`` (``pkg/srv/Name``) on ``service`` (resolved under this node);
        ``handler(request) -> response`` runs while the transport spins."""
        self._check_open()
        t = self._transport
        srv = DdsService(self, self.resolve_service_name(service), srv_type_name, handler, qos,
                         service_id(t.participant_gid, t._next_service_counter()))
        self._services.append(srv)
        t._attach(srv)
        t._announce()
        return srv

    def create_client(self, service: str, srv_type_name: str,
                      qos: QosProfile = qos.PARAMETERS) -> DdsClient:
        self._check_open()
        t = self._transport
        client = DdsClient(self, self.resolve_service_name(service), srv_type_name, qos,
                           service_id(t.participant_gid, t._next_service_counter()))
        self._clients.append(client)
        t._attach(client)
        t._announce()
        return client

    def declare_parameters(self, specs: list[ParameterSpec], *, on_set: OnSet | None = None,
                           on_change: OnChange | None = None) -> dict[str, Value]:
        self._check_open()
        if self.parameters is not None:
            raise TransportError(f"node {self.fully_qualified_name} declared its parameters "
                                 "already")
        from drillstring_common.ros.parameter_services import ParameterServices, split_overrides

        all_specs = [*specs, USE_SIM_TIME] if all(s.name != "use_sim_time" for s in specs) \
            else list(specs)
        fqn = self.fully_qualified_name
        overrides, ignored = split_overrides(self._transport.ros_args, fqn, all_specs)
        def changed(values: dict[str, Value]) -> None:
            if "use_sim_time" in values:
                self._use_sim_time(bool(values["use_sim_time"]))
            if on_change is not None:
                on_change(values)

        self.parameters = ParameterTable(fqn, all_specs, overrides, on_set=on_set,
                                         on_change=changed)
        self._use_sim_time(bool(self.parameters.values.get("use_sim_time")))
        self._param_services = ParameterServices(self, self.parameters)
        if ignored:
            self.get_logger().warning("ignoring parameter(s) this node does not declare: %s",
                                      ", ".join(ignored))
        return dict(self.parameters.values)

    def _use_sim_time(self, on: bool) -> None:
        self._clock.use_sim_time(on)
        if on and self._clock_sub is None:
            self._clock_sub = self.create_subscription(
                topics.CLOCK_TOPIC.name, topics.CLOCK_TOPIC.type_name, topics.CLOCK_TOPIC.qos,
                lambda c: self._clock.on_clock(msgs.to_nanoseconds(c.clock)))
            # /clock does not wake the node (a lockstep plant sends one a step): it is taken
            # with every dispatch, before the messages that came after it, and when asked
            self._transport._quiet(self._clock_sub)
        elif not on and self._clock_sub is not None:
            self._clock_sub.close()
            self._clock_sub = None

    def now_ns(self) -> int:
        if self._clock_sub is not None and not self._clock_sub._closed:
            self._clock_sub._drain()
        return self._clock.now_ns()

    def get_logger(self) -> logging.Logger:
        if self._logger is None:
            self._logger = _node_logger(self)
        return self._logger

    def _forget(self, endpoint: Any) -> None:
        if isinstance(endpoint, DdsSubscription):
            self._subscriptions.remove(endpoint)
            self._transport._detach(endpoint)
        elif isinstance(endpoint, DdsService):
            self._services.remove(endpoint)
            self._transport._detach(endpoint)
        elif isinstance(endpoint, DdsClient):
            self._clients.remove(endpoint)
            self._transport._detach(endpoint)
        else:
            self._publishers.remove(endpoint)
        if not self._closed:
            self._transport._announce()

    def _record(self) -> tuple[str, str, list[bytes], list[bytes]]:
        readers = [g for s in self._subscriptions for g in s.gids]
        readers += [s.reader_gid for s in (*self._services, *self._clients)]
        writers = [p.gid for p in self._publishers]
        writers += [s.writer_gid for s in (*self._services, *self._clients)]
        return self.namespace, self.name, readers, writers

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self._logger is not None:  # no /rosout publishing from a closed node
            for h in list(self._logger.handlers):
                if isinstance(h, rosout.RosoutHandler):
                    self._logger.removeHandler(h)
        for endpoint in [*self._publishers, *self._subscriptions, *self._services,
                         *self._clients]:
            endpoint.close()
        self._transport._forget(self)


def _node_logger(node: DdsNode) -> logging.Logger:
    """The node's logger with rcl's handlers, as the ROS arguments switch them."""
    args = node.transport.ros_args
    log = logging.getLogger(rosout.logger_name(node.namespace, node.name))
    log.propagate = False
    level = args.log_levels.get(log.name, args.log_levels.get("", logging.INFO)) or logging.INFO
    log.setLevel(level)
    for h in list(log.handlers):
        log.removeHandler(h)
    fmt = rosout.RosFormatter()
    if args.stdout_logs:
        h = logging.StreamHandler(sys.stderr)
        h.setFormatter(fmt)
        log.addHandler(h)
    if args.rosout_logs:
        log.addHandler(rosout.RosoutHandler(node.create_publisher(
            "/rosout", "rcl_interfaces/msg/Log", qos.ROSOUT)))
    if args.external_lib_logs:
        try:
            path = rosout.log_file(args.log_file_name or node.name)
            path.parent.mkdir(parents=True, exist_ok=True)
            h = logging.FileHandler(path, encoding="utf-8")
        except OSError as e:  # an unwritable log folder costs the file, not the node
            log.warning("no log file (%s); logging to stderr and /rosout only", e)
        else:
            h.setFormatter(fmt)
            log.addHandler(h)
    return log


class DdsTransport(Transport):
    """ROS 2 over Cyclone DDS: one participant, any number of nodes.

    Parameters
    ----------
    domain_id : int, optional
        ROS domain id; default ``$ROS_DOMAIN_ID`` or 0.
    network : bool, optional
        ``True`` to use Cyclone's network defaults instead of loopback-only discovery
        (default: ``$DRILLSTRING_DDS_NETWORK``); a set ``CYCLONEDDS_URI`` always wins.
        See :mod:`drillstring_common.ros.dds.config`.
    ros_args : RosArgs, optional
        The process's ROS arguments (remaps, parameter overrides, logging, enclave).

    Attributes
    ----------
    config : ConfigChoice
        The Cyclone configuration in effect (``.source`` is "user", "network" or "loopback").
    participant_gid : bytes
        The participant's 16-byte GUID, as announced on ``ros_discovery_info``.
    """

    backend = "dds"
    _any_state = _ANY_STATE

    def __init__(self, domain_id: int | None = None, *, network: bool | None = None,
                 ros_args: RosArgs | None = None) -> None:
        self.domain_id = resolve_domain_id(domain_id)
        self.ros_args = ros_args or RosArgs()
        self.config = config.ensure_domain(self.domain_id, network=network)
        try:
            self._participant = DomainParticipant(
                self.domain_id, qos=participant_qos(self.ros_args.enclave or "/"))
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
        self._readers: tuple[Any, ...] = ()  # subscriptions, services, clients, in order
        self._quiet_readers: set[Any] = set()  # attached, but not to the wait set
        self._topics: dict[str, tuple[Topic, str]] = {}
        self._service_counter = 0
        self._pub_reader: BuiltinDataReader | None = None  # DCPSPublication, made when needed
        self._publications: dict[Any, tuple[str, QosProfile]] = {}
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

    def _topic(self, dds_name: str, type_name: str, cls: type | None = None) -> Topic:
        """The DDS topic ``dds_name`` of ``type_name`` (its message class, or ``cls``)."""
        known = self._topics.get(dds_name)
        if known is not None:
            if known[1] != type_name:
                raise TransportError(
                    f"DDS topic {dds_name!r} already carries {known[1]} in this process; "
                    f"cannot also use it for {type_name}"
                )
            return known[0]
        topic = Topic(self._participant, dds_name, cls or msgs.message_class(type_name))
        self._topics[dds_name] = (topic, type_name)
        return topic

    def _next_service_counter(self) -> int:
        self._service_counter += 1
        return self._service_counter

    def _attach(self, reader: Any) -> None:
        for condition in reader.conditions:
            self._waitset.attach(condition)
        self._readers = (*self._readers, reader)

    def _quiet(self, reader: Any) -> None:
        """``reader`` no longer wakes a wait: it is drained with every dispatch (before the
        readers made after it) and by whoever needs it current."""
        for condition in reader.conditions:
            self._waitset.detach(condition)
        self._quiet_readers.add(reader)

    def _add_condition(self, condition: Any) -> None:
        """A reader added to an existing subscription (an adaptive one)."""
        self._waitset.attach(condition)

    def publications(self, topic: str) -> list[QosProfile]:
        """What the writers on ROS topic ``topic`` offer, as DDS discovery knows them now
        (this participant's own writers included)."""
        if self._pub_reader is None:
            self._pub_reader = BuiltinDataReader(self._participant, BuiltinTopicDcpsPublication)
        for e in self._pub_reader.take(N=1024):
            if e.topic_name is None or e.sample_info.instance_state != InstanceState.Alive:
                self._publications.pop(e.key, None)
            else:
                self._publications[e.key] = (e.topic_name, profile_of(e.qos))
        dds_name = names.dds_topic_name(topic)
        return [q for t, q in self._publications.values() if t == dds_name]

    def _detach(self, reader: Any) -> None:
        if reader in self._quiet_readers:
            self._quiet_readers.discard(reader)
        else:
            for condition in reader.conditions:
                self._waitset.detach(condition)
        self._readers = tuple(r for r in self._readers if r is not reader)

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
        quiet = self._quiet_readers
        for reader in self._readers:  # a snapshot: callbacks may add or close endpoints
            if not reader._closed:
                ran = reader._drain()
                if reader not in quiet:  # a quiet reader's callbacks end no wait
                    count += ran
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

    def _leave(self) -> None:
        _open_transports.discard(self)
        delete_entity(self._participant)  # deletes every reader, writer and condition with it

    def __repr__(self) -> str:
        state = "closed" if self._closed else f"{len(self._nodes)} nodes"
        return f"<DdsTransport domain {self.domain_id} ({self.config.source}), {state}>"

