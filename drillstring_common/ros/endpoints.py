"""The endpoints of the backend-neutral ROS 2 interface: publishers, subscriptions, service
servers and clients, and what a raw subscription hands its callback.

:mod:`drillstring_common.ros.transport` makes them through a node; each backend subclasses
them (:mod:`drillstring_common.ros.dds`, :mod:`drillstring_common.ros.rclpy_backend`).
"""

from __future__ import annotations

import logging
import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from drillstring_common.errors import ParameterError, TransportError
from drillstring_common.ros.qos import QosProfile

_log = logging.getLogger(__name__)

#: A subscription callback: takes one :mod:`~drillstring_common.ros.msgs` message.
Callback = Callable[[Any], None]


@dataclass(frozen=True)
class RawSample:
    """What a raw subscription's callback gets (``create_raw_subscription``,
    ``create_adaptive_subscription``), on every backend.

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


class Publisher(ABC):
    """Publishes one message type on one topic.

    Attributes
    ----------
    topic : str
        Absolute ROS topic name.
    type_name : str
        ROS type name, e.g. ``"std_msgs/msg/Float64"``.
    qos : QosProfile
        The offered QoS.
    """

    topic: str
    type_name: str
    qos: QosProfile
    #: The :mod:`~drillstring_common.ros.msgs` class this publisher sends (set by the backend).
    _cls: type
    _closed: bool

    def publish(self, msg: Any) -> None:
        """Send one message (an instance of the :mod:`~drillstring_common.ros.msgs` class).

        Raises
        ------
        ParameterError
            If ``msg`` is not of this publisher's type or a field does not fit its type.
        TransportError
            If the publisher is closed or the middleware fails.
        """
        if type(msg) is not self._cls:
            raise ParameterError(
                f"publisher on {self.topic!r} sends {self.type_name}, got {type(msg).__name__}"
            )
        if self._closed:
            raise TransportError(f"publisher on {self.topic!r} is closed")
        self._send(msg)

    @abstractmethod
    def _send(self, msg: Any) -> None:
        """Hand a checked message to the middleware (backend-specific)."""

    @abstractmethod
    def matched_count(self) -> int:
        """Number of subscriptions currently matched with this publisher."""

    def wait_for_subscribers(self, n: int = 1, timeout: float = 5.0) -> bool:
        """Block until at least ``n`` subscriptions are matched or ``timeout`` (s) passes.

        Returns
        -------
        bool
            Whether ``n`` subscriptions were matched in time.
        """
        deadline = time.monotonic() + timeout
        while True:
            if self.matched_count() >= n:
                return True
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.002)

    @abstractmethod
    def wait_for_acks(self, timeout_s: float) -> bool:
        """Block until every matched reliable subscription acknowledged all data sent so far.

        A latched value or a lockstep event is then in the subscribers' caches: the next
        spin of a subscriber will deliver it.

        Parameters
        ----------
        timeout_s : float
            Longest wait, s.

        Returns
        -------
        bool
            True if acknowledged in time (also with no matched subscriptions), False on timeout.
        """

    @abstractmethod
    def close(self) -> None:
        """Destroy the publisher; idempotent."""


class Subscription(ABC):
    """Receives one message type on one topic and calls back while the transport spins.

    Attributes
    ----------
    topic : str
        Absolute ROS topic name.
    type_name : str
        ROS type name.
    qos : QosProfile
        The requested QoS.
    received_count : int
        Messages delivered to the callback so far.
    invalid_count : int
        Samples dropped without a callback: undecodable data, or data-less samples
        (a remote writer that went away or disposed).
    """

    topic: str
    type_name: str
    qos: QosProfile
    received_count: int = 0
    invalid_count: int = 0

    @abstractmethod
    def close(self) -> None:
        """Destroy the subscription; idempotent. No callback runs after it returns."""

    #: Raw subscriptions hand the callback the CDR bytes (:class:`RawSample`), not a message.
    _raw: bool = False
    _logged_malformed: bool = False

    def _decode_or_drop(self, data: bytes, source_ns: int) -> Any | None:
        """What the callback gets for ``data``, or None: a malformed sample is counted in
        ``invalid_count`` and logged once per subscription (both backends' one rule)."""
        from drillstring_common.ros import cdr, codec

        try:
            if self._raw:
                cdr.byte_order(data, f"sample on {self.topic!r}")
                return RawSample(bytes(data), source_ns)
            return codec.decode(self.type_name, data)
        except ParameterError as exc:
            self.invalid_count += 1
            if not self._logged_malformed:
                self._logged_malformed = True
                _log.warning("dropping malformed sample on %s: %s", self.topic, exc)
            return None


class Service(ABC):
    """Serves one ROS service (DDS backend: the ``rq``/``rr`` topic pair of the ROS mapping).

    Attributes
    ----------
    name : str
        Absolute service name, e.g. ``/drillstring/drillstring_plant/get_parameters``.
    type_name : str
        ROS service type, e.g. ``rcl_interfaces/srv/GetParameters``.
    request_count : int
        Requests answered so far.
    """

    name: str
    type_name: str
    request_count: int = 0

    @abstractmethod
    def close(self) -> None:
        """Stop serving; idempotent."""


class Client(ABC):
    """Calls one ROS service of another node (DDS backend: the ``rq``/``rr`` topic pair).

    Replies are delivered while the transport spins, to the callback given with the request;
    a request nobody answers stays pending until :meth:`forget` (the caller owns timeouts).

    Attributes
    ----------
    name : str
        Absolute service name, e.g. ``/drillstring/drillstring_controller/set_parameters``.
    type_name : str
        ROS service type, e.g. ``rcl_interfaces/srv/SetParameters``.
    """

    name: str
    type_name: str
    #: ROS name and :mod:`~drillstring_common.ros.msgs` class of the request (set by the backend).
    request_type: str
    _req_cls: type
    _closed: bool

    @abstractmethod
    def service_is_ready(self) -> bool:
        """Whether a server of the service is matched (a call would reach it)."""

    def call_async(self, request: Any, on_response: Callback) -> int:
        """Send ``request`` (the ``pkg/srv/Name_Request`` message class of
        :mod:`~drillstring_common.ros.msgs`); ``on_response(response)`` runs in the spinning
        thread when the reply comes. Returns the request's id (for :meth:`forget`).

        Raises
        ------
        ParameterError
            If ``request`` is not of the service's request type.
        TransportError
            If the client is closed or the middleware fails.
        """
        if type(request) is not self._req_cls:
            raise ParameterError(f"client of {self.name!r} sends {self.request_type}, got "
                                 f"{type(request).__name__}")
        if self._closed:
            raise TransportError(f"client of {self.name!r} is closed")
        return self._call(request, on_response)

    @abstractmethod
    def _call(self, request: Any, on_response: Callback) -> int:
        """Send a checked request; the backend's half of :meth:`call_async`."""

    @abstractmethod
    def forget(self, request_id: int) -> None:
        """Give up on a request: a late reply to it is dropped. Idempotent."""

    @abstractmethod
    def close(self) -> None:
        """Destroy the client; pending requests are forgotten. Idempotent."""
