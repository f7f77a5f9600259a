"""The rclpy backend, in a process that imports rclpy (a sourced Jazzy).

These run where rclpy is importable: with Jazzy sourced, or through
tests/jazzy/test_rclpy_suite.py, which runs this module (and the other rclpy-marked ones)
under /opt/jazzy as a subprocess. Samples cross rclpy as the project codec's CDR, so the
checks are: every rig message round-trips through real rclpy publishers and subscriptions,
QoS maps, interrupt and callback errors, setpoints from latched and volatile rclpy
publishers, real declared parameters, and the DDS backend seen from a real rclpy node.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from drillstring_common.errors import ParameterError
from drillstring_common.ros import msgs, qos

ROOT = Path(__file__).resolve().parents[2]
RCLPY_SKIP_REASON = ("rclpy not importable in this process; tests/jazzy/test_rclpy_suite.py "
                     "runs these under /opt/jazzy")
DOMAIN = 201 + os.getpid() % 30  # away from the DDS tests' 1..200

SAMPLES = [
    msgs.Float64(data=-0.5),
    msgs.Float64MultiArray(
        layout=msgs.MultiArrayLayout(
            dim=[msgs.MultiArrayDimension(label="a,b", size=2, stride=2)], data_offset=0
        ),
        data=[1.5, -2.0],
    ),
    msgs.Bool(data=True),
    msgs.Clock(clock=msgs.Time(sec=5, nanosec=6)),
    msgs.JointState(
        header=msgs.Header(stamp=msgs.Time(sec=1, nanosec=2), frame_id="rig"),
        name=["rotary_table", "bit"],
        position=[0.25, -1.0],
        velocity=[5.0, 0.0],
        effort=[1.5e4, -2.0e3],
    ),
    msgs.DiagnosticArray(
        header=msgs.Header(stamp=msgs.Time(sec=3, nanosec=0), frame_id=""),
        status=[
            msgs.DiagnosticStatus(
                level=msgs.DiagnosticStatus.ERROR,
                name="plant",
                message="bad WOB",
                hardware_id="sim",
                values=[msgs.KeyValue(key="wob", value="nan")],
            )
        ],
    ),
]  # (rmw_dds_common types are rmw's business on the rclpy side: not converted there)


# --- with rclpy -----------------------------------------------------------------------------


@pytest.fixture
def rclpy_transport(monkeypatch):
    pytest.importorskip("rclpy", reason=RCLPY_SKIP_REASON)
    # a DDS-backend peer applies loopback-only discovery; make the ROS side do the same
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    from drillstring_common.ros.rclpy_backend import RclpyTransport

    with RclpyTransport(domain_id=DOMAIN) as transport:
        yield transport


def spin_for(transport, seconds: float) -> int:
    return transport.spin_until(time.monotonic() + seconds)


@pytest.mark.rclpy
def test_rclpy_round_trip_with_rig_messages(rclpy_transport):
    node = rclpy_transport.create_node("echo", "drillstring")
    assert node.fully_qualified_name == "/drillstring/echo"
    got = []
    for msg in SAMPLES:
        type_name = msgs.type_name_of(msg)
        topic = "t_" + type(msg).__name__.lower()
        node.create_subscription(topic, type_name, qos.DEFAULT, got.append)
        pub = node.create_publisher(topic, type_name, qos.DEFAULT)
        assert pub.topic == f"/drillstring/{topic}"
        assert pub.wait_for_subscribers(1, 10.0)
        pub.publish(msg)
        deadline = time.monotonic() + 5
        while msg not in got and time.monotonic() < deadline:
            spin_for(rclpy_transport, 0.05)
        assert got[-1] == msg
        assert pub.wait_for_acks(5.0)
    with pytest.raises(ParameterError, match="sends std_msgs/msg/Float64"):
        node.create_publisher("f", "std_msgs/msg/Float64", qos.DEFAULT).publish(SAMPLES[1])


@pytest.mark.rclpy
def test_rclpy_setpoint_takes_latched_and_volatile_publishers(rclpy_transport):
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import Float64

    source = rclpy_transport.create_node("sources").rclpy_node
    latched = source.create_publisher(
        Float64, "/sp", QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    latched.publish(Float64(data=1.0))  # before the subscriber exists
    got: list[float] = []
    node = rclpy_transport.create_node("taker")
    node.create_setpoint_subscription("/sp", "std_msgs/msg/Float64", lambda m: got.append(m.data))
    deadline = time.monotonic() + 10
    while not got and time.monotonic() < deadline:
        spin_for(rclpy_transport, 0.05)
    assert got == [1.0]  # the latched value, once (two readers match the latched writer)
    volatile = source.create_publisher(Float64, "/sp", QoSProfile(depth=10))
    deadline = time.monotonic() + 10
    while volatile.get_subscription_count() < 1 and time.monotonic() < deadline:
        spin_for(rclpy_transport, 0.05)
    volatile.publish(Float64(data=2.0))
    deadline = time.monotonic() + 10
    while got[-1] != 2.0 and time.monotonic() < deadline:
        spin_for(rclpy_transport, 0.05)
    assert got == [1.0, 2.0]


@pytest.mark.rclpy
def test_rclpy_parameters_are_declared_with_descriptors(rclpy_transport):
    from drillstring_common.ros.parameters import ParameterSpec

    node = rclpy_transport.create_node("params")
    changed = []
    values = node.declare_parameters(
        [ParameterSpec("gain", 2.0, "a gain (N·m/rad)", range=(0.0, 10.0, 0.0)),
         ParameterSpec("chain", [1.0, 2.0], "inertias (kg·m²)", read_only=True)],
        on_set=lambda v: "no 7" if v["gain"] == 7.0 else None, on_change=changed.append)
    assert values == {"gain": 2.0, "chain": [1.0, 2.0], "use_sim_time": False}
    rcl = node.rclpy_node
    (d,) = rcl.describe_parameters(["gain"])
    assert d.description == "a gain (N·m/rad)" and d.floating_point_range[0].to_value == 10.0
    from rclpy.parameter import Parameter

    results = rcl.set_parameters([Parameter("gain", value=3.0), Parameter("gain", value=7.0),
                                  Parameter("gain", value=11.0), Parameter("chain", value=[1.0])])
    assert [r.successful for r in results] == [True, False, False, False]
    assert results[1].reason == "no 7" and "read-only" in results[3].reason
    assert changed == [{"gain": 3.0}]


@pytest.mark.rclpy
def test_rclpy_qos_mapping():
    pytest.importorskip("rclpy", reason=RCLPY_SKIP_REASON)
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

    from drillstring_common.ros.rclpy_convert import rclpy_qos

    latched = rclpy_qos(qos.LATCHED)
    assert latched.history == HistoryPolicy.KEEP_LAST and latched.depth == 1
    assert latched.reliability == ReliabilityPolicy.RELIABLE
    assert latched.durability == DurabilityPolicy.TRANSIENT_LOCAL
    sensor = rclpy_qos(qos.SENSOR_DATA)
    assert sensor.reliability == ReliabilityPolicy.BEST_EFFORT and sensor.depth == 5


@pytest.mark.rclpy
def test_rclpy_interrupt_and_callback_errors(rclpy_transport):
    node = rclpy_transport.create_node("n")

    def boom(msg):
        raise RuntimeError("bug in node code")

    node.create_subscription("/boom", "std_msgs/msg/Float64", qos.DEFAULT, boom)
    pub = node.create_publisher("/boom", "std_msgs/msg/Float64", qos.DEFAULT)
    assert pub.wait_for_subscribers(1, 10.0)
    pub.publish(msgs.Float64(data=1.0))
    with pytest.raises(RuntimeError, match="bug in node code"):
        spin_for(rclpy_transport, 5.0)
    timer = threading.Timer(0.1, rclpy_transport.interrupt)
    timer.start()
    t0 = time.monotonic()
    spin_for(rclpy_transport, 20.0)
    assert time.monotonic() - t0 < 5.0
    timer.join()


DDS_PUBLISHER_CHILD = """
import sys
from drillstring_common.ros import msgs, qos
from drillstring_common.ros.transport import create_transport
with create_transport("dds") as t:
    node = t.create_node("plant", "/drillstring")
    pub = node.create_publisher("bit_velocity", "std_msgs/msg/Float64", qos.DEFAULT)
    print("ready", flush=True)
    while not sys.stdin.closed and sys.stdin.readline().strip() == "pub":
        pub.publish(msgs.Float64(data=42.0))
"""


@pytest.mark.rclpy
@pytest.mark.dds
@pytest.mark.timeout(60)
def test_ros_node_sees_dds_backend_node_and_its_data(rclpy_transport):
    env = {k: v for k, v in os.environ.items() if k != "CYCLONEDDS_URI"}
    env.update(ROS_DOMAIN_ID=str(DOMAIN), PYTHONPATH=str(ROOT))
    child = subprocess.Popen(
        [sys.executable, "-c", DDS_PUBLISHER_CHILD],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert child.stdout.readline().strip() == "ready"
        node = rclpy_transport.create_node("listener")
        got = []
        node.create_subscription(
            "/drillstring/bit_velocity", "std_msgs/msg/Float64", qos.DEFAULT, got.append
        )
        rcl = node.rclpy_node
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and not got:
            child.stdin.write("pub\n")
            child.stdin.flush()
            spin_for(rclpy_transport, 0.1)
        assert got and got[-1] == msgs.Float64(data=42.0)
        # the ROS graph (rmw_dds_common) knows the DDS-backend node and its publisher
        assert ("plant", "/drillstring") in rcl.get_node_names_and_namespaces()
        (info,) = rcl.get_publishers_info_by_topic("/drillstring/bit_velocity")
        assert (info.node_name, info.node_namespace) == ("plant", "/drillstring")
        assert info.topic_type == "std_msgs/msg/Float64"
        assert str(info.topic_type_hash) == (
            "RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a"
        )
    finally:
        child.stdin.close()
        child.wait(timeout=10)


DDS_SUBSCRIBER_CHILD = """
import json, time
from drillstring_common.ros import msgs, qos
from drillstring_common.ros.transport import create_transport
with create_transport("dds") as t:
    node = t.create_node("controller", "/drillstring")
    node.create_subscription("wob", "std_msgs/msg/Float64", qos.DEFAULT,
                             lambda m: print(json.dumps(m.data), flush=True))
    print("ready", flush=True)
    t.spin_until(time.monotonic() + 30)
"""


@pytest.mark.rclpy
@pytest.mark.dds
@pytest.mark.timeout(60)
def test_dds_backend_receives_from_ros_node(rclpy_transport):
    env = {k: v for k, v in os.environ.items() if k != "CYCLONEDDS_URI"}
    env.update(ROS_DOMAIN_ID=str(DOMAIN), PYTHONPATH=str(ROOT))
    child = subprocess.Popen(
        [sys.executable, "-c", DDS_SUBSCRIBER_CHILD], stdout=subprocess.PIPE, text=True, env=env
    )
    try:
        assert child.stdout.readline().strip() == "ready"
        node = rclpy_transport.create_node("driller", "/drillstring")
        pub = node.create_publisher("wob", "std_msgs/msg/Float64", qos.DEFAULT)
        assert pub.wait_for_subscribers(1, 20.0)
        lines: list[str] = []
        reader = threading.Thread(target=lambda: lines.append(child.stdout.readline()))
        reader.start()
        deadline = time.monotonic() + 20
        while reader.is_alive() and time.monotonic() < deadline:
            pub.publish(msgs.Float64(data=1.25e4))
            reader.join(0.1)
        assert lines and json.loads(lines[0]) == 1.25e4
    finally:
        child.kill()
        child.wait(timeout=10)


DDS_PARAMETERS_CHILD = """
import json, sys, threading, time
from drillstring_common.ros.parameter_services import ParameterClient
from drillstring_common.ros.parameters import ParameterSpec
from drillstring_common.ros.transport import create_transport
with create_transport("dds") as t:
    node = t.create_node("dds_target", "/pc")
    node.declare_parameters([ParameterSpec("vd", 6.0, "rad/s")],
                            on_change=lambda v: print(json.dumps(v), flush=True))
    pc = ParameterClient(node, "/pc/rcl_target")
    calls = []
    threading.Thread(target=lambda: [calls.append(ln) for ln in sys.stdin], daemon=True).start()
    print("ready", flush=True)
    end = time.monotonic() + 30
    while time.monotonic() < end:
        t.spin_once(0.01)
        if calls and pc.ready():
            calls.pop()
            pc.set({"vd": 3.5}, lambda r: print(json.dumps([x.successful for x in r]),
                                                 flush=True))
"""


@pytest.mark.rclpy
@pytest.mark.dds
@pytest.mark.timeout(60)
def test_parameter_clients_across_the_backends(rclpy_transport):
    """rclpy's client sets a DDS-backend node's parameter, the DDS backend's client sets an
    rclpy node's (rclpy's own parameter services)."""
    from drillstring_common.ros.parameter_services import ParameterClient
    from drillstring_common.ros.parameters import ParameterSpec

    env = {k: v for k, v in os.environ.items() if k != "CYCLONEDDS_URI"}
    env.update(ROS_DOMAIN_ID=str(DOMAIN), PYTHONPATH=str(ROOT))
    child = subprocess.Popen([sys.executable, "-c", DDS_PARAMETERS_CHILD], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True, env=env)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(child.stdout), daemon=True)
    try:
        reader.start()
        node = rclpy_transport.create_node("rcl_target", "/pc")
        node.declare_parameters([ParameterSpec("vd", 6.0, "rad/s")])
        pc = ParameterClient(node, "/pc/dds_target")
        deadline = time.monotonic() + 20
        while not ("ready\n" in lines and pc.ready()) and time.monotonic() < deadline:
            spin_for(rclpy_transport, 0.05)
        got = []
        pc.set({"vd": 4.5}, got.append)
        while not got and time.monotonic() < deadline:
            spin_for(rclpy_transport, 0.05)
        assert [r.successful for r in got[0]] == [True]
        child.stdin.write("call\n")
        child.stdin.flush()
        while "[true]\n" not in lines and time.monotonic() < deadline:
            spin_for(rclpy_transport, 0.05)
        assert '{"vd": 4.5}\n' in lines and "[true]\n" in lines, lines
        assert node.rclpy_node.get_parameter("vd").value == 3.5
    finally:
        child.stdin.close()
        child.kill()
        child.wait(timeout=10)
