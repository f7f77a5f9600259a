"""``use_sim_time`` follows ``/clock`` on both backends, as an rclpy node's clock does.

The controller's law never reads a clock (its time is the measurement's stamp), so what the
node clock drives is what ROS tools see: the stamps of ``/parameter_events`` (rclpy stamps
them with the node clock; ``/rosout`` stamps are rcutils' system time in every ROS node).
"""

from __future__ import annotations

import time

import jazzy_env
import pytest

from drillstring_common.ros import msgs, qos

pytestmark = [*jazzy_env.needs_jazzy, pytest.mark.timeout(120)]
PAPER = str(jazzy_env.ROOT / "config" / "paper.yaml")
NODE = "/drillstring/drillstring_controller"


@pytest.mark.parametrize("backend", ["dds", "rclpy"])
@pytest.mark.parametrize("sim_time", [True, False], ids=["use_sim_time", "wall"])
def test_node_clock_follows_clock_with_use_sim_time(domain, procs, watch, backend, sim_time):
    start = procs.rig_rclpy if backend == "rclpy" else procs.rig
    ctl = start(domain, "controller", "drillstring_control.nodes.controller", "--backend",
                backend, "--ros-args", "--params-file", PAPER,
                "-p", f"use_sim_time:={str(sim_time).lower()}")
    events = watch.subscribe("/parameter_events", "rcl_interfaces/msg/ParameterEvent",
                             qos.PARAMETER_EVENTS)
    procs.ros2(domain, "clock", "topic", "pub", "-r", "20", "/clock",
               "rosgraph_msgs/msg/Clock", "{clock: {sec: 1234, nanosec: 500000000}}")
    watch.until(lambda: any(e.node == NODE for e in events), 30, f"{NODE} on /parameter_events")
    time.sleep(2.0)  # /clock reaches the node
    jazzy_env.ros2("param", "set", NODE, "vd", "5.0", domain=domain)

    def changed():
        return [e for e in events if e.node == NODE
                and any(p.name == "vd" for p in e.changed_parameters)]

    try:
        ev = watch.until(changed, 15, "the change of vd on /parameter_events")[0]
    except AssertionError as e:
        raise AssertionError(f"{e}: {ctl.output()}") from None
    stamp_s = msgs.to_nanoseconds(ev.stamp) / 1e9
    if sim_time:
        assert stamp_s == pytest.approx(1234.5, abs=1e-6)
    else:
        assert abs(stamp_s - time.time()) < 60
