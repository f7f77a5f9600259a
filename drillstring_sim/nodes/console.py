"""drillstring-console: the driller's console, a live web page served from this machine.

Node ``drillstring_console``. Open http://127.0.0.1:8080/ (the address it prints): live plots
of table and bit speed (with vd), table torque and WOB over the last --history s; the
stick-slip severity index (SSI = (w_max - w_min) / (2 w_mean) of the bit speed over the
trailing 20 s, drillstring_sim.metrics) and the plant's stick/slip mode; and controls: WOB
set-point (slider and field, published on wob), controller on/off (controller/enable) and a
choice of vd.

Every command is checked before anything is published: a WOB that is not a finite number
>= 0 N, an enable that is not true/false, an unknown message are refused with a message on
the page, and the plant never sees them. vd: the controller takes vd only at start-up, so
the page's vd control is answered with that message until a run-time hook is connected
(drillstring_sim.console.core.ConsoleCore.vd_hook).

Each browser gets a bounded outbox (--outbox updates); one that stalls or leaves loses its
own oldest updates (counted), never slows the rig or another browser. The console's status
(clients, drops per client, refusals) goes on /diagnostics every --diagnostics-period s.
The page and its plotting library (uPlot, vendored) come from the package: no network.
Listens on 127.0.0.1 only unless --host says otherwise; prints `ready http://HOST:PORT/`.
"""

from __future__ import annotations

import argparse
import logging
import math
import queue
import sys
import threading
import time
from collections.abc import Sequence
from typing import Any

from drillstring_sim import topics
from drillstring_sim.errors import ParameterError
from drillstring_sim.nodes._node_main import (
    StartupError,
    Stopper,
    run_node,
    setup_logging,
    startup,
)
from drillstring_sim.nodes._operator import COMMAND_TOPICS, OperatorCommand, diagnostic_array
from drillstring_sim.nodes._plant_node_core import OK, WARN, Diagnostics
from drillstring_sim.nodes._ros_args import parse_ros_args

PROG = "drillstring-console"
NODE = "drillstring_console"
DEFAULT_PORT = 8080


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--namespace", help=f"rig namespace (default {topics.DEFAULT_NAMESPACE}; "
                   "or --ros-args -r __ns:=/NS)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1, loopback only)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT,
                   help=f"TCP port (default {DEFAULT_PORT}; 0 picks a free one)")
    p.add_argument("--history", type=float, default=180.0, metavar="S",
                   help="node seconds of history in the plots (default 180)")
    p.add_argument("--outbox", type=int, default=64, metavar="N",
                   help="updates queued per browser before the oldest is dropped (default 64)")
    p.add_argument("--diagnostics-period", type=float, default=1.0, metavar="S",
                   help="wall seconds between /diagnostics messages (default 1)")
    p.add_argument("--backend", choices=("auto", "dds", "rclpy"), default="auto")
    return p


class ConsoleNode:
    """Wires a :class:`~drillstring_sim.console.core.ConsoleCore` to a transport node, and
    serves it (the :class:`~drillstring_sim.console.server.Source` of the web server).

    Subscription callbacks run in the spinning (main) thread, the server's calls in its
    own; one lock serialises them. Commands go to the main thread, which publishes them.
    """

    def __init__(self, core: Any, node: Any, log: logging.Logger) -> None:
        from drillstring_sim.ros import msgs

        self.msgs, self.core, self.node, self.log = msgs, core, node, log
        self.transport = node.transport
        self.lock = threading.Lock()
        self.inbox: queue.Queue[OperatorCommand] = queue.Queue()
        sub = node.create_subscription
        # joint_states as offered (reliable): the severity window needs every sample; a
        # keep-last writer never waits for a reader, so this cannot hold the plant back
        sub(topics.JOINT_STATES.name, topics.JOINT_STATES.type_name, topics.JOINT_STATES.qos,
            self._on_joint_states)
        for spec, handler in ((topics.WOB, lambda m: self.core.on_wob(m.data)),
                              (topics.CONTROLLER_ENABLE, lambda m: self.core.on_enable(m.data)),
                              (topics.CONTROLLER_STATE,
                               lambda m: self.core.on_controller_state(m.data)),
                              (topics.DIAGNOSTICS, lambda m: self.core.on_diagnostics(m.status))):
            sub(spec.name, spec.type_name, spec.qos, self._locked(handler))
        self.pubs = {kind: node.create_publisher(spec.name, spec.type_name, spec.qos)
                     for kind, spec in COMMAND_TOPICS.items()}
        self.pub_diag = node.create_publisher(topics.DIAGNOSTICS.name,
                                              topics.DIAGNOSTICS.type_name,
                                              topics.DIAGNOSTICS.qos)
        self.server: Any = None

    def _locked(self, handler):
        def run(msg: Any) -> None:
            with self.lock:
                handler(msg)
        return run

    def _on_joint_states(self, js: Any) -> None:
        with self.lock:
            self.core.on_joint_state(self.msgs.to_nanoseconds(js.header.stamp), js.position,
                                     js.velocity, js.effort)

    # --- Source (the server's thread) -------------------------------------------------------

    def history(self) -> dict[str, Any]:
        with self.lock:
            return self.core.history()

    def poll(self) -> list[dict[str, Any]]:
        with self.lock:
            return self.core.take_new()

    def status(self) -> dict[str, Any]:
        with self.lock:
            return self.core.status()

    def submit(self, client: int, text: str | bytes) -> tuple[bool, str]:
        try:
            with self.lock:
                cmd = self.core.command(text)
            if cmd.kind == "vd":
                return True, self.core.vd_hook(float(cmd.value))
        except ParameterError as e:
            self.log.warning("browser %d: refused: %s", client, e)
            return False, f"refused: {e}"
        self.inbox.put(cmd)
        self.transport.interrupt()
        spec = COMMAND_TOPICS[cmd.kind]
        shown = f"{cmd.value / 1e3:g} kN" if cmd.kind == "wob" else str(cmd.value).lower()
        return True, f"{spec.resolve(self.node.namespace)} = {shown} sent"

    # --- main thread ------------------------------------------------------------------------

    def _service_inbox(self) -> None:
        while True:
            try:
                cmd = self.inbox.get_nowait()
            except queue.Empty:
                return
            m = self.msgs
            msg = m.Float64(data=float(cmd.value)) if cmd.kind == "wob" else m.Bool(data=cmd.value)
            self.pubs[cmd.kind].publish(msg)
            self.log.info("operator set %s = %r", cmd.kind, cmd.value)

    def diagnostics(self) -> Diagnostics:
        with self.lock:
            c = dict(self.core.counts)
            last = self.core.last_rejection
        served = list(self.server.diagnostic_values) if self.server is not None else []
        values = [*served, ("commands", str(c["commands"])),
                  ("rejected_commands", str(c["rejected"])), ("last_rejection", last),
                  ("samples", str(c["samples"]))]
        dropped = int(dict(served).get("dropped_updates", "0"))
        level = WARN if (dropped or c["rejected"]) else OK
        clients = dict(served).get("clients", "0")
        msg = f"{clients} browser(s); {dropped} update(s) dropped, {c['rejected']} refused"
        return Diagnostics(level, "drillstring_console: console", msg, "drillstring_sim",
                           tuple(values))

    def run(self, stopper: Stopper, diagnostics_period: float) -> None:
        next_diag = time.monotonic()
        while not stopper.stopped:
            self.transport.spin_once(0.05)
            self._service_inbox()
            now = time.monotonic()
            if now >= next_diag:
                next_diag = now + diagnostics_period
                with self.lock:
                    t_ns = self.core.t_ns or 0
                self.pub_diag.publish(diagnostic_array(self.diagnostics(), t_ns))
        self._service_inbox()


def _check(args: argparse.Namespace) -> None:
    if not 0 <= args.port <= 65535:
        raise StartupError(f"--port {args.port}: must be in 0..65535")
    if args.outbox < 1:
        raise StartupError(f"--outbox {args.outbox}: must be >= 1")
    for name in ("history", "diagnostics_period"):
        v = getattr(args, name)
        if not (math.isfinite(v) and v > 0):
            raise StartupError(f"--{name.replace('_', '-')} {v!r}: must be a finite number > 0")


def _body(argv: Sequence[str], stopper: Stopper) -> int:
    from drillstring_sim.console.core import ConsoleCore
    from drillstring_sim.console.server import ConsoleServer
    from drillstring_sim.ros.transport import create_transport

    ra = startup(lambda: parse_ros_args(argv))
    args = build_parser().parse_args(ra.rest)
    _check(args)
    namespace = args.namespace or ra.namespace or topics.DEFAULT_NAMESPACE
    log = setup_logging(ra.node_name or NODE)
    logging.getLogger("websockets").setLevel(logging.WARNING)  # not a line per page load
    core = ConsoleCore(history_s=args.history)
    transport = startup(lambda: create_transport(args.backend))
    stopper.on_stop(transport.interrupt)
    try:
        node = startup(lambda: transport.create_node(ra.node_name or NODE, namespace))
        console = ConsoleNode(core, node, log)
        server = ConsoleServer(console, args.host, args.port, outbox_capacity=args.outbox)
        startup(server.start)
        console.server = server
        try:
            url = f"http://{args.host}:{server.port}/"
            log.info("console of %s on %s (%s backend)", node.namespace, url, transport.backend)
            print(f"ready {url}", flush=True)
            console.run(stopper, args.diagnostics_period)
        finally:
            server.stop()
    finally:
        transport.close()
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    return run_node(PROG, lambda stopper: _body(argv, stopper))


if __name__ == "__main__":
    sys.exit(main())
