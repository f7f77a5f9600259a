"""The small, backend-neutral ROS 2 interface every rig node is written against.

Two backends implement it:

- ``"rclpy"`` (:mod:`drillstring_common.ros.rclpy_backend`): real rclpy, used when
  ``import rclpy`` works (a sourced ROS 2 Jazzy install);
- ``"dds"`` (:mod:`drillstring_common.ros.dds`): Cyclone DDS speaking the ROS 2 DDS
  mapping directly, so the rig is a ROS 2 participant without a ROS install.

Whatever the backend, messages given to :meth:`Publisher.publish` and passed to
subscription callbacks are the :mod:`drillstring_common.ros.msgs` classes. Callbacks run
in the thread that calls :meth:`Transport.spin_once` / :meth:`Transport.spin_until`
(or the same methods on a node); an exception raised by a callback propagates out of
the spin call. Samples that cannot be decoded are dropped and counted in
:attr:`Subscription.invalid_count`; they never reach a callback.

Examples
--------
>>> import time
>>> from drillstring_common.ros import msgs, qos
>>> from drillstring_common.ros.transport import create_transport
>>> with create_transport() as transport:                              # doctest: +SKIP
...     node = transport.create_node("plant", namespace="/drillstring")
...     pub = node.create_publisher("bit_velocity", "std_msgs/msg/Float64", qos.DEFAULT)
...     sub = node.create_subscription("wob", "std_msgs/msg/Float64", qos.LATCHED, print)
...     pub.publish(msgs.Float64(data=1.0))
...     transport.spin_until(time.monotonic() + 0.1)
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from typing import Any, Literal, get_args

from drillstring_common.errors import ParameterError, TransportError, UnknownNameError
from drillstring_common.ros import names
from drillstring_common.ros.endpoints import (
    Callback,
    Client,
    Publisher,
    Subscription,
)
from drillstring_common.ros.parameters import OnChange, OnSet, ParameterSpec, Value
from drillstring_common.ros.qos import QosProfile
from drillstring_common.ros.ros_args import RosArgs

Backend = Literal["auto", "dds", "rclpy"]
#: The backend names ``create_transport`` (and every node's ``--backend``) accepts.
BACKENDS: tuple[str, ...] = get_args(Backend)

#: Largest domain id the RTPS port mapping allows (PB 7400, DG 250, 16-bit ports).
DOMAIN_ID_MAX = 232


def resolve_domain_id(domain_id: int | None = None) -> int:
    """The ROS domain id to use: ``domain_id`` if given, else ``$ROS_DOMAIN_ID``, else 0.

    Raises
    ------
    ParameterError
        If the value is not an integer in 0..232.
    """
    source = "domain_id"
    if domain_id is None:
        raw = os.environ.get("ROS_DOMAIN_ID", "").strip()
        if not raw:
            return 0
        source = "ROS_DOMAIN_ID"
        try:
            domain_id = int(raw)
        except ValueError:
            raise ParameterError(
                f"ROS_DOMAIN_ID={raw!r}: must be an integer in 0..{DOMAIN_ID_MAX}"
            ) from None
    if isinstance(domain_id, bool) or not isinstance(domain_id, int):
        raise ParameterError(f"{source} {domain_id!r}: must be an integer in 0..{DOMAIN_ID_MAX}")
    if not 0 <= domain_id <= DOMAIN_ID_MAX:
        raise ParameterError(
            f"{source} {domain_id}: must be in 0..{DOMAIN_ID_MAX} (the RTPS port mapping limit)"
        )
    return domain_id


class Node(ABC):
    """A ROS node: a name in a namespace owning publishers, subscriptions and parameters.

    Nodes come from :meth:`Transport.create_node`. Spinning a node spins its whole
    transport (every node's callbacks), as an rclpy executor holding all nodes would. The
    transport's ROS arguments apply to it as rcl applies them: ``__node`` / ``__ns`` remaps to
    its name and namespace, topic remaps to every name it resolves, parameter overrides to
    :meth:`declare_parameters`.
    """

    def __init__(self, transport: Transport, name: str, namespace: str) -> None:
        self._transport = transport
        args = transport.ros_args
        given = names.validate_node_name(name)
        self._name = names.validate_node_name(args.node_name(given))
        self._namespace = args.namespace(names.normalize_namespace(namespace), given)

    @property
    def name(self) -> str:
        """Node name, e.g. ``"plant"``."""
        return self._name

    @property
    def namespace(self) -> str:
        """Absolute namespace, e.g. ``"/drillstring"`` (``"/"`` for none)."""
        return self._namespace

    @property
    def fully_qualified_name(self) -> str:
        """``namespace/name``, e.g. ``"/drillstring/plant"``."""
        return names.fully_qualified_node_name(self._namespace, self._name)

    @property
    def transport(self) -> Transport:
        """The transport this node lives in."""
        return self._transport

    def resolve_topic_name(self, topic: str) -> str:
        """Expand ``topic`` under this node (relative names go below the namespace, ``~``
        below the node; :func:`drillstring_common.ros.names.resolve_topic_name`), then apply the
        first matching ``-r`` remap rule."""
        return self._transport.ros_args.remap_name(topic, self._name, self._namespace)

    def resolve_service_name(self, service: str) -> str:
        """As :meth:`resolve_topic_name`, with the remap rules for services."""
        return self._transport.ros_args.remap_name(service, self._name, self._namespace,
                                                   "service")

    @abstractmethod
    def create_publisher(self, topic: str, msg_type_name: str, qos: QosProfile) -> Publisher:
        """Create a publisher of ``msg_type_name`` on ``topic`` (resolved under this node).

        Raises
        ------
        ParameterError
            If the topic name is invalid.
        UnknownNameError
            If ``msg_type_name`` is not one of the rig's message types.
        TransportError
            If the node is closed or the middleware fails.
        """

    @abstractmethod
    def create_subscription(
        self, topic: str, msg_type_name: str, qos: QosProfile, callback: Callback
    ) -> Subscription:
        """Subscribe to ``msg_type_name`` on ``topic``; ``callback(msg)`` runs while spinning.

        Raises
        ------
        ParameterError
            If the topic name is invalid.
        UnknownNameError
            If ``msg_type_name`` is not one of the rig's message types.
        TransportError
            If the node is closed or the middleware fails.
        """

    @abstractmethod
    def create_setpoint_subscription(self, topic: str, msg_type_name: str,
                                     callback: Callback) -> Subscription:
        """Subscribe to a latched setpoint (``wob``, ``controller/enable``) from any publisher.

        ROS publishers offer setpoints either latched (TRANSIENT_LOCAL, as the rig's own and
        ``ros2 topic pub --qos-durability transient_local``) or VOLATILE (``ros2 topic pub``'s
        default). One TRANSIENT_LOCAL reader would refuse the second kind; one VOLATILE reader
        would miss the value latched before it joined. The subscription takes both, each
        sample once, in the order written.
        """

    @abstractmethod
    def create_client(self, service: str, srv_type_name: str) -> Client:
        """A client of ``srv_type_name`` (``pkg/srv/Name``) on ``service`` (resolved under this
        node as :meth:`resolve_service_name` does), with the QoS of the parameter services.

        Raises
        ------
        ParameterError
            If the service name is invalid.
        TransportError
            If the node is closed or the middleware fails.
        """

    @abstractmethod
    def declare_parameters(self, specs: list[ParameterSpec], *, on_set: OnSet | None = None,
                           on_change: OnChange | None = None) -> dict[str, Value]:
        """Declare the node's ROS parameters; returns their values after the overrides.

        The parameters are then reachable as any ROS node's (``ros2 param list/get/set/
        describe/dump/load``); ``use_sim_time`` is declared too. A change is checked against
        the spec (type, range, read-only), then by ``on_set(new_values) -> reason or None``;
        accepted changes go to ``on_change(changed)`` in the spinning thread.

        Raises
        ------
        ConfigError
            An override of the wrong type or out of range, or one that names a parameter
            the node does not declare from a node key without wildcards (a typo).
        """

    @abstractmethod
    def now_ns(self) -> int:
        """The node's ROS time, ns since the epoch: the wall clock, or with ``use_sim_time``
        true the last ``/clock`` received (0 before the first), as an rclpy node's clock.

        It stamps the node's ``/rosout`` records and ``/parameter_events``.
        """

    @abstractmethod
    def get_logger(self) -> Any:
        """The node's ``logging.Logger`` (named as rcl names it), with the handlers the ROS
        arguments ask for: stdout, ``/rosout``, the log file."""

    def spin_once(self, timeout_s: float = 0.0) -> int:
        """Same as :meth:`Transport.spin_once` on this node's transport."""
        return self._transport.spin_once(timeout_s)

    def spin_until(self, deadline: float) -> int:
        """Same as :meth:`Transport.spin_until` on this node's transport."""
        return self._transport.spin_until(deadline)

    @abstractmethod
    def close(self) -> None:
        """Destroy the node with its publishers and subscriptions; idempotent."""

    def __enter__(self) -> Node:  # noqa: PYI034 (typing.Self needs Python 3.11)
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.fully_qualified_name}>"


class Transport(ABC):
    """One connection to a ROS 2 domain (an rclpy context, or one DDS participant).

    Attributes
    ----------
    backend : str
        ``"dds"`` or ``"rclpy"``.
    domain_id : int
        The ROS domain id in use.
    """

    backend: str
    domain_id: int
    #: The process's ROS arguments (remaps, parameter overrides, logging switches).
    ros_args: RosArgs

    @abstractmethod
    def create_node(self, name: str, namespace: str = "/") -> Node:
        """Create a node; ``namespace`` may be given without the leading ``/``.

        Raises
        ------
        ParameterError
            If the name or namespace is invalid.
        TransportError
            If the transport is closed.
        """

    @abstractmethod
    def spin_once(self, timeout_s: float = 0.0) -> int:
        """Wait up to ``timeout_s`` (s) for data, then run the callbacks that are ready.

        Returns
        -------
        int
            Number of callbacks run (0 on timeout or :meth:`interrupt`).
        """

    @abstractmethod
    def spin_until(self, deadline: float) -> int:
        """Run callbacks as data arrives until ``time.monotonic() >= deadline``.

        Returns promptly at the deadline (it paces real-time loops), or early after
        :meth:`interrupt`. Data already waiting is handled even if the deadline has passed.

        Parameters
        ----------
        deadline : float
            Absolute ``time.monotonic()`` value, s.

        Returns
        -------
        int
            Number of callbacks run.
        """

    @abstractmethod
    def interrupt(self) -> None:
        """Make the current (or the next) spin call return early. Thread- and signal-safe."""

    _closed: bool = False
    _nodes: list

    def _check_open(self) -> None:
        if self._closed:
            raise TransportError(f"{self.backend} transport is closed")

    def close(self) -> None:
        """Destroy every node and leave the domain; idempotent."""
        if self._closed:
            return
        for node in list(self._nodes):
            node.close()
        self._closed = True
        self._leave()

    @abstractmethod
    def _leave(self) -> None:
        """Release the middleware once every node is closed (the backend's part of close)."""

    def __enter__(self) -> Transport:  # noqa: PYI034 (typing.Self needs Python 3.11)
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


def rclpy_available() -> bool:
    """Whether ``import rclpy`` works (a sourced ROS 2 install)."""
    try:
        import rclpy  # noqa: F401
    except ImportError:
        return False
    return True


def create_transport(backend: Backend = "auto", domain_id: int | None = None, *,
                     args: RosArgs | None = None) -> Transport:
    """Open a transport.

    Parameters
    ----------
    backend : {"auto", "dds", "rclpy"}
        ``"auto"`` picks rclpy when ``import rclpy`` works, else Cyclone DDS.
    domain_id : int, optional
        ROS domain id; default ``$ROS_DOMAIN_ID`` or 0.
    args : RosArgs, optional
        The process's ROS arguments (:func:`drillstring_common.ros.ros_args.parse_ros_args`).

    Raises
    ------
    UnknownNameError
        If ``backend`` is not one of the three names.
    ParameterError
        If the domain id is invalid.
    TransportError
        If the chosen backend cannot start (e.g. ``"rclpy"`` without rclpy).
    """
    if backend not in BACKENDS:
        raise UnknownNameError(f"transport backend {backend!r}: must be 'auto', 'dds' or 'rclpy'")
    domain_id = resolve_domain_id(domain_id)
    if backend == "auto":
        backend = "rclpy" if rclpy_available() else "dds"
    if backend == "rclpy":
        if not rclpy_available():
            raise TransportError(
                "transport backend 'rclpy': rclpy is not importable (source a ROS 2 Jazzy "
                "install, or use backend 'dds')"
            )
        from drillstring_common.ros.rclpy_backend import RclpyTransport

        return RclpyTransport(domain_id=domain_id, ros_args=args)
    from drillstring_common.ros.dds import DdsTransport

    return DdsTransport(domain_id=domain_id, ros_args=args)
