"""The recorder adapts its readers to the publishers it discovers (rosbag2's rule, and more).

A latched publisher on ``wob`` exists before the recorder; a VOLATILE one (as ``ros2 topic
pub`` makes by default) joins later. The rig's own QoS table would give the recorder one
TRANSIENT_LOCAL reader, which never matches the second: both must be recorded, the latched
value sent before the recorder existed included, and no sample twice.
"""

from __future__ import annotations

import signal
import sys
import time

from rec_helpers import Proc, recorder_args

from drillstring_sim.bag.qos_yaml import parse_offered_qos
from drillstring_sim.bag.reader import read_bag

PUBLISHER = r'''
import sys, time
from drillstring_common.ros import msgs, qos
from drillstring_common.ros.transport import create_transport
latched = sys.argv[1] == "latched"
with create_transport("dds") as t:
    n = t.create_node("wob_source_" + sys.argv[1], "/drillstring")
    profile = qos.LATCHED if latched else qos.DEFAULT
    pub = n.create_publisher("wob", "std_msgs/msg/Float64", profile)
    base = float(sys.argv[2])
    count = int(sys.argv[3])
    if not latched:  # a volatile sample is for the subscribers matched now: wait for one
        pub.wait_for_subscribers(1, 20.0)
        time.sleep(0.5)
    for k in range(count):
        pub.publish(msgs.Float64(data=base + k))
        time.sleep(0.02)
    pub.wait_for_acks(5.0)
    print("sent", flush=True)
    time.sleep(float(sys.argv[4]))
'''


def test_latched_then_volatile_publishers_are_both_recorded_once(tmp_path):
    script = tmp_path / "wob_pub.py"
    script.write_text(PUBLISHER)
    out = tmp_path / "adapt.mcap"
    procs = []
    try:
        latched = Proc([sys.executable, str(script), "latched", "20000", "1",
                        "30"])
        procs.append(latched)
        latched.expect("sent", timeout=30)  # its one value is out before the recorder exists
        rec = Proc(recorder_args(out, "wob"))
        procs.append(rec)
        rec.expect("ready", timeout=30)
        time.sleep(1.0)
        volatile = Proc([sys.executable, str(script), "volatile", "100", "20",
                         "1"])
        procs.append(volatile)
        volatile.expect("sent", timeout=40)
        time.sleep(1.0)
        rec.proc.send_signal(signal.SIGINT)
        assert rec.wait(timeout=30) == 0, rec.stderr
    finally:
        for p in procs:
            p.kill()
    values = [m.data for m in read_bag(out, topics="/drillstring/wob")]
    from drillstring_common.ros import msgs

    got = [msgs.decode("std_msgs/msg/Float64", v).data for v in values]
    assert got == [20000.0] + [100.0 + k for k in range(20)], got
    from mcap.reader import make_reader

    with open(out, "rb") as f:
        (ch,) = make_reader(f).get_summary().channels.values()
    # the channel lists what its publishers offered, as rosbag2 records it: both of them
    offers = parse_offered_qos(ch.metadata["offered_qos_profiles"])
    assert sorted(o.durability for o in offers) == ["transient_local", "volatile"]


def test_the_rig_table_alone_would_not_match_a_volatile_publisher():
    """The reason for adapting: a TRANSIENT_LOCAL request refuses a VOLATILE offer."""
    from drillstring_common.ros import qos

    assert not qos.accepts(qos.LATCHED, qos.DEFAULT)
    assert qos.accepts(qos.QosProfile("keep_all", 1, "reliable", "volatile"), qos.LATCHED)
    assert qos.adapt_to_offers([qos.LATCHED, qos.DEFAULT]).durability == "volatile"
    assert qos.adapt_to_offers([qos.LATCHED, qos.CLOCK]).reliability == "best_effort"
    assert qos.adapt_to_offers([qos.LATCHED, qos.LATCHED]) == qos.LATCHED
