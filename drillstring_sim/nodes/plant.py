"""Plant node ``drillstring_plant``: the drill string integrated live, as a ROS 2 node.

Publishes (under the namespace, ``/drillstring`` by default) ``joint_states``
(sensor_msgs/JointState: rad, rad/s, effort[0] = drive torque held now, effort[-1] = rock-bit
torque, N·m; a distributed string's probes carry the pipe torque there, so a probe at 0 m
is the torque sub), ``table_velocity`` and ``bit_velocity`` (std_msgs/Float64, rad/s) every
publish period, stamped at exact multiples of the period in node time (0 at start), and
``/diagnostics``. Subscribes ``table_torque`` (held between commands) and ``wob`` (latched).

Time modes: ``wall`` (real time, physics step deadlines, overruns counted), ``sim`` (rate x
real time, publishes ``/clock``), ``lockstep`` (after sample k the plant waits for the
command computed from it and for ``--lockstep-peers`` acks on ``lockstep/ack``, then
advances; deterministic). A peer's ack stamped t_h covers every sample up to t_h; when the
plant has the command but still lacks an ack, it says so once on ``lockstep/hold`` (latched),
so a peer that acks ahead need not read every sample.

Parameters come from ``--ros-args --params-file FILE -p name:=value`` (node key
``drillstring_plant``); ``-r __ns:=/ns`` and ``-r __node:=name`` rename. ``string_model``
selects the string: ``lumped`` (default, the paper's 4-disk chain, config/paper.yaml) or
``distributed`` (a well preset, config/wells/*.yaml).
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from drillstring_common.cli import Stopper, node_main, startup
from drillstring_common.errors import StartupError
from drillstring_common.ros import topics
from drillstring_common.ros.clock import TIME_MODES, check_rate
from drillstring_common.ros.latency import LatencyHistogram
from drillstring_common.ros.node_main import add_backend_argument, ros_node
from drillstring_common.ros.parameters import LiveConfig
from drillstring_common.ros.realtime import add_realtime_arguments, poll_seconds, poll_then_spin
from drillstring_common.ros.ros_args import parse_ros_args
from drillstring_common.ros.topics import PLANT_NODE
from drillstring_common.timebase import s_to_ns
from drillstring_sim.joint_states import joint_state
from drillstring_sim.nodes._diagnostics import diagnostic_array
from drillstring_sim.nodes._live_result import LiveResult
from drillstring_sim.nodes._plant_node_core import (
    LockstepGate,
    PlantNodeCore,
    run_lockstep,
    run_paced,
)
from drillstring_sim.plant_models import (
    PlantSettings,
    plant_config_for,
    plant_parameter_specs,
)

PROG = "drillstring-plant"
#: Wait after every expected subscriber matched before the first sample: a sample written the
#: instant a match is reported can still be lost (the reader may not know the writer yet).
SETTLE_S = 0.3


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--time-mode", choices=TIME_MODES, default="wall", help="default: wall")
    p.add_argument("--rate", type=float, default=1.0, help="sim mode: node s per wall s")
    p.add_argument("--duration", type=float, metavar="S",
                   help="stop after the sample at this node time (default: run until stopped)")
    p.add_argument("--lockstep-peers", type=int, default=0, metavar="N",
                   help="lockstep: acks on lockstep/ack to wait for per sample")
    p.add_argument("--lockstep-timeout", type=float, default=5.0, metavar="S",
                   help="lockstep: wall seconds to wait per sample before treating the "
                   "command as missing (default 5)")
    p.add_argument("--wait-subscribers", type=int, metavar="M",
                   help="joint_states subscribers to wait for before the first sample "
                   "(default: 1 + lockstep peers in lockstep, else 0)")
    p.add_argument("--wait-timeout", type=float, default=30.0, metavar="S",
                   help="longest wait for those subscribers (default 30 s)")
    p.add_argument("--diagnostics-period", type=float, default=1.0, metavar="S",
                   help="node seconds between /diagnostics messages (default 1)")
    add_backend_argument(p)
    p.add_argument("--stats", metavar="FILE.json",
                   help="write counters, step lateness and command latencies here at exit")
    p.add_argument("--save-result", metavar="FILE.npz",
                   help="at exit, write every sample published and every command taken "
                   "(t_ns, position, velocity, effort, commands, wob, stepping_s) as arrays; "
                   "the lockstep rig's result")
    add_realtime_arguments(p, busy_wait_help=(
        "wall/sim: between steps, poll for messages until the next deadline instead of "
        "sleeping, so no OS timer wake-up sits on the deadline path (costs a whole CPU)"))
    return p


class PlantNode:
    """Wires a :class:`PlantNodeCore` to a transport node (publishers, subscriptions, pacing)."""

    def __init__(self, core: PlantNodeCore, node: Any, args: argparse.Namespace,
                 stopper: Stopper, log: logging.Logger) -> None:
        from drillstring_common.ros import msgs

        self.msgs = msgs
        self.core, self.node, self.args, self.stopper, self.log = core, node, args, stopper, log
        self.transport = node.transport
        self.lockstep = args.time_mode == "lockstep"
        self.peers = args.lockstep_peers
        self.poll_s = poll_seconds(args)
        self.names = core.plant.joint_names
        pub = node.create_publisher
        self.pub_js = pub(topics.JOINT_STATES.name, topics.JOINT_STATES.type_name,
                          topics.JOINT_STATES.qos)
        self.pub_tv = pub(topics.TABLE_VELOCITY.name, topics.TABLE_VELOCITY.type_name,
                          topics.TABLE_VELOCITY.qos)
        self.pub_bv = pub(topics.BIT_VELOCITY.name, topics.BIT_VELOCITY.type_name,
                          topics.BIT_VELOCITY.qos)
        self.pub_diag = pub(topics.DIAGNOSTICS.name, topics.DIAGNOSTICS.type_name,
                            topics.DIAGNOSTICS.qos)
        self.pub_clock = None
        if args.time_mode in ("sim", "lockstep"):
            self.pub_clock = pub(topics.CLOCK_TOPIC.name, topics.CLOCK_TOPIC.type_name,
                                 topics.CLOCK_TOPIC.qos)
        sub = node.create_subscription
        # WOB first: a dispatch takes subscriptions in creation order. Any ROS publisher may
        # set it: latched (the rig's, drillstring-wob) or volatile (`ros2 topic pub`).
        self.sub_wob = node.create_setpoint_subscription(topics.WOB.name, topics.WOB.type_name,
                                                         self._on_wob)
        self.sub_tq = sub(topics.TABLE_TORQUE.name, topics.TABLE_TORQUE.type_name,
                          topics.TABLE_TORQUE.qos, self._on_torque)
        self.sub_ack = self.pub_hold = None
        if self.lockstep and self.peers > 0:
            self.sub_ack = sub(topics.LOCKSTEP_ACK.name, topics.LOCKSTEP_ACK.type_name,
                               topics.LOCKSTEP_ACK.qos, self._on_ack)
            self.pub_hold = pub(topics.LOCKSTEP_HOLD.name, topics.LOCKSTEP_HOLD.type_name,
                                topics.LOCKSTEP_HOLD.qos)
        self.holds = 0  # lockstep: samples at which the plant held for a peer's ack
        #: what was published and taken (``--save-result``)
        self.record = LiveResult(core.plant.wob) if args.save_result else None
        self.gate = LockstepGate(self.peers)
        self.awaiting: float | None = None  # perf_counter when the unanswered sample went out
        #: joint_states k written -> the command computed from it received, µs
        self.latency = LatencyHistogram()
        #: wall/sim: how late each step's computation started after its deadline, µs
        self.lateness = LatencyHistogram()
        self.diag_ns = s_to_ns(args.diagnostics_period)
        self._next_diag = 0

    # --- callbacks --------------------------------------------------------------------------

    def _on_torque(self, msg: Any) -> None:
        if self.awaiting is not None:
            self.latency.record((time.perf_counter() - self.awaiting) * 1e6)
            self.awaiting = None
        self.gate.on_command()
        if self.core.on_torque(msg.data) and self.record is not None:
            self.record.on_command(msg.data)

    def _on_wob(self, msg: Any) -> None:
        self.core.on_wob(msg.data)

    def _on_ack(self, msg: Any) -> None:
        self.gate.on_ack(self.msgs.to_nanoseconds(msg.stamp), msg.frame_id)

    # --- output -----------------------------------------------------------------------------

    def flush_logs(self) -> None:
        for level, text in self.core.drain_logs():
            self.log.log(level, text)

    def publish_sample(self) -> None:
        m, core = self.msgs, self.core
        t_ns = core.t_ns
        s = core.sample()
        if self.pub_clock is not None:  # first, so a recorder's clock reads t_k for sample k
            self.pub_clock.publish(m.Clock(clock=m.stamp_from_ns(t_ns)))
        self.awaiting = time.perf_counter()
        self.pub_js.publish(joint_state(t_ns, self.names, s.position, s.velocity, s.effort))
        if self.record is not None:
            self.record.on_sample(t_ns, self.names, s.position, s.velocity, s.effort,
                                  wall_s=time.monotonic(), wob=s.wob)
        self.pub_tv.publish(m.Float64(data=float(s.velocity[0])))
        self.pub_bv.publish(m.Float64(data=float(s.velocity[-1])))
        if t_ns >= self._next_diag:
            self.publish_diagnostics()
            self._next_diag = t_ns + self.diag_ns

    def publish_diagnostics(self) -> None:
        self.pub_diag.publish(diagnostic_array(self.core.diagnostics(self._extra()),
                                               self.core.t_ns))
        self.flush_logs()

    def _extra(self) -> dict[str, str]:
        dropped = self.sub_tq.invalid_count + self.sub_wob.invalid_count
        extra = {"dropped_samples": str(dropped), "time_mode": self.args.time_mode}
        if self.lateness.count:  # wall/sim: how late the latest-starting step started
            extra["step_lateness_max_us"] = f"{self.lateness.max_us:.0f}"
        return extra

    # --- running ----------------------------------------------------------------------------

    def wait_for_subscribers(self) -> None:
        want = self.args.wait_subscribers
        if want is None:
            want = 1 + self.peers if self.lockstep else 0
        if want <= 0:
            return
        # in slices: a stop (the launcher interrupted while its nodes start) ends the wait
        deadline = time.monotonic() + self.args.wait_timeout
        while not self.pub_js.wait_for_subscribers(want, min(0.1, deadline - time.monotonic())):
            if self.stopper.stopped:
                return
            if time.monotonic() >= deadline:
                self.log.warning("only %d of %d joint_states subscribers after %g s; starting "
                                 "anyway", self.pub_js.matched_count(), want,
                                 self.args.wait_timeout)
                break
        time.sleep(SETTLE_S)

    def _end_k(self) -> int | None:
        if self.args.duration is None:
            return None
        return s_to_ns(self.args.duration) // self.core.period_ns

    # NodePort (the time protocols in the core drive the node through these)

    @property
    def stopped(self) -> bool:
        return self.stopper.stopped

    def spin(self, timeout_s: float) -> None:
        poll_then_spin(self.transport.spin_once, timeout_s, self.poll_s)

    def announce_hold(self, t_ns: int) -> None:
        self.holds += 1
        if self.pub_hold is not None:
            self.pub_hold.publish(self.msgs.Header(stamp=self.msgs.stamp_from_ns(t_ns),
                                                   frame_id=self.node.name))

    def wait_until(self, deadline: float) -> None:
        if not self.args.busy_wait:
            self.transport.spin_until(deadline)
            return
        # --busy-wait: take messages as they come until the deadline, never sleeping
        spin, now, stopper = self.transport.spin_once, time.monotonic, self.stopper
        while now() < deadline and not stopper.stopped:
            spin(0.0)

    def run(self) -> None:
        self.wait_for_subscribers()
        core, end_k = self.core, self._end_k()
        if self.lockstep:
            run_lockstep(core, self.gate, self, end_k=end_k, timeout_s=self.args.lockstep_timeout)
        else:
            rate = self.args.rate if self.args.time_mode == "sim" else 1.0
            run_paced(core, self, rate=rate, end_k=end_k, lateness=self.lateness)
            if not self.stopper.stopped:  # let the last command arrive (latency statistics)
                self.transport.spin_until(time.monotonic()
                                          + min(0.05, core.cfg.publish_period / rate))
        self.publish_diagnostics()
        for pub in (self.pub_clock, self.pub_js, self.pub_tv, self.pub_bv, self.pub_diag):
            if pub is not None:
                pub.wait_for_acks(2.0)

    def stats(self) -> dict[str, Any]:
        return {
            "time_mode": self.args.time_mode,
            "busy_wait": bool(self.args.busy_wait),
            "t_end": self.core.t_ns / 1e9,
            **self.core.counts,
            "lockstep_holds": self.holds,
            **self.latency.summary("latency"),
            **self.lateness.summary("step_lateness"),
            "dropped_samples": self.sub_tq.invalid_count + self.sub_wob.invalid_count,
        }


def _own(values: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in values.items() if k != "use_sim_time"}


def _check_args(args: argparse.Namespace, cfg: PlantSettings) -> PlantSettings:
    """The run options against the plant's configuration (start-up errors)."""
    period_ns, step_ns = s_to_ns(cfg.publish_period), s_to_ns(cfg.physics_step)
    if period_ns % step_ns:
        raise StartupError(
            f"publish_period = {cfg.publish_period!r} s must be a whole number of "
            f"physics_step = {cfg.physics_step!r} s"
        )
    if args.duration is not None:
        if not (math.isfinite(args.duration) and args.duration >= 0):
            raise StartupError(f"--duration {args.duration!r}: must be a finite number >= 0")
        if s_to_ns(args.duration) % period_ns:
            raise StartupError(
                f"--duration {args.duration!r}: must be a whole number of publish periods "
                f"({cfg.publish_period!r} s)"
            )
    check_rate(args.rate)
    if args.busy_wait and args.time_mode == "lockstep":
        raise StartupError("--busy-wait paces wall and sim time; lockstep has no deadlines "
                           "to wait for")
    if args.lockstep_peers < 0:
        raise StartupError(f"--lockstep-peers {args.lockstep_peers}: must be >= 0")
    if not args.lockstep_timeout > 0:
        raise StartupError(f"--lockstep-timeout {args.lockstep_timeout!r}: must be > 0")
    if not args.diagnostics_period > 0:
        raise StartupError(f"--diagnostics-period {args.diagnostics_period!r}: must be > 0")
    for out in (args.save_result, args.stats):
        if out and not Path(out).resolve().parent.is_dir():
            raise StartupError(f"cannot write {out!r}: directory "
                               f"{str(Path(out).resolve().parent)!r} does not exist")
    return cfg


def _body(argv: Sequence[str], stopper: Stopper) -> int:
    ra = startup(lambda: parse_ros_args(argv))
    args = build_parser().parse_args(ra.rest)
    with ros_node(args, ra, stopper, PLANT_NODE, topics.DEFAULT_NAMESPACE) as node:
        log = node.get_logger()
        where = f"node {node.fully_qualified_name}"
        cores: list[PlantNodeCore] = []

        def retune(cfg: PlantSettings, changed: dict[str, Any]) -> None:
            cores[0].retune(cfg)
            log.info("parameters set: %s", ", ".join(f"{k} = {v!r}" for k, v in changed.items()))

        # the string model, and so the parameter names, come from the overrides themselves
        given = {name: o.value for name, (_key, o)
                 in ra.overrides.matching(node.fully_qualified_name).items()}
        specs = startup(lambda: plant_parameter_specs(_own(given), where=where))
        live = LiveConfig(lambda v: plant_config_for(_own(v), where=where), retune)
        values = startup(lambda: node.declare_parameters(
            specs, on_set=live.on_set, on_change=live.on_change))
        cfg = startup(lambda: _check_args(args, live.start(values)))
        cores.append(PlantNodeCore(cfg, node_name=node.name))
        plant = PlantNode(cores[0], node, args, stopper, log)
        log.info("%s: %s mode%s, %s string (%s), physics step %g s, publish period %g s, "
                 "backend %s", node.fully_qualified_name, args.time_mode,
                 ", busy-waiting" if args.busy_wait else "", values.get("string_model"),
                 ", ".join(plant.names), cfg.physics_step, cfg.publish_period,
                 node.transport.backend)
        plant.run()
        if plant.record is not None:
            plant.record.save_npz(args.save_result)
        if args.stats:
            with open(args.stats, "w", encoding="utf-8") as f:
                json.dump(plant.stats(), f, indent=2)
        log.info("stopped at t = %.3f s: %s", plant.core.t_ns / 1e9,
                 ", ".join(f"{k} {v}" for k, v in plant.core.counts.items()))
    return 0


main = node_main(PROG, _body)


if __name__ == "__main__":
    sys.exit(main())
