"""Observer node ``drillstring_observer``: the bit speed of a distributed string from surface signals.

Subscribes ``joint_states`` (sensor_msgs/JointState) and ``wob`` (std_msgs/Float64, N, latched
or from any publisher); publishes ``bit_velocity_estimate`` (std_msgs/Float64, rad/s) once per
accepted joint_states message. The estimate is that of
:class:`~drillstring_sim.wells.observer.BitSpeedObserver` on the string of the well preset WELL
(``config/wells/*.yaml``, the parameters it gives ``/drillstring/drillstring_plant``): the model
is fed the top-drive speed (velocity of the joint ``--speed-joint``, default ``top_drive``) and
the surface torque (effort of the joint ``--torque-joint``, default ``torque_sub``: a
distributed plant's probe at depth 0), never the bit's joint. The observer's time is the
joint_states header stamp, so a live run and a replayed bag give the same estimates. Until a
``wob`` message arrives it uses ``--wob`` (default: the preset's ``wob``).

Bad samples (missing joints, non-finite values, a stamp that goes back) are rejected, counted
and logged once per incident; a stamp more than 1 s back restarts the observer (a looping
replay). Exit status as every node (drillstring_common.cli): 0 stopped by SIGINT/SIGTERM,
2 bad arguments or preset, 1 a failure while running.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from drillstring_common.cli import Stopper, node_main, startup
from drillstring_common.ros import topics
from drillstring_common.ros.node_main import add_backend_argument, node_ros_args, ros_node
from drillstring_sim.nodes._observer_core import SPEED_JOINT, TORQUE_JOINT, ObserverCore
from drillstring_sim.wells.config import load_well
from drillstring_sim.wells.observer import BitSpeedObserver

PROG = "drillstring-observer"
NODE = "drillstring_observer"
#: Longest wait for a bit_velocity_estimate subscriber before the first estimate (s).
FIRST_MATCH_TIMEOUT_S = 30.0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("well", type=Path, help="well preset: the string model (config/wells/*.yaml)")
    p.add_argument("--cell-time", type=float, metavar="S",
                   help="grid of the observer's string: one element per S s of wave travel "
                   "(default: the preset's physics step)")
    p.add_argument("--cells", type=int, metavar="N",
                   help="or: N elements (as the plant's cells parameter)")
    p.add_argument("--speed-joint", default=SPEED_JOINT, metavar="NAME",
                   help=f"joint whose velocity is the surface speed (default {SPEED_JOINT})")
    p.add_argument("--torque-joint", default=TORQUE_JOINT, metavar="NAME",
                   help=f"joint whose effort is the surface torque (default {TORQUE_JOINT})")
    p.add_argument("--wob", type=float, metavar="N",
                   help="weight on bit until a wob message arrives (default: the preset's)")
    p.add_argument("--wait-subscribers", type=int, default=0, metavar="N",
                   help="before the first estimate, wait (up to 30 s) until N nodes subscribe "
                   "bit_velocity_estimate (drillstring-rig: 1, the controller that waits for "
                   "it; default 0)")
    p.add_argument("--namespace", help=f"rig namespace (default {topics.DEFAULT_NAMESPACE}; "
                   "or --ros-args -r __ns:=/NS)")
    add_backend_argument(p)
    return p


class ObserverNode:
    """Wires an :class:`ObserverCore` to a transport node."""

    def __init__(self, core: ObserverCore, node: Any, log: logging.Logger,
                 wait_subscribers: int = 0) -> None:
        from drillstring_common.ros import msgs

        self.msgs, self.core, self.log = msgs, core, log
        self.transport = node.transport
        self.pending_wob: list[float] = []
        self.pending_js: list[Any] = []
        # WOB first: a dispatch takes subscriptions in creation order
        self.sub_wob = node.create_setpoint_subscription(
            topics.WOB.name, topics.WOB.type_name, lambda m: self.pending_wob.append(m.data))
        self.sub_js = node.create_subscription(topics.JOINT_STATES.name,
                                               topics.JOINT_STATES.type_name,
                                               topics.JOINT_STATES.qos, self.pending_js.append)
        spec = topics.BIT_VELOCITY_ESTIMATE
        self.pub = node.create_publisher(spec.name, spec.type_name, spec.qos)
        self.wait_subscribers = wait_subscribers

    def _process(self) -> None:
        # set-points before the samples that arrived with them (no order between topics)
        for wob in self.pending_wob:
            self.core.on_wob(wob)
        self.pending_wob.clear()
        batch = self.pending_js[:]
        self.pending_js.clear()
        for js in batch:
            est = self.core.on_joint_state(self.msgs.to_seconds(js.header.stamp), js.name,
                                           js.velocity, js.effort)
            if est is not None:
                if self.wait_subscribers:  # a controller waiting for it must get the first
                    n, self.wait_subscribers = self.wait_subscribers, 0
                    if not self.pub.wait_for_subscribers(n, FIRST_MATCH_TIMEOUT_S):
                        self.log.warning("fewer than %d bit_velocity_estimate subscriber(s) "
                                         "after %g s: publishing anyway", n,
                                         FIRST_MATCH_TIMEOUT_S)
                self.pub.publish(self.msgs.Float64(data=est.bit_speed))
        for level, text in self.core.drain_logs():
            self.log.log(level, text)

    def spin(self, stopper: Stopper) -> None:
        spin = self.transport.spin_once
        while not stopper.stopped:
            spin(0.5)
            if self.pending_js or self.pending_wob:
                spin(0.0)  # whatever arrived with it
                self._process()


def _core(args: argparse.Namespace, namespace: str) -> ObserverCore:
    # the plant's parameters in WELL: a preset's (/**/drillstring_plant) or a rig's params file
    cfg = load_well(args.well, fqn=f"{namespace.rstrip('/')}/{topics.PLANT_NODE}")
    obs = BitSpeedObserver(cfg.string, cells=args.cells, cell_time=args.cell_time,
                           physics_step=cfg.physics_step,
                           wob=cfg.wob if args.wob is None else args.wob)
    return ObserverCore(obs, speed_joint=args.speed_joint, torque_joint=args.torque_joint)


def _body(argv: Sequence[str], stopper: Stopper) -> int:
    ra = node_ros_args(argv, NODE)
    args = build_parser().parse_args(ra.rest)
    namespace = args.namespace or topics.DEFAULT_NAMESPACE
    core = startup(lambda: _core(args, namespace))  # a bad preset: bad input, before any DDS
    with ros_node(args, ra, stopper, NODE, namespace) as node:
        startup(lambda: node.declare_parameters([]))
        log = node.get_logger()
        on = ObserverNode(core, node, log, args.wait_subscribers)
        log.info("%s: %s, %d cells, speed from %r, torque from %r; backend %s",
                 node.fully_qualified_name, args.well.name, core.observer.mesh.cells,
                 core.speed_joint, core.torque_joint, node.transport.backend)
        print("ready", flush=True)
        on.spin(stopper)
        log.info("stopped: %s", ", ".join(f"{k} {v}" for k, v in core.counts.items()))
    return 0


main = node_main(PROG, _body)


if __name__ == "__main__":
    sys.exit(main())
