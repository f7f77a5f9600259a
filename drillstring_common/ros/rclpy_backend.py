"""The rclpy backend of :mod:`drillstring_common.ros.transport` (needs a sourced ROS 2 Jazzy).

Real rclpy nodes, publishers, subscriptions and parameters, with the real generated type
support (``std_msgs.msg.Float64``, found by type name through ``rosidl_runtime_py``). Samples
cross rclpy as serialized CDR (``raw=True`` subscriptions, ``publish(bytes)``) coded by the
project's one codec (:mod:`drillstring_common.ros.codec`), so node code sees the same
:mod:`~drillstring_common.ros.msgs` objects on both backends, the bytes on the wire are the same,
and a recorder gets what was sent. rclpy applies the ROS arguments itself (remaps, parameter
overrides, logging switches) and serves the node's parameters; signals stay with the node
runner (rclpy's handlers are off), whose stop request :meth:`RclpyTransport.interrupt` turns
into a guard condition the executor wakes on.

rclpy is imported when an :class:`RclpyTransport` is created, not when this module is.
"""

from __future__ import annotations

import logging
import time
from typing import Any

from drillstring_common.errors import ParameterError, TransportError
from drillstring_common.ros import cdr, codec, msgs
from drillstring_common.ros import qos as rig_qos
from drillstring_common.ros.endpoints import Callback, Client, Publisher, Subscription
from drillstring_common.ros.parameters import USE_SIM_TIME, OnChange, OnSet, ParameterSpec, Value
from drillstring_common.ros.qos import QosProfile
from drillstring_common.ros.rclpy_convert import (
    plain_value,
    profile_of,
    rclpy_descriptor,
    rclpy_qos,
    type_support,
)
from drillstring_common.ros.ros_args import RosArgs
from drillstring_common.ros.transport import Node, Transport, resolve_domain_id

_log = logging.getLogger(__name__)
#: Seconds between looks at the graph for new publishers (adaptive subscriptions).
_REFRESH_S = 0.2


class RclpyPublisher(Publisher):
    """An rclpy publisher; messages go out as the codec's CDR."""

    def __init__(self, node: RclpyNode, topic: str, type_name: str, qos: QosProfile) -> None:
        self.type_name, self.qos = type_name, qos
        self._node = node
        self._cls = msgs.message_class(type_name)
        codec.prepare(type_name)
        self._pub = node._rcl.create_publisher(type_support(type_name), topic, rclpy_qos(qos))
        self.topic = self._pub.topic_name  # after --ros-args remapping
        self._closed = False

    def _send(self, msg: Any) -> None:
        self._pub.publish(codec.encode(msg))

    def publish_raw(self, data: bytes) -> None:
        """Send already-serialized classic CDR (header included), e.g. bytes from a bag."""
        cdr.byte_order(data, f"raw sample for {self.topic!r}")
        if self._closed:
            raise TransportError(f"publisher on {self.topic!r} is closed")
        self._pub.publish(bytes(data))

    def matched_count(self) -> int:
        return 0 if self._closed else self._pub.get_subscription_count()

    def wait_for_acks(self, timeout_s: float) -> bool:
        if self._closed:
            raise TransportError(f"publisher on {self.topic!r} is closed")
        from rclpy.duration import Duration

        return bool(
            self._pub.wait_for_all_acked(Duration(nanoseconds=max(0, int(timeout_s * 1e9))))
        )

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._node._publishers.remove(self)
        self._node._rcl.destroy_publisher(self._pub)


#: Most samples one subscription callback takes from its queue beyond the one rclpy gave it.
DRAIN_MAX = 256


class RclpySubscription(Subscription):
    """rclpy subscriptions of one topic (raw: the callback decodes with the codec).

    Parameters
    ----------
    profiles : list of QosProfile
        One rclpy subscription each (a setpoint has two).
    mode : {"all", "newest", "once"}
        ``all`` hands every sample on; ``newest`` (setpoints) only those newer (by source time)
        than the newest taken; ``once`` (several readers) each writer's sample once.
    raw : bool
        The callback gets a ``RawSample`` (bytes, source time) instead of a message.
    """

    def __init__(self, node: RclpyNode, topic: str, type_name: str, profiles: list[QosProfile],
                 callback: Callback, *, mode: str = "all", raw: bool = False) -> None:
        if not callable(callback):
            raise ParameterError(f"subscription callback for {topic!r} must be callable")
        self.type_name, self.qos = type_name, profiles[0] if profiles else rig_qos.DEFAULT
        self.received_count = 0
        self.invalid_count = 0
        self._node = node
        self._callback = callback
        self._mode, self._raw = mode, raw
        if not raw:
            codec.prepare(type_name)
        self._newest = -1
        self._seen: set[tuple[int, int]] = set()
        self._subs: list[Any] = []
        self.requests: list[QosProfile] = []
        self._given = topic  # rclpy expands and remaps it, once per subscription
        self.topic = node._rcl.resolve_topic_name(topic)
        for p in profiles:
            self._add(p)
        self._closed = False

    def _add(self, profile: QosProfile) -> None:
        made: list[Any] = []

        def on_sample(data: bytes, info: Any) -> None:
            self._on_sample(data, info)
            self._drain(made[0])

        sub = self._node._rcl.create_subscription(
            type_support(self.type_name), self._given, on_sample, rclpy_qos(profile),
            raw=True)
        made.append(sub)
        self.topic = sub.topic_name
        self._subs.append(sub)
        self.requests.append(profile)

    def _drain(self, sub: Any) -> None:
        """Take what else waits in ``sub``'s queue now: rclpy's executor runs one callback
        per step (a wait set built in Python, ~170 µs), so a backlog would cost a step per
        sample and a recorder would fall ever further behind the rig."""
        for _ in range(DRAIN_MAX):
            if self._closed:
                return
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, True)
            if taken is None:
                return
            self._on_sample(*taken)

    def _on_sample(self, data: bytes, info: Any) -> None:
        if self._closed:
            return
        source_ns = int(info.get("source_timestamp", 0))
        if self._mode == "newest":
            if source_ns <= self._newest:
                return
            self._newest = source_ns
        elif self._mode == "once":
            # the writer's source time and sequence number: the same sample from two readers.
            # rclpy gives None where the RMW does not report sequence numbers (rmw's
            # ..._SEQUENCE_NUMBER_UNSUPPORTED): then the sample's bytes tell it apart
            seq = info.get("publication_sequence_number")
            key = (source_ns, int(seq) if seq is not None else hash(bytes(data)))
            if key in self._seen:
                return
            self._seen.add(key)
            if len(self._seen) > 65536:  # a bounded memory of what both readers delivered
                self._seen.clear()
        msg = self._decode_or_drop(data, source_ns)
        if msg is None:
            return
        self.received_count += 1
        self._node._transport._callbacks_run += 1
        self._callback(msg)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._node._subscriptions.remove(self)
        for sub in self._subs:
            self._node._rcl.destroy_subscription(sub)


class RclpyAdaptiveSubscription(RclpySubscription):
    """A recorder's subscription on rclpy: readers follow the publishers the graph shows, as
    rosbag2's recorder does (see the DDS backend's ``DdsAdaptiveSubscription``)."""

    def __init__(self, node: RclpyNode, topic: str, type_name: str, callback: Callback,
                 *, raw: bool = True) -> None:
        super().__init__(node, topic, type_name, [], callback, mode="once", raw=raw)
        self.offers: list[QosProfile] = []
        self._timer = node._rcl.create_timer(_REFRESH_S, self.refresh)
        self.refresh()

    def refresh(self) -> None:
        from drillstring_common.ros.qos import accepts, adapt_to_offers

        offers = [profile_of(i.qos_profile)
                  for i in self._node._rcl.get_publishers_info_by_topic(self.topic)]
        missing = [o for o in offers if not any(accepts(r, o) for r in self.requests)]
        if not missing:
            return
        base = adapt_to_offers(missing if self.requests else offers)
        self._add(QosProfile("keep_all", max(base.depth, 1), base.reliability, base.durability))
        self.offers = offers

    def close(self) -> None:
        if not self._closed:
            self._node._rcl.destroy_timer(self._timer)
        super().close()


class RclpyClient(Client):
    """An rclpy service client; requests and replies cross rclpy as the codec's CDR."""

    def __init__(self, node: RclpyNode, service: str, type_name: str) -> None:
        from rosidl_runtime_py.utilities import get_service

        self.type_name = type_name
        self.request_type, self.response_type = f"{type_name}_Request", f"{type_name}_Response"
        self._node = node
        self._srv = get_service(type_name)
        self._req_cls = msgs.message_class(self.request_type)
        self._cli = node._rcl.create_client(self._srv, service,
                                            qos_profile=rclpy_qos(rig_qos.PARAMETERS))
        self.name = self._cli.service_name  # after --ros-args remapping
        self._seq = 0
        self._pending: dict[int, Any] = {}
        self._closed = False

    def service_is_ready(self) -> bool:
        return bool(self._cli.service_is_ready())

    def _call(self, request: Any, on_response: Callback) -> int:
        from rclpy.serialization import deserialize_message, serialize_message

        self._seq += 1
        seq = self._seq
        future = self._cli.call_async(deserialize_message(msgs.encode(request),
                                                          self._srv.Request))
        self._pending[seq] = future

        def done(f: Any) -> None:  # an executor task: runs in the spinning thread
            if self._pending.pop(seq, None) is None or f.cancelled() or f.result() is None:
                return
            self._node._transport._callbacks_run += 1
            on_response(msgs.decode(self.response_type, serialize_message(f.result())))

        future.add_done_callback(done)
        return seq

    def forget(self, request_id: int) -> None:
        future = self._pending.pop(request_id, None)
        if future is not None:
            self._cli.remove_pending_request(future)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for seq in list(self._pending):
            self.forget(seq)
        self._node._rcl.destroy_client(self._cli)


class RclpyNode(Node):
    """An ``rclpy.node.Node`` behind the rig's :class:`~drillstring_common.ros.transport.Node`."""

    _transport: RclpyTransport

    def __init__(self, transport: RclpyTransport, name: str, namespace: str) -> None:
        super().__init__(transport, name, namespace)
        from rclpy.node import Node as RclNode

        # rclpy applies the context's --ros-args (remaps) itself, to the names as given
        self._rcl = RclNode(name, namespace=namespace, context=transport._context)
        if (self._rcl.get_name(), self._rcl.get_namespace()) != (self.name, self.namespace):
            raise TransportError(
                f"rclpy named the node {self._rcl.get_namespace()}/{self._rcl.get_name()}, "
                f"the rig's reading of the ROS arguments {self.fully_qualified_name}")
        self._wake = self._rcl.create_guard_condition(lambda: None)
        transport._executor.add_node(self._rcl)
        self._publishers: list[RclpyPublisher] = []
        self._subscriptions: list[RclpySubscription] = []
        self._clients: list[RclpyClient] = []
        self._logger: logging.Logger | None = None
        self._closed = False

    @property
    def rclpy_node(self) -> Any:
        """The underlying ``rclpy.node.Node`` (for timers and whatever else rclpy offers)."""
        return self._rcl

    def _check_open(self) -> None:
        if self._closed:
            raise TransportError(f"node {self.fully_qualified_name} is closed")

    def create_publisher(self, topic: str, msg_type_name: str, qos: QosProfile) -> RclpyPublisher:
        self._check_open()
        pub = RclpyPublisher(self, topic, msg_type_name, qos)
        self._publishers.append(pub)
        return pub

    def _keep(self, sub: RclpySubscription) -> RclpySubscription:
        self._subscriptions.append(sub)
        return sub

    def create_subscription(self, topic: str, msg_type_name: str, qos: QosProfile,
                            callback: Callback) -> RclpySubscription:
        self._check_open()
        return self._keep(RclpySubscription(self, topic, msg_type_name, [qos], callback))

    def create_setpoint_subscription(self, topic: str, msg_type_name: str,
                                     callback: Callback) -> RclpySubscription:
        self._check_open()
        q = rig_qos.LATCHED
        volatile = QosProfile(q.history, q.depth, "reliable", "volatile")
        return self._keep(RclpySubscription(self, topic, msg_type_name, [q, volatile], callback,
                                            mode="newest"))

    def create_raw_subscription(self, topic: str, msg_type_name: str, qos: QosProfile,
                                callback: Callback) -> RclpySubscription:
        """As the DDS backend's: the callback gets a ``RawSample``."""
        self._check_open()
        return self._keep(RclpySubscription(self, topic, msg_type_name, [qos], callback,
                                            raw=True))

    def create_adaptive_subscription(self, topic: str, msg_type_name: str, callback: Callback,
                                     *, raw: bool = True) -> RclpySubscription:
        """As the DDS backend's: readers adapted to the publishers the graph shows."""
        self._check_open()
        return self._keep(RclpyAdaptiveSubscription(self, topic, msg_type_name, callback,
                                                    raw=raw))

    def create_client(self, service: str, srv_type_name: str) -> RclpyClient:
        self._check_open()
        client = RclpyClient(self, service, srv_type_name)
        self._clients.append(client)
        return client

    def declare_parameters(self, specs: list[ParameterSpec], *, on_set: OnSet | None = None,
                           on_change: OnChange | None = None) -> dict[str, Value]:
        """Real rclpy parameters with descriptors; rclpy applies the overrides itself (the
        same ones: :func:`~drillstring_common.ros.parameter_services.split_overrides` checks
        them first, so both backends refuse the same start-up values)."""
        from rcl_interfaces.msg import SetParametersResult
        from rclpy.exceptions import ParameterException

        from drillstring_common.errors import ConfigError
        from drillstring_common.ros.parameter_services import split_overrides

        self._check_open()
        fqn = self.fully_qualified_name
        _values, ignored = split_overrides(self._transport.ros_args, fqn, [*specs, USE_SIM_TIME])
        rcl = self._rcl
        try:
            for spec in specs:
                rcl.declare_parameter(spec.name, spec.default, rclpy_descriptor(spec))
        except ParameterException as e:
            raise ConfigError(f"node {fqn}: {e}") from None
        names = [s.name for s in specs] + ["use_sim_time"]

        def check(params: list) -> Any:
            if on_set is None:
                return SetParametersResult(successful=True)
            new = {n: plain_value(rcl.get_parameter(n).value) for n in names}
            new.update((p.name, plain_value(p.value)) for p in params if p.name in new)
            reason = on_set(new)
            return SetParametersResult(successful=reason is None, reason=reason or "")

        def applied(params: list) -> None:
            if on_change is not None:
                changed = {p.name: plain_value(p.value) for p in params if p.name in names}
                if changed:
                    on_change(changed)

        rcl.add_on_set_parameters_callback(check)
        rcl.add_post_set_parameters_callback(applied)
        if ignored:
            self.get_logger().warning("ignoring parameter(s) this node does not declare: %s",
                                      ", ".join(ignored))
        return {n: plain_value(rcl.get_parameter(n).value) for n in names}

    def now_ns(self) -> int:
        return int(self._rcl.get_clock().now().nanoseconds)

    def get_logger(self) -> logging.Logger:
        """The node's Python logger, handing every record to rclpy's logger of the node (which
        prints it and publishes ``/rosout`` as the ROS arguments say)."""
        if self._logger is None:
            from drillstring_common.ros.rosout import RclpyLogHandler, logger_name

            log = logging.getLogger(logger_name(self.namespace, self.name))
            log.propagate = False
            for h in list(log.handlers):
                log.removeHandler(h)
            log.setLevel(logging.DEBUG)  # rclpy's logger applies --log-level itself
            log.addHandler(RclpyLogHandler(self._rcl.get_logger()))
            self._logger = log
        return self._logger

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for endpoint in [*self._publishers, *self._subscriptions, *self._clients]:
            endpoint.close()
        self._transport._executor.remove_node(self._rcl)
        self._rcl.destroy_node()
        self._transport._nodes.remove(self)


class RclpyTransport(Transport):
    """ROS 2 through rclpy: one rclpy context and a single-threaded executor for its nodes.

    Parameters
    ----------
    domain_id : int, optional
        ROS domain id; default ``$ROS_DOMAIN_ID`` or 0.
    ros_args : RosArgs, optional
        The process's ROS arguments; their ``ros`` list goes to ``rclpy.init``.

    Raises
    ------
    TransportError
        If rclpy cannot be imported or initialized.
    """

    backend = "rclpy"

    def __init__(self, domain_id: int | None = None, *, ros_args: RosArgs | None = None) -> None:
        self.domain_id = resolve_domain_id(domain_id)
        self.ros_args = ros_args or RosArgs()
        try:
            import rclpy
            from rclpy.context import Context
            from rclpy.executors import SingleThreadedExecutor
            from rclpy.signals import SignalHandlerOptions
        except ImportError as exc:
            raise TransportError(
                f"rclpy backend: rclpy is not importable ({exc}); source a ROS 2 Jazzy install"
            ) from exc
        self._context = Context()
        # rclpy applies the ROS arguments natively (remaps, overrides, logging switches); the
        # node runner handles SIGINT/SIGTERM (a stop request interrupts the spin)
        try:
            rclpy.init(args=["drillstring", *self.ros_args.ros], context=self._context,
                       domain_id=self.domain_id, signal_handler_options=SignalHandlerOptions.NO)
        except Exception as exc:  # rclpy's RCLError for what rcl refuses
            raise TransportError(f"rclpy could not start: {exc}") from exc
        self._executor = SingleThreadedExecutor(context=self._context)
        self._nodes: list[RclpyNode] = []
        self._callbacks_run = 0
        self._interrupted = False
        self._closed = False

    def create_node(self, name: str, namespace: str = "/") -> RclpyNode:
        if self._closed:
            raise TransportError("rclpy transport is closed")
        node = RclpyNode(self, name, namespace)
        self._nodes.append(node)
        return node

    @property
    def nodes(self) -> tuple[RclpyNode, ...]:
        """The open nodes, in creation order."""
        return tuple(self._nodes)

    def _spin_step(self, timeout_s: float) -> int:
        """One executor step (waits up to ``timeout_s``); returns our callbacks it ran."""
        from rclpy.executors import ExternalShutdownException

        before = self._callbacks_run
        try:
            self._executor.spin_once(timeout_sec=timeout_s)
        except ExternalShutdownException as exc:
            raise TransportError("the rclpy context was shut down") from exc
        return self._callbacks_run - before

    def _take_interrupt(self) -> bool:
        if self._interrupted:
            self._interrupted = False
            return True
        return False

    def spin_once(self, timeout_s: float = 0.0) -> int:
        """Wait up to ``timeout_s`` for work, then run everything ready, as the DDS backend.

        An rclpy executor step runs one callback, and each of our subscription callbacks
        takes its whole queue (:meth:`RclpySubscription._drain`); so after a step that ran
        something, further steps run until one finds nothing. Every step builds a wait set
        in Python (about 170 µs on the 2-core test machine even when nothing is ready): that
        last empty step is the price of not leaving a ready topic behind.
        """
        self._check_open()
        if self._take_interrupt():
            return 0
        count = step = self._spin_step(max(0.0, timeout_s))
        while step and not self._interrupted:
            step = self._spin_step(0.0)
            count += step
        self._take_interrupt()
        return count

    def spin_until(self, deadline: float) -> int:
        self._check_open()
        count = 0
        while not self._take_interrupt():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            count += self._spin_step(remaining)
        return count

    def interrupt(self) -> None:
        """Make the current or next spin return: the flag, and a guard condition the
        executor's wait wakes on (its own wake() only re-waits)."""
        self._interrupted = True
        if not self._closed and self._nodes:
            self._nodes[0]._wake.trigger()

    def _leave(self) -> None:
        self._executor.shutdown()
        self._context.try_shutdown()
