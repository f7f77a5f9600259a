"""drillstring-observer on the rclpy backend, met by a native Jazzy rclpy node.

The native node (Jazzy's own Python and rclpy, rmw_cyclonedds_cpp) latches a WOB, then
publishes 6 s of the offline plant's joint_states one sample at a time and waits for the
``bit_velocity_estimate`` of each: what it receives are the offline observer's estimates,
float for float (the node's time is the sample's stamp, its model the same core).
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import jazzy_env
import pytest

from drillstring_common.timebase import ns_to_s, ns_to_stamp, s_to_ns
from drillstring_sim.nodes._observer_core import ObserverCore
from drillstring_sim.wells.anchor import main_speed_loop
from drillstring_sim.wells.config import load_well
from drillstring_sim.wells.observer import BitSpeedObserver
from drillstring_sim.wells.plant import DistributedPlantCore
from drillstring_sim.wells.runs import controller_drive

pytestmark = [*jazzy_env.needs_jazzy, pytest.mark.timeout(120)]
WELL = jazzy_env.ROOT / "config" / "wells" / "aarsnes_shor_well_b.yaml"
WOB, CELL_TIME, N = 60e3, 1e-2, 600  # 6 s: the bit breaks free at about 4.5 s

NATIVE = r'''
import json, sys, time
import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

samples = json.load(open(sys.argv[1]))
rclpy.init()
n = Node("native_feeder")
got = []
n.create_subscription(Float64, "/drillstring/bit_velocity_estimate",
                      lambda m: got.append(m.data), 10)
js = n.create_publisher(JointState, "/drillstring/joint_states", 10)
latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
wob = n.create_publisher(Float64, "/drillstring/wob", latched)
end = time.time() + 60
while time.time() < end and not (js.get_subscription_count() and wob.get_subscription_count()
                                 and n.count_publishers("/drillstring/bit_velocity_estimate")):
    rclpy.spin_once(n, timeout_sec=0.05)
wob.publish(Float64(data=float(sys.argv[2])))
time.sleep(1.0)  # the latched WOB in the observer before any sample
for k, s in enumerate(samples):
    m = JointState(name=s["names"], position=[0.0] * len(s["names"]), velocity=s["velocity"],
                   effort=s["effort"])
    m.header.stamp.sec, m.header.stamp.nanosec = s["stamp"]
    js.publish(m)
    until = time.time() + 10
    while len(got) <= k and time.time() < until:
        rclpy.spin_once(n, timeout_sec=0.01)
print(json.dumps(got), flush=True)
'''


def plant_samples(n: int) -> list:
    """Well B on a coarse grid from rest under MAIN.m's speed loop at 100 rpm, 10 ms apart."""
    core = DistributedPlantCore(replace(load_well(WELL), cell_time=CELL_TIME, wob=WOB))
    drive = controller_drive(main_speed_loop(10.471975511965976), 0.01)
    out = []
    for k in range(n):
        s = core.sample()
        out.append(s)
        core.set_torque(drive(s.t, s))
        core.advance((k + 1) * 0.01)
    return out


def test_observer_on_rclpy_publishes_the_offline_estimates(domain, procs, tmp_path: Path):
    samples = plant_samples(N)
    feed = [{"names": list(s.joint_names), "velocity": list(s.velocity),
             "effort": list(s.effort), "stamp": list(ns_to_stamp(s_to_ns(s.t)))}
            for s in samples]
    data = tmp_path / "samples.json"
    data.write_text(json.dumps(feed))
    offline = ObserverCore(BitSpeedObserver(load_well(WELL).string, cell_time=CELL_TIME,
                                            wob=0.0))
    offline.on_wob(WOB)
    want = [offline.on_joint_state(ns_to_s(s_to_ns(s.t)), s.joint_names, s.velocity,
                                   s.effort).bit_speed for s in samples]
    obs = procs.rig_rclpy(domain, "observer", "drillstring_sim.nodes.observer", str(WELL),
                          "--cell-time", str(CELL_TIME), "--backend", "rclpy")
    native = procs.rclpy(domain, "native", NATIVE, str(data), repr(WOB))
    native.proc.wait(timeout=100)
    lines = native.out.read_text().strip().splitlines()
    assert lines, native.output() + obs.output()
    got = json.loads(lines[-1])
    assert got == want, (len(got), obs.output())
    assert max(abs(v) for v in want) > 10.0  # the bit slips: the floats say something
    assert obs.stop() == 0
    out = obs.output()
    assert "backend rclpy" in out and f"estimates {N}" in out and "wob_messages 1" in out, out
