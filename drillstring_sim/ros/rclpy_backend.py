"""The rclpy backend of :mod:`drillstring_sim.ros.transport` (needs a sourced ROS 2 Jazzy).

Real rclpy nodes, publishers and subscriptions with the real generated message classes
(``std_msgs.msg.Float64``, ...), found by type name through ``rosidl_runtime_py``. Node code
still only sees :mod:`drillstring_sim.ros.msgs` objects: :class:`MessageConverter` copies
field by field in both directions, driven by the msgs classes' annotations.

rclpy is imported when an :class:`RclpyTransport` is created, not when this module is, so
the converter can be used and tested without ROS.
"""

from __future__ import annotations

import array
import logging
import time
import typing
from collections.abc import Callable
from functools import cache
from typing import Any

from cyclonedds.idl import IdlStruct, types

from drillstring_sim.errors import ParameterError, TransportError
from drillstring_sim.ros import msgs
from drillstring_sim.ros import qos as rig_qos
from drillstring_sim.ros.parameters import OnChange, OnSet, ParameterSpec, Value
from drillstring_sim.ros.qos import QosProfile
from drillstring_sim.ros.ros_args import RosArgs
from drillstring_sim.ros.transport import (
    Callback,
    Node,
    Publisher,
    Subscription,
    Transport,
    resolve_domain_id,
)

_log = logging.getLogger(__name__)

# field kinds, derived once per msgs class from its cyclonedds annotations
_PLAIN, _BYTE, _MSG, _MSG_SEQ, _FLOAT_SEQ, _SEQ, _OCTETS = range(7)


@cache
def _fields(cls: type) -> tuple[tuple[str, int, type | None], ...]:
    """(name, kind, nested msgs class or plain Python type) for every field of a msgs class."""
    out = []
    for name, hint in typing.get_type_hints(cls, include_extras=True).items():
        if name.startswith("_"):
            continue
        args = typing.get_args(hint)
        meta = args[1] if len(args) > 1 else None
        if isinstance(hint, type) and issubclass(hint, IdlStruct):
            out.append((name, _MSG, hint))
        elif meta == "byte":
            out.append((name, _BYTE, None))
        elif isinstance(meta, types.sequence):
            sub = meta.subtype
            if isinstance(sub, type) and issubclass(sub, IdlStruct):
                out.append((name, _MSG_SEQ, sub))
            elif typing.get_args(sub)[1:] == ("float64",):
                out.append((name, _FLOAT_SEQ, None))
            else:
                out.append((name, _SEQ, None))
        elif isinstance(meta, types.array):
            out.append((name, _OCTETS, None))
        else:  # int, float, bool, str, possibly Annotated with the IDL width
            out.append((name, _PLAIN, args[0] if args else hint))
    return tuple(out)


class MessageConverter:
    """Copies :mod:`~drillstring_sim.ros.msgs` messages to and from another family of ROS
    message classes with the same field names (rclpy's generated classes).

    Parameters
    ----------
    get_class : callable
        ROS type name (``"std_msgs/msg/Float64"``) -> foreign message class, constructible
        with the fields as keyword arguments.
    byte_as_bytes : bool
        Foreign ``byte`` fields are ``bytes`` of length 1 (rclpy) rather than ``int``.
    float_sequence : callable
        Builds a foreign ``float64[]`` value from a list (rclpy stores ``array.array('d')``).
    """

    def __init__(
        self,
        get_class: Callable[[str], type],
        *,
        byte_as_bytes: bool = True,
        float_sequence: Callable[[list[float]], Any] = lambda v: array.array("d", v),
    ) -> None:
        self._get_class = get_class
        self._byte_as_bytes = byte_as_bytes
        self._float_sequence = float_sequence

    def foreign_class(self, type_name: str) -> type:
        """The foreign class for a ROS type name."""
        return self._get_class(type_name)

    def to_foreign(self, msg: IdlStruct) -> Any:
        """A foreign message equal to ``msg``."""
        cls = type(msg)
        kwargs: dict[str, Any] = {}
        for name, kind, _sub in _fields(cls):
            value = getattr(msg, name)
            if kind == _MSG:
                value = self.to_foreign(value)
            elif kind == _MSG_SEQ:
                value = [self.to_foreign(v) for v in value]
            elif kind == _FLOAT_SEQ:
                value = self._float_sequence([float(v) for v in value])
            elif kind == _BYTE and self._byte_as_bytes:
                value = bytes((value,))
            elif kind in (_SEQ, _OCTETS):
                value = list(value)
            kwargs[name] = value
        return self._get_class(msgs.type_name_of(cls))(**kwargs)

    def from_foreign(self, obj: Any, cls: type[IdlStruct]) -> IdlStruct:
        """The msgs message of class ``cls`` equal to the foreign message ``obj``."""
        kwargs: dict[str, Any] = {}
        for name, kind, sub in _fields(cls):
            value = getattr(obj, name)
            if kind == _MSG:
                value = self.from_foreign(value, sub)
            elif kind == _MSG_SEQ:
                value = [self.from_foreign(v, sub) for v in value]
            elif kind == _FLOAT_SEQ:
                value = [float(v) for v in value]
            elif kind == _BYTE:
                value = value[0] if isinstance(value, (bytes, bytearray)) else int(value)
            elif kind == _SEQ:
                value = list(value)
            elif kind == _OCTETS:
                if not isinstance(value, (bytes, bytearray)):
                    value = bytes(ord(v) if isinstance(v, str) else int(v) for v in value)
                value = bytes(value)
            else:
                value = sub(value)  # the declared Python type: numpy scalars become int/float
            kwargs[name] = value
        return cls(**kwargs)


def _rclpy_message_class(type_name: str) -> type:
    from rosidl_runtime_py.utilities import get_message

    return get_message(type_name)


def rclpy_qos(profile: QosProfile) -> Any:
    """The ``rclpy.qos.QoSProfile`` for one of the rig's profiles."""
    import math

    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    extra = {}
    if math.isfinite(profile.lifespan):
        extra["lifespan"] = Duration(nanoseconds=round(profile.lifespan * 1e9))
    return QoSProfile(
        **extra,
        history=HistoryPolicy.KEEP_ALL
        if profile.history == "keep_all"
        else HistoryPolicy.KEEP_LAST,
        depth=profile.depth,
        reliability=ReliabilityPolicy.RELIABLE
        if profile.reliability == "reliable"
        else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL
        if profile.durability == "transient_local"
        else DurabilityPolicy.VOLATILE,
    )


class RclpyPublisher(Publisher):
    """An rclpy publisher taking :mod:`~drillstring_sim.ros.msgs` messages."""

    def __init__(self, node: RclpyNode, topic: str, type_name: str, qos: QosProfile) -> None:
        self.type_name, self.qos = type_name, qos
        self._node = node
        self._cls = msgs.message_class(type_name)
        self._converter = node._transport._converter
        self._pub = node._rcl.create_publisher(
            self._converter.foreign_class(type_name), topic, rclpy_qos(qos)
        )
        self.topic = getattr(self._pub, "topic_name", topic)  # after --ros-args remapping
        self._closed = False

    def _send(self, msg: Any) -> None:
        try:
            ros_msg = self._converter.to_foreign(msg)
        except (AssertionError, TypeError, ValueError) as exc:  # rclpy setters assert
            raise ParameterError(
                f"cannot publish {msg!r} on {self.topic!r}: a field does not fit its type ({exc})"
            ) from exc
        self._pub.publish(ros_msg)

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


class RclpySubscription(Subscription):
    """An rclpy subscription whose callback gets :mod:`~drillstring_sim.ros.msgs` messages.

    ``seen`` (shared by the two subscriptions of a setpoint) makes it take each sample once:
    publisher gid -> newest source time taken.
    """

    def __init__(
        self, node: RclpyNode, topic: str, type_name: str, qos: QosProfile, callback: Callback,
        seen: dict | None = None,
    ) -> None:
        if not callable(callback):
            raise ParameterError(f"subscription callback for {topic!r} must be callable")
        self.type_name, self.qos = type_name, qos
        self.received_count = 0
        self.invalid_count = 0
        self._node = node
        self._cls = msgs.message_class(type_name)
        self._callback = callback
        self._transport = node._transport
        self._seen = seen
        self._sub = node._rcl.create_subscription(
            self._transport._converter.foreign_class(type_name),
            topic,
            self._on_message if seen is None else self._on_message_once,
            rclpy_qos(qos),
        )
        self.topic = getattr(self._sub, "topic_name", topic)
        self._closed = False

    def _on_message_once(self, ros_msg: Any, info: Any) -> None:
        key = bytes(info.get("publisher_gid", {}).get("data", b"")) if isinstance(
            info.get("publisher_gid"), dict) else repr(info.get("publisher_gid"))
        t = int(info.get("source_timestamp", 0))
        if t <= self._seen.get(key, -1):
            return
        self._seen[key] = t
        self._on_message(ros_msg)

    def _on_message(self, ros_msg: Any) -> None:
        if self._closed:
            return
        try:
            msg = self._transport._converter.from_foreign(ros_msg, self._cls)
        except (AttributeError, IndexError, TypeError, ValueError) as exc:
            self.invalid_count += 1
            _log.warning("dropping unconvertible %s on %s: %s", self.type_name, self.topic, exc)
            return
        self.received_count += 1
        self._transport._callbacks_run += 1
        self._callback(msg)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._node._subscriptions.remove(self)
        self._node._rcl.destroy_subscription(self._sub)


def _plain(value: Any) -> Any:
    """rclpy parameter values as the rig's plain Python values (lists, not arrays)."""
    if isinstance(value, (array.array, tuple)):
        return list(value)
    return value


class RclpyNode(Node):
    """An ``rclpy.node.Node`` behind the rig's :class:`~drillstring_sim.ros.transport.Node`."""

    _transport: RclpyTransport

    def __init__(self, transport: RclpyTransport, name: str, namespace: str) -> None:
        super().__init__(transport, name, namespace)
        from rclpy.node import Node as RclNode

        self._rcl = RclNode(self.name, namespace=self.namespace, context=transport._context)
        transport._executor.add_node(self._rcl)
        self._publishers: list[RclpyPublisher] = []
        self._subscriptions: list[RclpySubscription] = []
        self._closed = False

    @property
    def rclpy_node(self) -> Any:
        """The underlying ``rclpy.node.Node`` (for logging, parameters, timers)."""
        return self._rcl

    def _check_open(self) -> None:
        if self._closed:
            raise TransportError(f"node {self.fully_qualified_name} is closed")

    def create_publisher(self, topic: str, msg_type_name: str, qos: QosProfile) -> RclpyPublisher:
        self._check_open()
        pub = RclpyPublisher(self, self.resolve_topic_name(topic), msg_type_name, qos)
        self._publishers.append(pub)
        return pub

    def create_subscription(
        self, topic: str, msg_type_name: str, qos: QosProfile, callback: Callback
    ) -> RclpySubscription:
        self._check_open()
        sub = RclpySubscription(self, self.resolve_topic_name(topic), msg_type_name, qos, callback)
        self._subscriptions.append(sub)
        return sub

    def create_setpoint_subscription(self, topic: str, msg_type_name: str,
                                     callback: Callback) -> RclpySubscription:
        self._check_open()
        seen: dict = {}
        q = rig_qos.LATCHED
        name = self.resolve_topic_name(topic)
        volatile = QosProfile(q.history, q.depth, "reliable", "volatile")
        self._subscriptions.append(
            RclpySubscription(self, name, msg_type_name, volatile, callback, seen))
        sub = RclpySubscription(self, name, msg_type_name, q, callback, seen)
        self._subscriptions.append(sub)
        return sub

    def declare_parameters(self, specs: list[ParameterSpec], *, on_set: OnSet | None = None,
                           on_change: OnChange | None = None) -> dict[str, Value]:
        """Real rclpy parameters with descriptors; rclpy applies the overrides itself (the
        same ones: :func:`~drillstring_sim.ros.parameter_services.split_overrides` checks
        them first, so both backends refuse the same start-up values)."""
        from rcl_interfaces.msg import SetParametersResult

        from drillstring_sim.ros.parameter_services import descriptor, split_overrides

        self._check_open()
        fqn = self.fully_qualified_name
        _values, ignored = split_overrides(self._transport.ros_args, fqn, list(specs))
        rcl = self._rcl
        for spec in specs:
            d = self._transport._converter.to_foreign(descriptor(spec))
            rcl.declare_parameter(spec.name, spec.default, d)
        names = [s.name for s in specs]

        def check(params: list) -> Any:
            if on_set is None:
                return SetParametersResult(successful=True)
            new = {n: rcl.get_parameter(n).value for n in names}
            new.update((p.name, p.value) for p in params if p.name in new)
            reason = on_set({n: _plain(v) for n, v in new.items()})
            return SetParametersResult(successful=reason is None, reason=reason or "")

        def applied(params: list) -> None:
            if on_change is not None:
                on_change({p.name: p.value for p in params if p.name in names})

        rcl.add_on_set_parameters_callback(check)
        rcl.add_post_set_parameters_callback(applied)
        if ignored:
            self.get_logger().warning("ignoring parameter(s) this node does not declare: %s",
                                      ", ".join(ignored))
        return {n: _plain(rcl.get_parameter(n).value) for n in names}

    def get_logger(self) -> logging.Logger:
        from drillstring_sim.ros.rosout import RclpyLogHandler, logger_name

        log = logging.getLogger(logger_name(self.namespace, self.name))
        log.propagate = False
        log.setLevel(logging.DEBUG)  # rclpy's logger applies --log-level itself
        if not any(isinstance(h, RclpyLogHandler) for h in log.handlers):
            log.addHandler(RclpyLogHandler(self._rcl.get_logger()))
        return log

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for endpoint in [*self._publishers, *self._subscriptions]:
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
        except ImportError as exc:
            raise TransportError(
                f"rclpy backend: rclpy is not importable ({exc}); source a ROS 2 Jazzy install"
            ) from exc
        self._context = Context()
        # rclpy applies the ROS arguments natively (remaps, overrides, logging switches)
        rclpy.init(args=["drillstring", *self.ros_args.ros], context=self._context,
                   domain_id=self.domain_id)
        self._executor = SingleThreadedExecutor(context=self._context)
        self._converter = MessageConverter(cache(_rclpy_message_class))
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
            raise TransportError("the rclpy context was shut down (SIGINT?)") from exc
        return self._callbacks_run - before

    def _drain(self) -> int:
        count = 0
        while not self._interrupted:
            ran = self._spin_step(0.0)
            if not ran:
                break
            count += ran
        return count

    def _take_interrupt(self) -> bool:
        if self._interrupted:
            self._interrupted = False
            return True
        return False

    def spin_once(self, timeout_s: float = 0.0) -> int:
        self._check_open()
        count = self._drain()
        if count or timeout_s <= 0 or self._take_interrupt():
            return count
        count = self._spin_step(timeout_s)
        if self._take_interrupt():
            return count
        return count + self._drain()

    def spin_until(self, deadline: float) -> int:
        self._check_open()
        count = self._drain()
        while not self._take_interrupt():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            count += self._spin_step(remaining)
        return count

    def interrupt(self) -> None:
        self._interrupted = True
        if not self._closed:
            self._executor.wake()

    def _check_open(self) -> None:
        if self._closed:
            raise TransportError("rclpy transport is closed")

    def close(self) -> None:
        if self._closed:
            return
        for node in list(self._nodes):
            node.close()
        self._closed = True
        self._executor.shutdown()
        self._context.try_shutdown()
