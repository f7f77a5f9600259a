"""The Foxglove bridge's logic without a transport or a server: channels, time, client input.

:class:`BridgeCore` decides everything :mod:`drillstring_sim.nodes.foxglove` does between the
rig's topics and Foxglove clients, so it is tested without DDS, sockets or the SDK:

- **channels**: one per rig topic (:data:`drillstring_common.ros.topics.ALL_TOPICS` under the
  namespace), schema encoding ``ros2msg`` with the rosbag2 schema text of the type
  (:func:`drillstring_common.ros.typesupport.msgdef`), message encoding ``cdr``; payloads go out
  as the CDR bytes received, never re-encoded;
- **time** (:class:`TimeSource`): the last ``/clock`` in sim and lockstep runs, wall time
  otherwise; every message's log time and the server's time messages come from it;
- **client publishing**: a client may advertise ``wob`` (std_msgs/Float64) and
  ``controller/enable`` (std_msgs/Bool) in ``cdr`` or ``json``; every message is decoded and
  checked (:func:`~drillstring_sim.nodes._operator.operator_command`) and rate-limited per
  client before it becomes a command; anything else is refused with a message naming what
  was wrong, and counted.

Subscriptions never hold the rig back: streams are read BEST_EFFORT (a reliable writer does
not wait for a best-effort reader), latched set-points RELIABLE + TRANSIENT_LOCAL so a new
bridge shows the WOB in force.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

from drillstring_common.errors import ParameterError
from drillstring_common.ros import names, topics, typesupport
from drillstring_common.ros.qos import QosProfile
from drillstring_sim.nodes._operator import (
    COMMAND_TOPICS,
    OperatorCommand,
    RateLimit,
    operator_command,
)
from drillstring_sim.nodes._plant_node_core import OK, WARN, Diagnostics
from drillstring_sim.nodes.recorder import stamp_of

#: Encodings clients may publish in (the Foxglove app picks the first it supports).
CLIENT_ENCODINGS = ("cdr", "json")
CLOCK_MODES = ("auto", "sim", "wall")


def subscription_qos(offered: QosProfile) -> QosProfile:
    """What the bridge reads a topic with: latched as offered, streams best effort."""
    if offered.durability == "transient_local":
        return offered
    return QosProfile("keep_last", max(offered.depth, 1), "best_effort", "volatile")


@dataclass(frozen=True)
class BridgeChannel:
    """One rig topic as a Foxglove channel.

    Attributes
    ----------
    topic : str
        Absolute ROS name (the Foxglove topic).
    type_name : str
        ROS type, also the Foxglove schema name (``std_msgs/msg/Float64``).
    schema : str
        ``ros2msg`` schema text (the .msg text and its dependencies).
    qos : QosProfile
        QoS the bridge subscribes with.
    """

    topic: str
    type_name: str
    schema: str
    qos: QosProfile


def bridge_channels(namespace: str = topics.DEFAULT_NAMESPACE) -> tuple[BridgeChannel, ...]:
    """The channels for every rig topic under ``namespace``."""
    ns = names.normalize_namespace(namespace)
    return tuple(
        BridgeChannel(spec.resolve(ns), spec.type_name, typesupport.msgdef(spec.type_name),
                      subscription_qos(spec.qos))
        for spec in topics.ALL_TOPICS
    )


class TimeSource:
    """Log times for the bridge: sim time from ``/clock``, or wall time.

    Parameters
    ----------
    mode : {"auto", "sim", "wall"}
        ``auto``: wall time until the first ``/clock`` arrives, sim time from then on (a
        wall-mode rig publishes no ``/clock``); ``sim``: the last ``/clock``, 0 before the
        first; ``wall``: always the wall clock.
    """

    def __init__(self, mode: str = "auto") -> None:
        if mode not in CLOCK_MODES:
            raise ParameterError(f"clock mode {mode!r}: must be one of {', '.join(CLOCK_MODES)}")
        self.mode = mode
        self.clock_ns: int | None = None

    @property
    def sim(self) -> bool:
        """Whether times are sim times now."""
        return self.mode == "sim" or (self.mode == "auto" and self.clock_ns is not None)

    def on_clock(self, t_ns: int) -> None:
        """A ``/clock`` value (ns) arrived."""
        self.clock_ns = int(t_ns)

    def now_ns(self, wall_ns: int) -> int:
        """The log time of a message arriving at wall time ``wall_ns`` (ns since the epoch)."""
        if self.mode == "wall" or not self.sim:
            return int(wall_ns)
        return self.clock_ns or 0


@dataclass(frozen=True)
class _ClientChannel:
    kind: str
    type_name: str
    encoding: str


class BridgeCore:
    """Channels, time and client input of the Foxglove bridge (no I/O, time as arguments).

    Parameters
    ----------
    namespace : str
        The rig's namespace.
    clock : {"auto", "sim", "wall"}
        See :class:`TimeSource`.
    rate, burst : float, int
        Per-client limit on published messages (messages/s sustained, burst).

    Attributes
    ----------
    channels : tuple of BridgeChannel
    time : TimeSource
    counts : dict of str to int
        forwarded (samples handed to the server), client_messages, commands, rejected,
        rate_limited, outbox_full_reports (the SDK's own "outbox for client ... full" log
        lines: it drops the oldest message of a client that is behind, and reports that at
        most once per 30 s without a count).
    """

    def __init__(self, namespace: str = topics.DEFAULT_NAMESPACE, clock: str = "auto",
                 rate: float = 20.0, burst: int = 20) -> None:
        self.namespace = names.normalize_namespace(namespace)
        self.channels = bridge_channels(self.namespace)
        self.time = TimeSource(clock)
        self._types = {c.topic: c.type_name for c in self.channels}
        self._publishable = {spec.resolve(self.namespace): (kind, spec.type_name)
                             for kind, spec in COMMAND_TOPICS.items()}
        self._client_channels: dict[tuple[int, int], _ClientChannel | str] = {}
        self._limits: dict[int, RateLimit] = {}
        self._rate, self._burst = rate, burst
        self._subscribed: dict[int, int] = {}
        self.counts = dict.fromkeys(("forwarded", "client_messages", "commands", "rejected",
                                     "rate_limited", "outbox_full_reports"), 0)
        self.last_rejection = ""

    # --- rig side ---------------------------------------------------------------------------

    def on_sample(self, topic: str, data: bytes, wall_ns: int) -> int:
        """A sample of ``topic`` arrived at ``wall_ns``; returns its log time (ns).

        A ``/clock`` sample moves the time source first, so it carries its own time.
        """
        if self._types.get(topic) == topics.CLOCK_TOPIC.type_name:
            t = stamp_of(topics.CLOCK_TOPIC.type_name, data)
            if t is not None:
                self.time.on_clock(t)
        self.counts["forwarded"] += 1
        return self.time.now_ns(wall_ns)

    # --- client side ------------------------------------------------------------------------

    def on_subscribe(self, client: int) -> None:
        self._subscribed[client] = self._subscribed.get(client, 0) + 1

    def on_unsubscribe(self, client: int) -> None:
        n = self._subscribed.get(client, 0) - 1
        if n > 0:
            self._subscribed[client] = n
        else:
            self._subscribed.pop(client, None)

    def on_client_advertise(self, client: int, channel: int, topic: str, encoding: str,
                            schema_name: str) -> str | None:
        """A client advertised a channel to publish on; returns a refusal message, or None."""
        try:
            full = names.resolve_topic_name(topic, self.namespace)
        except ValueError:
            full = topic
        reason = None
        if full not in self._publishable:
            allowed = ", ".join(sorted(self._publishable))
            reason = f"topic {topic!r}: clients may publish only on {allowed}"
        else:
            kind, type_name = self._publishable[full]
            if schema_name not in (type_name, type_name.replace("/msg/", "/")):
                reason = f"{full} carries {type_name}, not {schema_name!r}"
            elif encoding not in CLIENT_ENCODINGS:
                reason = (f"{full}: encoding {encoding!r} is not accepted; use "
                          f"{' or '.join(CLIENT_ENCODINGS)}")
        if reason is not None:
            self._client_channels[(client, channel)] = reason
            self._refuse(reason)
            return reason
        self._client_channels[(client, channel)] = _ClientChannel(kind, type_name, encoding)
        return None

    def on_client_unadvertise(self, client: int, channel: int) -> None:
        self._client_channels.pop((client, channel), None)

    def on_client_message(self, client: int, channel: int, data: bytes,
                          now: float) -> OperatorCommand:
        """One message a client published, received at monotonic time ``now`` (s).

        Raises
        ------
        ParameterError
            If the message is refused (unknown or refused channel, undecodable, invalid
            value, over the client's rate limit); the message says why.
        """
        self.counts["client_messages"] += 1
        limit = self._limits.setdefault(client, RateLimit(self._rate, self._burst))
        if not limit.allow(now):
            self.counts["rate_limited"] += 1
            raise self._refuse(f"client {client}: more than {self._rate:g} messages/s; "
                               "message dropped", count=False)
        ch = self._client_channels.get((client, channel))
        if ch is None:
            raise self._refuse(f"client {client}: channel {channel} was not advertised")
        if isinstance(ch, str):
            raise self._refuse(ch)
        try:
            value = self._decode(ch, data)
            cmd = operator_command(ch.kind, value)
        except ParameterError as e:
            raise self._refuse(f"{ch.kind} refused: {e}") from None
        self.counts["commands"] += 1
        return cmd

    def on_client_gone(self, client: int) -> None:
        """Forget a disconnected client's channels and rate limit."""
        for key in [k for k in self._client_channels if k[0] == client]:
            del self._client_channels[key]
        self._limits.pop(client, None)
        self._subscribed.pop(client, None)

    def on_outbox_full_report(self) -> None:
        self.counts["outbox_full_reports"] += 1

    @staticmethod
    def _decode(ch: _ClientChannel, data: bytes) -> object:
        if ch.encoding == "cdr":
            from drillstring_common.ros import msgs

            return msgs.decode(ch.type_name, data).data
        try:
            obj = json.loads(bytes(data).decode("utf-8"))
        except (UnicodeDecodeError, ValueError) as e:
            raise ParameterError(f"not JSON ({e})") from None
        if not isinstance(obj, dict) or set(obj) != {"data"}:
            raise ParameterError(f"{ch.type_name} as JSON must be {{\"data\": ...}}, got "
                                 f"{str(obj)[:80]}")
        return obj["data"]

    def _refuse(self, message: str, count: bool = True) -> ParameterError:
        if count:
            self.counts["rejected"] += 1
        self.last_rejection = message
        return ParameterError(message)

    # --- status -----------------------------------------------------------------------------

    @property
    def clients(self) -> int:
        """Clients with at least one subscription or advertised channel."""
        return len(set(self._subscribed) | {c for c, _ in self._client_channels})

    def diagnostics(self, extra: dict[str, str] | None = None) -> Diagnostics:
        """The bridge's status; WARN once a client's message was refused or dropped."""
        c = self.counts
        values = [("clients", str(self.clients)),
                  ("time_source", "sim (/clock)" if self.time.sim else "wall"),
                  *((k, str(v)) for k, v in c.items()),
                  ("last_rejection", self.last_rejection)]
        values += sorted((extra or {}).items())
        trouble = c["rejected"] + c["rate_limited"] + c["outbox_full_reports"]
        level = WARN if trouble else OK
        msg = (f"{self.clients} client(s); {c['rejected']} refused, {c['rate_limited']} over the "
               f"rate limit, {c['outbox_full_reports']} outbox-full report(s)" if trouble
               else f"{self.clients} client(s)")
        return Diagnostics(level, f"{topics.FOXGLOVE_NODE}: bridge", msg, "drillstring_sim",
                           tuple(values))
