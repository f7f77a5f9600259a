"""drillstring-foxglove: the rig live in the Foxglove app, over the Foxglove WebSocket protocol.

Node ``drillstring_foxglove``. Subscribes every rig topic under the namespace (plus /clock
and /diagnostics) and serves them with the foxglove-sdk WebSocket server: one channel per
topic, schema encoding ros2msg, message encoding cdr, the payloads exactly as received
from DDS. In sim and lockstep runs the server's time is /clock (the "time" capability) and
every message carries the sim time of its arrival; in wall runs, the wall clock.

Clients may publish (the "clientPublish" capability) on wob (std_msgs/Float64, N) and
controller/enable (std_msgs/Bool), e.g. from Foxglove's Publish panel. Each message is
checked: a WOB that is NaN, infinite, negative or not a Float64 is refused with a status
message to the clients and never published; so is anything on another topic and more
than --rate-limit messages/s from one client.

A client that stalls or leaves never slows the rig: the SDK keeps a bounded outbox per
client (--backlog messages, the oldest dropped when full) and the rig side never waits for
it. The bridge publishes its own status on /diagnostics (clients, refusals, the SDK's
outbox-full reports) every --diagnostics-period s.

Listens on 127.0.0.1 only unless --host says otherwise. Prints `ready ws://HOST:PORT` on
stdout once it serves. Open it in Foxglove with "Open connection" -> "Foxglove WebSocket",
and import config/foxglove/rig.json as the layout.
"""

from __future__ import annotations

import argparse
import logging
import queue
import sys
import threading
import time
from collections.abc import Sequence
from typing import Any

from drillstring_common.checks import integer, positive
from drillstring_common.cli import Stopper, node_main, startup
from drillstring_common.errors import ParameterError, StartupError
from drillstring_common.ros import topics
from drillstring_common.ros.node_main import add_backend_argument, node_ros_args, ros_node
from drillstring_common.ros.topics import FOXGLOVE_NODE
from drillstring_sim.nodes._diagnostics import diagnostic_array
from drillstring_sim.nodes._foxglove_core import CLIENT_ENCODINGS, CLOCK_MODES, BridgeCore
from drillstring_sim.nodes._operator import (
    COMMAND_TOPICS,
    OperatorCommand,
    add_view_server_arguments,
)

PROG = "drillstring-foxglove"
NODE = FOXGLOVE_NODE
DEFAULT_PORT = 8765
#: Wall-clock runs: how often the server's time is sent, s.
WALL_TIME_PERIOD_S = 0.1
#: The SDK logs this (at most every 30 s) when it drops a client's oldest queued message.
_SDK_OUTBOX_LOGGER = "foxglove.websocket.connected_client.send_lossy"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_view_server_arguments(p, DEFAULT_PORT)
    p.add_argument("--clock", choices=CLOCK_MODES, default="auto",
                   help="time source: sim (/clock), wall, or auto (sim once a /clock "
                   "arrives; default)")
    p.add_argument("--backlog", type=int, default=1024, metavar="N",
                   help="per-client outbox, messages (default 1024; the oldest is dropped)")
    p.add_argument("--rate-limit", type=float, default=20.0, metavar="HZ",
                   help="messages/s one client may publish (default 20)")
    add_backend_argument(p)
    return p


class _OutboxFullCounter(logging.Handler):
    """Counts the SDK's "outbox for client ... full" reports (its only sign of drops)."""

    def __init__(self, on_report) -> None:
        super().__init__(logging.INFO)
        self.on_report = on_report

    def emit(self, record: logging.LogRecord) -> None:
        if "full" in record.getMessage():
            self.on_report()


class _Listener:
    """foxglove-sdk ServerListener: client events into the core, under the bridge's lock.

    Runs in the SDK's threads; commands and refusals go to the main thread's queue.
    """

    def __init__(self, bridge: FoxgloveBridge) -> None:
        self.bridge = bridge

    def on_subscribe(self, client, channel) -> None:
        with self.bridge.lock:
            self.bridge.core.on_subscribe(client.id)

    def on_unsubscribe(self, client, channel) -> None:
        with self.bridge.lock:
            self.bridge.core.on_unsubscribe(client.id)

    def on_client_advertise(self, client, channel) -> None:
        with self.bridge.lock:
            refusal = self.bridge.core.on_client_advertise(
                client.id, channel.id, channel.topic, channel.encoding, channel.schema_name)
        if refusal is not None:
            self.bridge.inbox.put(("refused", refusal))

    def on_client_unadvertise(self, client, client_channel_id) -> None:
        with self.bridge.lock:
            self.bridge.core.on_client_unadvertise(client.id, client_channel_id)

    def on_message_data(self, client, client_channel_id, data) -> None:
        try:
            with self.bridge.lock:
                cmd = self.bridge.core.on_client_message(client.id, client_channel_id, data,
                                                         time.monotonic())
        except ParameterError as e:
            self.bridge.inbox.put(("refused", str(e)))
        else:
            self.bridge.inbox.put(("command", cmd))
        self.bridge.wake()


class FoxgloveBridge:
    """Wires a :class:`BridgeCore` to a transport node and a foxglove-sdk server."""

    def __init__(self, core: BridgeCore, node: Any, args: argparse.Namespace,
                 log: logging.Logger) -> None:
        import foxglove
        from foxglove.websocket import Capability

        from drillstring_common.ros import msgs

        self.foxglove, self.msgs = foxglove, msgs
        self.core, self.node, self.log = core, node, log
        self.transport = node.transport
        self.lock = threading.Lock()
        self.inbox: queue.Queue[tuple[str, Any]] = queue.Queue()
        self.ctx = foxglove.Context()
        self.fx_channels = {
            ch.topic: foxglove.Channel(
                ch.topic, message_encoding="cdr", context=self.ctx,
                schema=foxglove.Schema(name=ch.type_name, encoding="ros2msg",
                                       data=ch.schema.encode("utf-8")))
            for ch in core.channels
        }
        self.pubs = {kind: node.create_publisher(spec.name, spec.type_name, spec.qos)
                     for kind, spec in COMMAND_TOPICS.items()}
        self.pub_diag = node.create_publisher(topics.DIAGNOSTICS.name,
                                              topics.DIAGNOSTICS.type_name,
                                              topics.DIAGNOSTICS.qos)
        # /clock first: a dispatch takes subscriptions in creation order, and the plant sends
        # /clock = t_k before sample k, so the sample gets log time t_k
        ordered = sorted(core.channels, key=lambda ch: ch.topic != topics.CLOCK_TOPIC.name)
        # raw: the CDR as received goes to the clients, never decoded and re-encoded
        self.subs = [node.create_raw_subscription(
            ch.topic, ch.type_name, ch.qos, lambda s, t=ch.topic: self._on_raw(t, s.data))
            for ch in ordered]
        self._outbox_log = _OutboxFullCounter(self._on_outbox_full)
        logging.getLogger(_SDK_OUTBOX_LOGGER).addHandler(self._outbox_log)
        self.server = foxglove.start_server(
            name=f"drillstring-rig {core.namespace}", host=args.host, port=args.port,
            capabilities=[Capability.ClientPublish, Capability.Time],
            supported_encodings=list(CLIENT_ENCODINGS), server_listener=_Listener(self),
            context=self.ctx, message_backlog_size=args.backlog,
        )
        self._last_time_sent = 0.0

    def _on_outbox_full(self) -> None:
        with self.lock:
            self.core.on_outbox_full_report()

    def wake(self) -> None:
        self.transport.interrupt()

    # --- rig -> clients ---------------------------------------------------------------------

    def _on_raw(self, topic: str, data: bytes) -> None:
        with self.lock:
            was_sim = self.core.time.sim
            log_ns = self.core.on_sample(topic, data, time.time_ns())
        if topic == topics.CLOCK_TOPIC.name and self.core.time.sim:
            self.server.broadcast_time(log_ns)
        elif was_sim != self.core.time.sim:
            self.log.info("time source: /clock from now on")
        self.fx_channels[topic].log(data, log_time=log_ns)

    # --- clients -> rig ---------------------------------------------------------------------

    def _service_inbox(self) -> None:
        while True:
            try:
                what, item = self.inbox.get_nowait()
            except queue.Empty:
                return
            if what == "command":
                self._publish(item)
            else:
                self.log.warning("refused client input: %s", item)
                self.server.publish_status(
                    f"{item} (nothing was published; the plant keeps the last valid value)",
                    self.foxglove.StatusLevel.Warning, "drillstring-refused")

    def _publish(self, cmd: OperatorCommand) -> None:
        m = self.msgs
        msg = m.Float64(data=float(cmd.value)) if cmd.kind == "wob" else m.Bool(data=cmd.value)
        self.pubs[cmd.kind].publish(msg)
        self.log.info("client set %s = %r", cmd.kind, cmd.value)
        self.server.publish_status(f"{cmd.kind} = {cmd.value!r} published",
                                   self.foxglove.StatusLevel.Info, "drillstring-command")

    def publish_diagnostics(self) -> None:
        with self.lock:
            diag = self.core.diagnostics({"port": str(self.server.port)})
            t_ns = self.core.time.now_ns(time.time_ns())
        self.pub_diag.publish(diagnostic_array(diag, t_ns))

    def run(self, stopper: Stopper, diagnostics_period: float) -> None:
        next_diag = time.monotonic()
        while not stopper.stopped:
            self.transport.spin_once(0.05)
            self._service_inbox()
            now = time.monotonic()
            if not self.core.time.sim and now - self._last_time_sent >= WALL_TIME_PERIOD_S:
                self._last_time_sent = now
                self.server.broadcast_time(time.time_ns())
            if now >= next_diag:
                next_diag = now + diagnostics_period
                self.publish_diagnostics()
        self._service_inbox()

    def close(self) -> None:
        logging.getLogger(_SDK_OUTBOX_LOGGER).removeHandler(self._outbox_log)
        self.server.stop()


def _check(args: argparse.Namespace) -> None:
    integer("--port", args.port, 0, 65535)
    integer("--backlog", args.backlog, 1)
    positive("--rate-limit", args.rate_limit)
    positive("--diagnostics-period", args.diagnostics_period)


def _body(argv: Sequence[str], stopper: Stopper) -> int:
    ra = node_ros_args(argv, NODE)
    args = build_parser().parse_args(ra.rest)
    startup(lambda: _check(args))
    import foxglove

    with ros_node(args, ra, stopper, NODE, args.namespace or topics.DEFAULT_NAMESPACE) as node:
        startup(lambda: node.declare_parameters([]))  # use_sim_time, parameter services
        log = node.get_logger()
        # the namespace after --ros-args remaps: the rig's topics are resolved under it
        core = startup(lambda: BridgeCore(node.namespace, clock=args.clock,
                                          rate=args.rate_limit,
                                          burst=max(1, int(args.rate_limit))))
        # the SDK's Rust log lines go to Python logging; its outbox reports are counted there
        foxglove.set_log_level("INFO")
        try:
            bridge = FoxgloveBridge(core, node, args, log)
        except RuntimeError as e:  # the SDK: address in use, bad host
            raise StartupError(f"cannot serve on {args.host}:{args.port}: {e}") from None
        try:
            url = f"ws://{args.host}:{bridge.server.port}"
            log.info("serving %d topics of %s on %s (%s backend)", len(core.channels),
                     core.namespace, url, node.transport.backend)
            print(f"ready {url}", flush=True)
            bridge.run(stopper, args.diagnostics_period)
        finally:
            bridge.close()
        c = core.counts
        log.info("stopped: %d samples forwarded, %d client commands, %d refused",
                 c["forwarded"], c["commands"], c["rejected"] + c["rate_limited"])
    return 0


main = node_main(PROG, _body)


if __name__ == "__main__":
    sys.exit(main())
