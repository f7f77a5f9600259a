"""drillstring-console: the driller's console, a live web page served from this machine.

Node ``drillstring_console``. Open http://127.0.0.1:8080/ (the address it prints): live plots
of table and bit speed (with vd), table torque and WOB over the last --history s; the
stick-slip severity index (SSI = (w_max - w_min) / (2 w_mean) of the bit speed over the
trailing --ssi-window s, 20 by default, drillstring_sim.metrics) and the plant's stick/slip mode; and controls: WOB
set-point (slider and field, published on wob), controller on/off (controller/enable) and a
choice of vd.

Every command is checked before anything is published: a WOB that is not a finite number
>= 0 N, an enable that is not true/false, an unknown message are refused with a message on
the page, and the plant never sees them. vd is the controller's vd parameter: the console
sets it through the controller's set_parameters service (as `ros2 param set` does) and
shows the controller's answer on the page: set, refused with the controller's reason, no
controller there, or no answer within --vd-timeout s.

Each browser gets a bounded outbox (--outbox updates); one that stalls or leaves loses its
own oldest updates (counted), never slows the rig or another browser. The console's status
(clients, drops per client, refusals, vd requests) goes on /diagnostics every
--diagnostics-period s. The page and its plotting library (uPlot, vendored) come from the
package: no network. Listens on 127.0.0.1 only unless --host says otherwise; prints
`ready http://HOST:PORT/`.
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
from drillstring_common.errors import ParameterError
from drillstring_common.ros import names, topics
from drillstring_common.ros.node_main import add_backend_argument, node_ros_args, ros_node
from drillstring_common.ros.parameter_services import ParameterClient
from drillstring_common.ros.parameters import SetResult
from drillstring_common.ros.topics import CONSOLE_NODE, CONTROLLER_NODE
from drillstring_sim.nodes._console_core import ConsoleCore, VdRequests
from drillstring_sim.nodes._diagnostics import diagnostic_array
from drillstring_sim.nodes._operator import (
    COMMAND_TOPICS,
    VD_PARAMETER,
    OperatorCommand,
    add_view_server_arguments,
)
from drillstring_sim.nodes._plant_node_core import OK, WARN, Diagnostics

PROG = "drillstring-console"
NODE = CONSOLE_NODE
DEFAULT_PORT = 8080


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_view_server_arguments(p, DEFAULT_PORT)
    p.add_argument("--history", type=float, default=180.0, metavar="S",
                   help="node seconds of history in the plots (default 180)")
    p.add_argument("--ssi-window", type=float, default=20.0, metavar="S",
                   help="node seconds the severity index is computed over (default 20, the "
                   "project's convention)")
    p.add_argument("--outbox", type=int, default=64, metavar="N",
                   help="updates queued per browser before the oldest is dropped (default 64)")
    p.add_argument("--vd-timeout", type=float, default=5.0, metavar="S",
                   help="longest wait for the controller's answer to a vd change (default 5)")
    add_backend_argument(p)
    return p


class ConsoleNode:
    """Wires a :class:`~drillstring_sim.nodes._console_core.ConsoleCore` to a transport node,
    and serves it (the :class:`~drillstring_sim.nodes._console_server.Source` of the web
    server).

    Subscription callbacks and service answers run in the spinning (main) thread, the
    server's calls in its own; one lock serialises them. Commands go to the main thread,
    which publishes them or sends them to the controller's parameter service.
    """

    def __init__(self, core: ConsoleCore, node: Any, log: logging.Logger,
                 vd_timeout_s: float = 5.0) -> None:
        from drillstring_common.ros import msgs

        self.msgs, self.core, self.node, self.log = msgs, core, node, log
        self.transport = node.transport
        self.lock = threading.Lock()
        self.inbox: queue.Queue[tuple[int, OperatorCommand]] = queue.Queue()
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
        controller = names.fully_qualified_node_name(node.namespace, CONTROLLER_NODE)
        self.params = ParameterClient(node, controller)
        self.vd = VdRequests(controller, timeout_s=vd_timeout_s)
        self._vd_ids: dict[int, int] = {}  # VdRequests key -> the client's request id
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
        except ParameterError as e:
            self.log.warning("browser %d: refused: %s", client, e)
            return False, f"refused: {e}"
        self.inbox.put((client, cmd))
        self.transport.interrupt()
        if cmd.kind == "vd":
            return True, f"vd = {cmd.value:g} rad/s: asking {self.vd.target}"
        spec = COMMAND_TOPICS[cmd.kind]
        shown = f"{cmd.value / 1e3:g} kN" if cmd.kind == "wob" else str(cmd.value).lower()
        return True, f"{spec.resolve(self.node.namespace)} = {shown} sent"

    # --- main thread ------------------------------------------------------------------------

    def _notify(self, client: int, ok: bool, text: str) -> None:
        (self.log.info if ok else self.log.warning)("browser %d: %s", client, text)
        if self.server is not None:
            self.server.notify(client, ok, text)

    def _service_inbox(self) -> None:
        while True:
            try:
                client, cmd = self.inbox.get_nowait()
            except queue.Empty:
                return
            if cmd.kind == "vd":
                self._request_vd(client, float(cmd.value))
                continue
            m = self.msgs
            msg = m.Float64(data=float(cmd.value)) if cmd.kind == "wob" else m.Bool(data=cmd.value)
            self.pubs[cmd.kind].publish(msg)
            self.log.info("operator set %s = %r", cmd.kind, cmd.value)

    def _request_vd(self, client: int, vd: float) -> None:
        if not self.params.ready():
            self._notify(client, False, f"vd = {vd:g} rad/s: no controller answers at "
                         f"{self.params.client.name} (is drillstring-controller running in "
                         "this namespace and ROS_DOMAIN_ID?)")
            return
        try:
            key = self.vd.add(client, vd, time.monotonic())
        except ParameterError as e:
            self._notify(client, False, str(e))
            return

        def answered(results: list[SetResult]) -> None:
            self._vd_ids.pop(key, None)
            r = results[0] if results else SetResult(False, "an empty answer")
            out = self.vd.answered(key, r.successful, r.reason)
            if out is not None:
                self._notify(*out)

        self._vd_ids[key] = self.params.set({VD_PARAMETER: vd}, answered)

    def _expire_vd(self) -> None:
        for key, client, text in self.vd.expired(time.monotonic()):
            self.params.forget(self._vd_ids.pop(key, -1))
            self._notify(client, False, text)

    def diagnostics(self) -> Diagnostics:
        with self.lock:
            c = dict(self.core.counts)
            last = self.core.last_rejection
        served = list(self.server.diagnostic_values) if self.server is not None else []
        vd = self.vd.counts
        values = [*served, ("commands", str(c["commands"])),
                  ("rejected_commands", str(c["rejected"])), ("last_rejection", last),
                  ("samples", str(c["samples"])),
                  *((f"vd_{k}", str(n)) for k, n in vd.items())]
        dropped = int(dict(served).get("dropped_updates", "0"))
        trouble = dropped or c["rejected"] or vd["refused"] or vd["unanswered"]
        clients = dict(served).get("clients", "0")
        msg = f"{clients} browser(s); {dropped} update(s) dropped, {c['rejected']} refused"
        return Diagnostics(WARN if trouble else OK, f"{self.node.name}: console", msg,
                           "drillstring_sim", tuple(values))

    def run(self, stopper: Stopper, diagnostics_period: float) -> None:
        next_diag = time.monotonic()
        while not stopper.stopped:
            self.transport.spin_once(0.05)
            self._service_inbox()
            self._expire_vd()
            now = time.monotonic()
            if now >= next_diag:
                next_diag = now + diagnostics_period
                with self.lock:
                    t_ns = self.core.t_ns or 0
                self.pub_diag.publish(diagnostic_array(self.diagnostics(), t_ns))
        self._service_inbox()


def _check(args: argparse.Namespace) -> None:
    integer("--port", args.port, 0, 65535)
    integer("--outbox", args.outbox, 1)
    for name in ("history", "ssi_window", "diagnostics_period", "vd_timeout"):
        positive(f"--{name.replace('_', '-')}", getattr(args, name))


def _body(argv: Sequence[str], stopper: Stopper) -> int:
    from drillstring_sim.nodes._console_server import ConsoleServer

    ra = node_ros_args(argv, NODE)
    args = build_parser().parse_args(ra.rest)
    startup(lambda: _check(args))
    logging.getLogger("websockets").setLevel(logging.WARNING)  # not a line per page load
    with ros_node(args, ra, stopper, NODE, args.namespace or topics.DEFAULT_NAMESPACE) as node:
        startup(lambda: node.declare_parameters([]))  # use_sim_time, parameter services
        log = node.get_logger()
        core = ConsoleCore(history_s=args.history, ssi_window_s=args.ssi_window)
        console = ConsoleNode(core, node, log,
                              vd_timeout_s=args.vd_timeout)
        server = ConsoleServer(console, args.host, args.port, outbox_capacity=args.outbox)
        startup(server.start)
        console.server = server
        try:
            url = f"http://{args.host}:{server.port}/"
            log.info("console of %s on %s (%s backend)", node.namespace, url,
                     node.transport.backend)
            print(f"ready {url}", flush=True)
            console.run(stopper, args.diagnostics_period)
        finally:
            server.stop()
    return 0


main = node_main(PROG, _body)


if __name__ == "__main__":
    sys.exit(main())
