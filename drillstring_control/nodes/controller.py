"""Controller node ``drillstring_controller``: one table-torque command per measurement.

Subscribes ``joint_states`` (sensor_msgs/JointState), ``controller/enable`` (std_msgs/Bool,
latched) and, with ``sensor.bit_speed_source`` = estimate, ``bit_velocity_estimate``
(std_msgs/Float64, rad/s, drillstring-observer's: the law then reads no bit joint; each
measurement waits up to ``--estimate-wait`` s for the estimate computed from it, else takes
the last one: :class:`~drillstring_control.nodes._controller_core.EstimatePairing`);
publishes ``table_torque`` (std_msgs/Float64, N·m) once per joint_states message,
and ``controller/state`` (std_msgs/Float64MultiArray; its layout's dimension label lists the
entries: stamp s, reference rad/s, feedback rad/s, error rad/s, command N·m, enabled 0/1).

The law's time is the joint_states header stamp (the plant's node time), in every time mode.
``controller/enable`` true switches the law on from the next command, false returns to the
open-loop torque u0. Pending enable messages are always applied before a measurement that
arrived with them is used.

Parameters (node key ``drillstring_controller``): controller (pd | constant | pid | softspeed |
ztorque; ``--controller NAME`` overrides it), vd (rad/s), u0 (N·m), t_on (s, .inf = never),
torque_limit (N·m, 0 = none), actuator.slew_rate / lag / delay, sensor.surface_stiffness /
surface_damping (the torque sub's section, for ztorque, when joint_states has no
``torque_sub`` joint), sensor.bit_speed_source (measured | estimate), the law's own (pd.k1..k3,
pid.k1..k3, pid.ki, softspeed.kp, softspeed.ki, ztorque.kp, ztorque.ki, ztorque.impedance,
ztorque.tau_f), and
use_sim_time (the node clock follows /clock: it stamps /parameter_events; the law never reads
a clock). Set them with
``--ros-args --params-file FILE -p name:=value``.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from collections.abc import Sequence
from typing import Any

from drillstring_common.cli import Stopper, node_main, startup
from drillstring_common.ros import topics
from drillstring_common.ros.node_main import add_backend_argument, ros_node
from drillstring_common.ros.parameters import LiveConfig, ParameterSpec
from drillstring_common.ros.realtime import add_realtime_arguments, poll_seconds, poll_then_spin
from drillstring_common.ros.ros_args import parse_ros_args
from drillstring_common.ros.topics import CONTROLLER_NODE
from drillstring_control import registry
from drillstring_control.nodes._controller_core import (
    STATE_FIELDS,
    ControllerCore,
    ControlOutput,
    EstimatePairing,
    measurement_from_joint_state,
)

PROG = "drillstring-controller"
#: Longest wait for the plant's table_torque subscription before the first command (s).
FIRST_MATCH_TIMEOUT_S = 5.0
#: Estimate source: default longest wall time a measurement waits for the estimate computed
#: from it before the last estimate is used (s). The observer answers in well under 1 ms.
ESTIMATE_WAIT_S = 0.2


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_backend_argument(p)
    p.add_argument("--controller", metavar="NAME", choices=tuple(registry.LAWS),
                   help="control law (overrides the controller parameter): "
                   + ", ".join(registry.LAWS))
    p.add_argument("--estimate-wait", type=float, default=ESTIMATE_WAIT_S, metavar="S",
                   help="sensor.bit_speed_source = estimate: longest wall time a measurement "
                   f"waits for its bit_velocity_estimate (default {ESTIMATE_WAIT_S:g} s)")
    add_realtime_arguments(p, busy_wait_help=(
        "poll for measurements instead of sleeping on them, so no wake-up of this process "
        "sits between a measurement and its command (costs a whole CPU)"))
    return p


class ControllerNode:
    """Wires a :class:`ControllerCore` to a transport node."""

    def __init__(self, core: ControllerCore, node: Any, log: logging.Logger,
                 pairing: EstimatePairing | None = None) -> None:
        from drillstring_common.ros import msgs

        self.msgs, self.core, self.node, self.log = msgs, core, node, log
        self.transport = node.transport
        self.pending_enable: list[bool] = []
        self.pending_js: list[Any] = []
        # estimate source: measurements wait here for their estimates
        self.pairing = pairing if core.uses_estimate else None
        if core.uses_estimate and pairing is None:
            self.pairing = EstimatePairing(ESTIMATE_WAIT_S)
        self.first = True
        sub = node.create_subscription
        # latched by the rig, or volatile from `ros2 topic pub`: both switch the law
        self.sub_enable = node.create_setpoint_subscription(
            topics.CONTROLLER_ENABLE.name, topics.CONTROLLER_ENABLE.type_name, self._on_enable)
        self.sub_js = sub(topics.JOINT_STATES.name, topics.JOINT_STATES.type_name,
                          topics.JOINT_STATES.qos, self._on_joint_states)
        self.sub_est = None
        if self.pairing is not None:
            spec = topics.BIT_VELOCITY_ESTIMATE
            self.sub_est = sub(spec.name, spec.type_name, spec.qos,
                               lambda m: self.pairing.on_estimate(m.data))
        self.pub_cmd = node.create_publisher(topics.TABLE_TORQUE.name,
                                             topics.TABLE_TORQUE.type_name,
                                             topics.TABLE_TORQUE.qos)
        self.pub_state = None
        if topics.CONTROLLER_STATE.type_name in msgs.MESSAGE_TYPES:
            self.pub_state = node.create_publisher(topics.CONTROLLER_STATE.name,
                                                   topics.CONTROLLER_STATE.type_name,
                                                   topics.CONTROLLER_STATE.qos)
            self._layout = msgs.MultiArrayLayout(
                dim=[msgs.MultiArrayDimension(label=",".join(STATE_FIELDS),
                                              size=len(STATE_FIELDS), stride=len(STATE_FIELDS))],
                data_offset=0,
            )

    def _on_joint_states(self, msg: Any) -> None:
        if self.pairing is None:
            self.pending_js.append(msg)
        else:
            self.pairing.on_measurement(time.monotonic(), msg)

    @property
    def waiting(self) -> bool:
        """Measurements are queued (for the next dispatch, or for their estimates)."""
        return bool(self.pending_js or (self.pairing and self.pairing.measurements))

    def _on_enable(self, msg: Any) -> None:
        self.pending_enable.append(bool(msg.data))

    def _process(self) -> None:
        # enable messages first: the transport does not promise an order between topics
        for flag in self.pending_enable:
            self.core.on_enable(flag)
        self.pending_enable.clear()
        if self.pairing is None:
            batch = [(js, ()) for js in self.pending_js]
            self.pending_js.clear()
        else:
            batch = self.pairing.ready(time.monotonic())
        for js, estimates in batch:
            for v in estimates:  # the newest valid one counts
                self.core.on_estimate(v)
            t = self.msgs.to_seconds(js.header.stamp)
            try:
                m = measurement_from_joint_state(js.position, js.velocity, self.core.coupling,
                                                 names=js.name, effort=js.effort)
                if self.core.uses_estimate:
                    m = self.core.with_estimate(t, m)
            except ValueError as e:
                out = self.core.reject(t, str(e))
            else:
                out = self.core.step(t, m)
            self._publish(out)
        for level, text in self.core.drain_logs():
            self.log.log(level, text)

    def _publish(self, out: ControlOutput) -> None:
        if self.first:
            self.first = False
            if not self.pub_cmd.wait_for_subscribers(1, FIRST_MATCH_TIMEOUT_S):
                self.log.warning("no table_torque subscriber yet; publishing anyway")
        self.pub_cmd.publish(self.msgs.Float64(data=float(out.command)))
        if self.pub_state is not None:
            self.pub_state.publish(self.msgs.Float64MultiArray(layout=self._layout,
                                                               data=out.as_array()))

    def spin(self, stopper: Stopper, busy_wait: bool = False, poll_s: float = 0.0) -> None:
        spin = self.transport.spin_once
        timeout = 0.0 if busy_wait else 0.5
        while not stopper.stopped:
            # a measurement waiting for its estimate: wake up to check the wait's end
            poll_then_spin(spin, min(timeout, 0.01) if self.waiting else timeout, poll_s)
            if self.waiting:
                spin(0.0)  # anything that arrived with the measurement, enable included
                self._process()
            elif self.pending_enable:
                self._process()


def _bit_speed_source(values: dict[str, Any], where: str) -> str:
    return registry.bit_speed_source({k: v for k, v in values.items() if k != "use_sim_time"},
                                     where=where)


def _law(values: dict[str, Any], where: str) -> tuple[Any, tuple[float, float]]:
    """The law and the torque-sub model the parameter values describe."""
    own = {k: v for k, v in values.items() if k != "use_sim_time"}
    return (registry.build(own, where=where), registry.surface_coupling(own, where=where))


def controller_parameter_specs() -> list[ParameterSpec]:
    """The node's declared ROS parameters: every parameter of every registered law, the
    drive's and the torque sub's (``drillstring_control.registry.PARAMETERS``)."""
    return [ParameterSpec(q.name, q.default, q.description, read_only=q.read_only)
            for q in registry.PARAMETERS]


def _body(argv: Sequence[str], stopper: Stopper) -> int:
    ra = startup(lambda: parse_ros_args(argv))
    args = build_parser().parse_args(ra.rest)
    pairing = startup(lambda: EstimatePairing(args.estimate_wait))
    if args.controller:  # shorthand for the (read-only) parameter, as the last -p
        ra = startup(lambda: parse_ros_args(
            [*argv, "--ros-args", "-p", f"controller:={args.controller}"]))
    with ros_node(args, ra, stopper, CONTROLLER_NODE, topics.DEFAULT_NAMESPACE) as node:
        log = node.get_logger()
        where = f"node {node.fully_qualified_name}"
        cores: list[ControllerCore] = []

        def retune(law: tuple[Any, tuple[float, float]], changed: dict[str, Any]) -> None:
            cores[0].retune(*law)
            log.info("parameters set: %s", ", ".join(f"{k} = {v!r}" for k, v in changed.items()))

        live = LiveConfig(lambda v: _law(v, where), retune)
        values = startup(lambda: node.declare_parameters(
            controller_parameter_specs(), on_set=live.on_set, on_change=live.on_change))
        ctrl, coupling = startup(lambda: live.start(values))
        source = startup(lambda: _bit_speed_source(values, where))
        cores.append(ControllerCore(ctrl, coupling, bit_speed_source=source))
        cn = ControllerNode(cores[0], node, log, pairing)
        log.info("%s: %r, bit speed %s, backend %s", node.fully_qualified_name, ctrl, source,
                 node.transport.backend)
        cn.spin(stopper, busy_wait=args.busy_wait, poll_s=poll_seconds(args))
        log.info("stopped: %s", ", ".join(f"{k} {v}" for k, v in cn.core.counts.items()))
        if cn.pairing is not None and cn.pairing.stale:
            log.warning("%d measurement(s) used a stale estimate (none within %g s)",
                        cn.pairing.stale, args.estimate_wait)
    return 0


main = node_main(PROG, _body)


if __name__ == "__main__":
    sys.exit(main())
