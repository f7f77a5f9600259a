"""The same workflows from a Fast DDS shell (Jazzy's default RMW), and ros2-made traffic in
the rig's recordings.

Services do not cross RMWs in Jazzy: a Fast DDS ``ros2 param`` client cannot reach a node on
rmw_cyclonedds_cpp either (Fast DDS carries the request identity in inline QoS, Cyclone in
the payload). The test shows it for a native Cyclone node next to the rig's nodes, so the
rig behaves exactly as a native Cyclone node does; topics work across both.
"""

from __future__ import annotations

import re
import signal
from concurrent.futures import ThreadPoolExecutor

import jazzy_env

from drillstring_common.ros import msgs, qos, topics
from drillstring_sim.bag.reader import read_bag

pytestmark = jazzy_env.needs_jazzy
FAST = "rmw_fastrtps_cpp"
PLANT = "/drillstring/drillstring_plant"

NATIVE_CYCLONE = r'''
import time, rclpy
from rclpy.node import Node
rclpy.init()
n = Node("native_cyclone", namespace="/probe")
n.declare_parameter("gain", 1.5)
end = time.time() + 60
while time.time() < end:
    rclpy.spin_once(n, timeout_sec=0.1)
'''


def fast(domain, *args, timeout=30.0, check=True):
    return jazzy_env.ros2(*args, domain=domain, timeout=timeout, rmw=FAST, check=check)


def test_fast_dds_shell_sees_and_drives_the_rig(domain, start_rig, watch, procs):
    start_rig()
    procs.rclpy(domain, "native", NATIVE_CYCLONE)  # on rmw_cyclonedds_cpp
    diag = watch.subscribe("/diagnostics", topics.DIAGNOSTICS.type_name, qos.DEFAULT)
    watch.until(lambda: diag, 30, "plant diagnostics")
    out = ""
    for _ in range(5):  # discovery across the two RMWs takes a moment
        out = fast(domain, "node", "list", "--no-daemon", "--spin-time", "3").stdout
        if PLANT in out.split() and "/probe/native_cyclone" in out.split():
            break
    assert PLANT in out.split() and "/drillstring/drillstring_controller" in out.split(), out
    echo = fast(domain, "topic", "echo", "/drillstring/bit_velocity", "std_msgs/msg/Float64",
                "--once", timeout=40).stdout
    assert re.search(r"data: -?[0-9.e+-]+", echo), echo
    hz, _err = jazzy_env.ros2_for(8, "topic", "hz", "/drillstring/bit_velocity",
                                  domain=domain, rmw=FAST)
    rates = [float(r) for r in re.findall(r"average rate: ([0-9.]+)", hz)]
    assert rates and 95 < rates[-1] < 105, hz
    fast(domain, "topic", "pub", "--once", "--max-wait-time-secs", "20", "/drillstring/wob",
         "std_msgs/msg/Float64", "{data: 21000.0}", timeout=40)
    watch.until(lambda: float(watch.diagnostics()[-1]["wob"]) == 21000.0, 10,
                "WOB from a Fast DDS ros2 topic pub")
    # parameters: no RMW reaches the other's services, the native Cyclone node included
    def reached(node):
        try:
            p = fast(domain, "param", "get", node, "use_sim_time", "--no-daemon",
                     timeout=8, check=False)
            return "Boolean value is" in p.stdout
        except AssertionError:  # waits for the service until our timeout
            return False

    with ThreadPoolExecutor(2) as pool:  # both probes wait out the timeout: side by side
        probes = dict(zip((PLANT, "/probe/native_cyclone"),
                          pool.map(reached, (PLANT, "/probe/native_cyclone"))))
    assert not any(probes.values()), probes
    # and from a Cyclone shell the same parameters are there
    cyclone = jazzy_env.ros2("param", "get", PLANT, "use_sim_time", "--no-daemon",
                             domain=domain).stdout
    assert "Boolean value is: False" in cyclone


def test_recorder_takes_an_operator_ros2_topic_pub(domain, procs, tmp_path):
    """The rig's recorder adapts to the VOLATILE publisher `ros2 topic pub` makes."""
    out = tmp_path / "op.mcap"
    rec = procs.rig(domain, "recorder", "drillstring_sim.nodes.recorder", "-o", str(out),
                    "--backend", "dds", "wob")
    import time

    end = time.monotonic() + 30
    while "ready" not in rec.output() and time.monotonic() < end:
        time.sleep(0.1)
    assert "ready" in rec.output(), rec.output()
    jazzy_env.ros2("topic", "pub", "--times", "3", "--rate", "5", "-w", "1",
                   "--max-wait-time-secs", "20", "/drillstring/wob", "std_msgs/msg/Float64",
                   "{data: 17000.0}", domain=domain, timeout=40)
    time.sleep(0.5)
    assert rec.stop(signal.SIGINT) == 0, rec.output()
    got = [msgs.decode("std_msgs/msg/Float64", m.data).data
           for m in read_bag(out, topics="/drillstring/wob")]
    assert got == [17000.0] * 3, rec.output()
