"""The Cyclone DDS backend against an independent raw DDS endpoint, across processes.

The project's transport runs in child processes (started with ``CYCLONEDDS_URI`` unset, so it
must apply its own loopback configuration). This test process talks to it through raw
cyclonedds entities defined *here*: its own ``IdlStruct`` types, its own QoS, its own loopback
configuration, and no import of ``drillstring_common.ros``. What a Jazzy node would see is
checked from the outside: DDS topic and type names, XCDR1 payloads, offered QoS,
participant USER_DATA, advertised addresses, and ``ros_discovery_info``.

The ROS domain id comes from the pid (odd ids for the cross-process tests, the next even id
for in-process ones), so parallel runs do not cross-talk.
"""

import json
import os
import queue
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from cyclonedds._clayer import ddspy_write
from cyclonedds.builtin import (
    BuiltinDataReader,
    BuiltinTopicDcpsParticipant,
    BuiltinTopicDcpsPublication,
    BuiltinTopicDcpsSubscription,
)
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from dds_peer import (
    FLOAT64_HASH,
    INFINITE,
    JOINT_STATE_HASH,
    RAW_LOOPBACK,
    RawFloat64,
    RawHeader,
    RawJointState,
    RawParticipantInfo,
    RawTime,
    raw_qos,
    take_raw_bytes,
    wait_for,
)

from drillstring_common.errors import ParameterError, TransportError, UnknownNameError

pytestmark = [pytest.mark.dds, pytest.mark.timeout(60)]

ROOT = Path(__file__).resolve().parents[2]
NETWORK_ENV = "DRILLSTRING_DDS_NETWORK"
# 1, 3, ..., 167: raw endpoint here, project in children; 170..189 are other modules' own
DOMAIN = 1 + (os.getpid() % 84) * 2
LOCAL_DOMAIN = DOMAIN + 1  # project transport inside this process
def padded_equal(received: bytes, own: bytes) -> bool:
    # a writer may pad the payload to a multiple of 4 with zeros
    return received[: len(own)] == own and set(received[len(own) :]) <= {0}


# --- child processes ------------------------------------------------------------------------


def child_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("CYCLONEDDS_URI", NETWORK_ENV)}
    env["ROS_DOMAIN_ID"] = str(DOMAIN)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


class Child:
    """A Python child process speaking JSON lines on stdout, commands on stdin."""

    def __init__(self, code: str) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-c", code],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=child_env(),
            cwd=ROOT,
        )
        self.lines: queue.Queue[dict] = queue.Queue()
        self.seen: list[dict] = []
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        for line in self.proc.stdout:
            line = line.strip()
            if line.startswith("{"):
                self.lines.put(json.loads(line))

    def expect(self, predicate, timeout: float, what: str) -> dict:
        deadline = time.monotonic() + timeout
        for item in self.seen:
            if predicate(item):
                return item
        while time.monotonic() < deadline:
            try:
                item = self.lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                break
            self.seen.append(item)
            if predicate(item):
                return item
        stderr = "" if self.proc.poll() is None else self.proc.stderr.read()
        raise AssertionError(f"child never reported {what}; seen {self.seen[-5:]}; {stderr}")

    def send(self, line: str) -> None:
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def close(self) -> int:
        if self.proc.poll() is None:
            try:
                self.send("quit")
                self.proc.wait(timeout=10)
            except (BrokenPipeError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode


# The project's publisher side: node /drillstring/plant with three publishers.
PUBLISHER_CHILD = """
import json, sys, time
from drillstring_common.ros import msgs, qos
from drillstring_common.ros.transport import create_transport

def say(**kw):
    print(json.dumps(kw), flush=True)

with create_transport("dds") as transport:
    node = transport.create_node("plant", "/drillstring")
    vel = node.create_publisher("bit_velocity", "std_msgs/msg/Float64", qos.DEFAULT)
    js = node.create_publisher("joint_states", "sensor_msgs/msg/JointState", qos.DEFAULT)
    wob = node.create_publisher("wob_setpoint", "std_msgs/msg/Float64", qos.LATCHED)
    wob.publish(msgs.Float64(data=12000.0))
    say(ready=True, config=transport.config.source, domain=transport.domain_id)
    vel.wait_for_subscribers(1, 20.0)
    js.wait_for_subscribers(1, 20.0)
    say(matched=True)
    assert sys.stdin.readline().strip() == "go"
    for i in range(20):
        vel.publish(msgs.Float64(data=float(i)))
        js.publish(msgs.JointState(
            header=msgs.Header(stamp=msgs.stamp(100.0 + i * 0.001), frame_id="rig"),
            name=["rotary_table", "bit"], position=[0.5 * i, -0.25], velocity=[5.0, 0.0]))
        # keep last 10: a burst of 20 could lose a sample for good if it needed a resend
        vel.wait_for_acks(5.0)
        js.wait_for_acks(5.0)
    say(sent=20)
    sys.stdin.readline()
"""

# The project's subscriber side: node /drillstring/controller; reports what it gets.
SUBSCRIBER_CHILD = """
import json, sys, threading, time
from drillstring_common.ros import msgs, qos
from drillstring_common.ros.transport import create_transport

def say(**kw):
    print(json.dumps(kw), flush=True)

with create_transport("dds") as transport:
    node = transport.create_node("controller", "drillstring")
    wob = node.create_subscription("wob", "std_msgs/msg/Float64", qos.DEFAULT,
                                   lambda m: say(topic="wob", data=m.data))
    js = node.create_subscription(
        "joint_states", "sensor_msgs/msg/JointState", qos.DEFAULT,
        lambda m: say(topic="js", name=m.name, position=m.position,
                      stamp=[m.header.stamp.sec, m.header.stamp.nanosec]))
    stop = threading.Event()
    def watch_stdin():
        sys.stdin.readline()
        stop.set()
        transport.interrupt()
    threading.Thread(target=watch_stdin, daemon=True).start()
    say(ready=True, config=transport.config.source)
    last = None
    deadline = time.monotonic() + 45
    while not stop.is_set() and time.monotonic() < deadline:
        transport.spin_until(time.monotonic() + 0.05)
        status = (wob.received_count, wob.invalid_count)
        if status != last:
            last = status
            say(received=status[0], invalid=status[1])
"""

# A raw writer process that publishes a few samples and exits (no drillstring import).
RAW_WRITER_CHILD = f"""
import time, sys
from dataclasses import dataclass
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.idl import IdlStruct, types
from cyclonedds.idl.annotations import final
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic

@final
@dataclass
class F(IdlStruct, typename="std_msgs::msg::dds_::Float64_"):
    data: types.float64 = 0.0

dom = Domain({DOMAIN}, '''{RAW_LOOPBACK}''')
dp = DomainParticipant({DOMAIN})
qos = Qos(Policy.History.KeepLast(10), Policy.Reliability.Reliable(10**8),
          Policy.Durability.Volatile, Policy.DataRepresentation(use_cdrv0_representation=True))
w = DataWriter(dp, Topic(dp, "rt/drillstring/wob", F), qos)
t0 = time.monotonic()
while w.get_publication_matched_status().current_count < 1:
    assert time.monotonic() - t0 < 20, "no reader"
    time.sleep(0.01)
time.sleep(0.5)
for i in range(5):
    w.write(F(100.0 + i))
    time.sleep(0.02)
w.wait_for_acks(10**9)
del w  # a node exiting cleanly deletes its writer (a crash would leave it to the 10 s lease)
print("done", flush=True)
"""


@pytest.fixture(scope="module")
def raw():
    """The test's own participant on DOMAIN, with builtin-topic readers from the start."""
    domain = Domain(DOMAIN, RAW_LOOPBACK)
    dp = DomainParticipant(DOMAIN)
    ns = type("Raw", (), {})()
    ns.domain, ns.dp = domain, dp
    ns.participants = BuiltinDataReader(dp, BuiltinTopicDcpsParticipant)
    ns.publications = BuiltinDataReader(dp, BuiltinTopicDcpsPublication)
    ns.subscriptions = BuiltinDataReader(dp, BuiltinTopicDcpsSubscription)
    ns.topics = {}

    def topic(name, cls):
        if name not in ns.topics:
            ns.topics[name] = Topic(dp, name, cls)
        return ns.topics[name]

    ns.topic = topic
    yield ns


def find_endpoints(reader: BuiltinDataReader, topic_name: str) -> list:
    return [e for e in reader.read(N=10_000) if e.topic_name == topic_name]


def policies(qos: Qos, kind) -> list:
    return [p for p in qos if isinstance(p, kind)]


# --- project publishes, raw test endpoint reads ---------------------------------------------


def test_project_publisher_seen_by_independent_raw_endpoint(raw):
    vel_reader = DataReader(raw.dp, raw.topic("rt/drillstring/bit_velocity", RawFloat64), raw_qos(depth=100))
    js_reader = DataReader(
        raw.dp, raw.topic("rt/drillstring/joint_states", RawJointState), raw_qos(depth=100)
    )
    info_reader = DataReader(
        raw.dp,
        raw.topic("ros_discovery_info", RawParticipantInfo),
        raw_qos(keep_all=True, transient_local=True),
    )
    child = Child(PUBLISHER_CHILD)
    try:
        ready = child.expect(lambda m: m.get("ready"), 20, "ready")
        assert ready["config"] == "loopback" and ready["domain"] == DOMAIN
        child.expect(lambda m: m.get("matched"), 20, "matched subscribers")
        for reader in (vel_reader, js_reader):
            wait_for(
                lambda r=reader: r.get_subscription_matched_status().current_count >= 1,
                10,
                "raw readers matching the project's writers",
            )
        child.send("go")

        # data: XCDR1 bytes, identical to what the test's own types serialize
        velocities: list[bytes] = []
        joint_states: list[bytes] = []
        wait_for(
            lambda: (
                velocities.extend(take_raw_bytes(vel_reader))
                or joint_states.extend(take_raw_bytes(js_reader))
                or (len(velocities) >= 20 and len(joint_states) >= 20)
            ),
            10,
            "20 samples on each topic",
        )
        for i, data in enumerate(velocities):
            assert data[:4] == b"\x00\x01\x00\x00"  # classic CDR, little endian
            assert padded_equal(data, RawFloat64(float(i)).serialize(use_version_2=False))
        for i, data in enumerate(joint_states):
            assert data[:4] == b"\x00\x01\x00\x00"
            decoded = RawJointState.deserialize(data)
            assert decoded.name == ["rotary_table", "bit"]
            assert decoded.position == [0.5 * i, -0.25] and decoded.velocity == [5.0, 0.0]
            assert decoded.effort == [] and decoded.header.frame_id == "rig"
            expected_ns = round((100.0 + i * 0.001) * 1e9)
            stamp = decoded.header.stamp
            assert abs(stamp.sec * 10**9 + stamp.nanosec - expected_ns) <= 1
            assert padded_equal(data, decoded.serialize(use_version_2=False))

        # offered QoS, type names and type hashes of the writers, from DCPSPublication
        (vel_pub,) = find_endpoints(raw.publications, "rt/drillstring/bit_velocity")
        (js_pub,) = find_endpoints(raw.publications, "rt/drillstring/joint_states")
        (wob_pub,) = find_endpoints(raw.publications, "rt/drillstring/wob_setpoint")
        assert vel_pub.type_name == "std_msgs::msg::dds_::Float64_"
        assert js_pub.type_name == "sensor_msgs::msg::dds_::JointState_"
        assert wob_pub.type_name == "std_msgs::msg::dds_::Float64_"
        for pub, hash_ in ((vel_pub, FLOAT64_HASH), (js_pub, JOINT_STATE_HASH)):
            q = pub.qos
            assert q[Policy.Reliability] == Policy.Reliability.Reliable(max_blocking_time=INFINITE)
            assert q[Policy.History] == Policy.History.KeepLast(10)
            assert q[Policy.Durability] == Policy.Durability.Volatile
            assert q[Policy.DataRepresentation] == Policy.DataRepresentation(
                use_cdrv0_representation=True, use_xcdrv2_representation=False
            )
            assert q[Policy.Userdata] == Policy.Userdata(f"typehash={hash_};".encode())
        wq = wob_pub.qos
        assert wq[Policy.Durability] == Policy.Durability.TransientLocal
        assert wq[Policy.History] == Policy.History.KeepLast(1)
        assert wq[Policy.DurabilityService].history == Policy.History.KeepLast(1)
        assert wq[Policy.Reliability] == Policy.Reliability.Reliable(max_blocking_time=INFINITE)

        # the participant: enclave USER_DATA, and only loopback addresses advertised
        ppant_key = vel_pub.participant_key
        assert js_pub.participant_key == ppant_key == wob_pub.participant_key
        (ppant,) = [p for p in raw.participants.read(N=10_000) if p.key == ppant_key]
        assert ppant.qos[Policy.Userdata] == Policy.Userdata(b"enclave=/;")
        (addresses,) = [
            p.value for p in policies(ppant.qos, Policy.Property) if p.key == "__NetworkAddresses"
        ]
        lo_index = socket.if_nametoindex("lo")
        for locator in addresses.split(","):  # e.g. udp/127.0.0.1:7412@1
            address, _, if_index = locator.rpartition("@")
            assert int(if_index) == lo_index, f"{locator} is not on lo"
            host = address.split("/", 1)[1].rsplit(":", 1)[0]
            assert host.startswith(("127.", "239.")), locator

        # ros_discovery_info: this participant's snapshot names the node and its writers
        writer_gids = {p.key.bytes for p in (vel_pub, js_pub, wob_pub)}

        def latest_snapshot():
            # re-published whole on every change: the newest sample is the current graph
            mine = [s for s in info_reader.read(N=1000) if bytes(s.gid.data) == ppant_key.bytes]
            return mine[-1] if mine else None

        info = wait_for(latest_snapshot, 10, "ros_discovery_info from the project's participant")
        (plant,) = [
            n
            for n in info.node_entities_info_seq
            if (n.node_namespace, n.node_name) == ("/drillstring", "plant")
        ]
        assert {bytes(g.data) for g in plant.writer_gid_seq} == writer_gids
        assert plant.reader_gid_seq == []
        (info_pub,) = [
            p
            for p in find_endpoints(raw.publications, "ros_discovery_info")
            if p.participant_key == ppant_key
        ]
        assert info_pub.type_name == "rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"
        assert info_pub.qos[Policy.Durability] == Policy.Durability.TransientLocal
        assert info_pub.qos[Policy.History] == Policy.History.KeepLast(1)

        # the latched setpoint reaches a late joiner
        late = DataReader(
            raw.dp,
            raw.topic("rt/drillstring/wob_setpoint", RawFloat64),
            raw_qos(depth=1, transient_local=True),
        )
        got = wait_for(lambda: late.take(N=10), 10, "the latched WOB setpoint")
        assert [s.data for s in got] == [12000.0]
    finally:
        assert child.close() == 0, child.proc.stderr.read()


# --- raw test endpoint publishes, project subscribes ----------------------------------------


def test_raw_publisher_reaches_project_subscription(raw):
    child = Child(SUBSCRIBER_CHILD)
    try:
        assert child.expect(lambda m: m.get("ready"), 20, "ready")["config"] == "loopback"
        wob_w = DataWriter(raw.dp, raw.topic("rt/drillstring/wob", RawFloat64), raw_qos(depth=10))
        js_w = DataWriter(
            raw.dp, raw.topic("rt/drillstring/joint_states", RawJointState), raw_qos(depth=10)
        )
        js_msg = RawJointState(
            header=RawHeader(stamp=RawTime(3, 250_000_000), frame_id="rig"),
            name=["bit"],
            position=[1.5],
        )
        # repeat until received: a sample written the instant of matching may be lost
        deadline = time.monotonic() + 15
        k = 0
        while time.monotonic() < deadline:
            wob_w.write(RawFloat64(float(k)))
            js_w.write(js_msg)
            k += 1
            try:
                child.expect(lambda m: m.get("topic") == "js", 0.05, "js")
                child.expect(lambda m: m.get("topic") == "wob", 0.05, "wob")
                break
            except AssertionError:
                continue
        js = child.expect(lambda m: m.get("topic") == "js", 1, "a JointState")
        assert js == {"topic": "js", "name": ["bit"], "position": [1.5], "stamp": [3, 250_000_000]}
        wob_values = [m["data"] for m in child.seen if m.get("topic") == "wob"]
        assert wob_values and wob_values == sorted(wob_values)
        assert set(wob_values) <= {float(i) for i in range(k)}

        # what the project's readers request, from DCPSSubscription
        subs = find_endpoints(raw.subscriptions, "rt/drillstring/wob")
        (sub,) = [s for s in subs if s.participant_key != raw.dp.guid]
        assert sub.type_name == "std_msgs::msg::dds_::Float64_"
        assert sub.qos[Policy.Reliability].__class__ is Policy.Reliability.Reliable
        assert sub.qos[Policy.History] == Policy.History.KeepLast(10)
        assert sub.qos[Policy.DataRepresentation] == Policy.DataRepresentation(
            use_cdrv0_representation=True, use_xcdrv2_representation=False
        )
        assert sub.qos[Policy.Userdata] == Policy.Userdata(f"typehash={FLOAT64_HASH};".encode())
    finally:
        assert child.close() == 0, child.proc.stderr.read()


def test_writer_process_exit_does_not_kill_the_spin_loop(raw):
    child = Child(SUBSCRIBER_CHILD)
    try:
        child.expect(lambda m: m.get("ready"), 20, "ready")
        writer = subprocess.run(
            [sys.executable, "-c", RAW_WRITER_CHILD],
            check=False,
            capture_output=True,
            text=True,
            timeout=40,
            env=child_env(),
        )
        assert writer.returncode == 0 and "done" in writer.stdout, writer.stderr
        # the writer left: the reader got a data-less sample, counted, not called back
        status = child.expect(lambda m: m.get("invalid", 0) >= 1, 10, "an invalid sample")
        assert status["received"] >= 1
        assert child.proc.poll() is None, "subscriber process died"
        # and the loop still delivers from a new writer
        w = DataWriter(raw.dp, raw.topic("rt/drillstring/wob", RawFloat64), raw_qos(depth=10))
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            w.write(RawFloat64(7.0))
            try:
                child.expect(lambda m: m.get("data") == 7.0, 0.05, "7.0")
                break
            except AssertionError:
                continue
        child.expect(lambda m: m.get("data") == 7.0, 1, "data after the invalid sample")
        assert {m["data"] for m in child.seen if "data" in m} >= {100.0, 7.0}
    finally:
        assert child.close() == 0, child.proc.stderr.read()


# --- the project's transport inside this process (LOCAL_DOMAIN) -----------------------------
# Only these tests import drillstring_common.ros; the raw endpoints above never see its objects.


@pytest.fixture
def ros(monkeypatch):
    """The project's ROS modules, with the environment of a plain user shell."""
    monkeypatch.delenv("CYCLONEDDS_URI", raising=False)
    monkeypatch.delenv(NETWORK_ENV, raising=False)
    from drillstring_common.ros import dds, msgs, qos, transport

    return type("Ros", (), {"dds": dds, "msgs": msgs, "qos": qos, "transport": transport})


@pytest.fixture
def local(ros):
    with ros.dds.DdsTransport(domain_id=LOCAL_DOMAIN) as transport:
        yield transport


def test_local_round_trip_counts_callbacks(ros, local):
    assert local.config.source == "loopback"
    node = local.create_node("plant", "drillstring")
    got = []
    sub = node.create_subscription(
        "bit_velocity", "std_msgs/msg/Float64", ros.qos.DEFAULT, got.append
    )
    pub = node.create_publisher(
        "/drillstring/bit_velocity", "std_msgs/msg/Float64", ros.qos.DEFAULT
    )
    assert pub.topic == sub.topic == "/drillstring/bit_velocity"
    assert node.fully_qualified_name == "/drillstring/plant"
    assert pub.wait_for_subscribers(1, 5.0) and pub.matched_count() == 1
    for i in range(3):
        pub.publish(ros.msgs.Float64(data=float(i)))
    count = local.spin_until(time.monotonic() + 0.3)
    assert count == 3 == sub.received_count and sub.invalid_count == 0
    assert got == [ros.msgs.Float64(data=x) for x in (0.0, 1.0, 2.0)]
    pub.publish(ros.msgs.Float64(data=9.0))
    assert local.spin_once(2.0) == 1 and got[-1].data == 9.0
    sub.close()
    pub.publish(ros.msgs.Float64(data=10.0))
    local.spin_until(time.monotonic() + 0.1)
    assert got[-1].data == 9.0, "a closed subscription must not call back"


def test_sim_time_clock_is_current_but_never_wakes_the_node(ros, local):
    """use_sim_time: /clock (one a lockstep step) does not wake a spin; the node's time is the
    latest /clock all the same, and the other callbacks see the /clock sent before them."""
    node = local.create_node("ctl", "drillstring")
    node.declare_parameters([])
    node.parameters.set([("use_sim_time", True)])
    seen = []
    node.create_subscription("x", "std_msgs/msg/Float64", ros.qos.DEFAULT,
                             lambda m: seen.append((m.data, node.now_ns())))
    clock = node.create_publisher("/clock", "rosgraph_msgs/msg/Clock", ros.qos.CLOCK)
    x = node.create_publisher("x", "std_msgs/msg/Float64", ros.qos.DEFAULT)
    assert clock.wait_for_subscribers(1, 5.0) and x.wait_for_subscribers(1, 5.0)
    local.spin_until(time.monotonic() + 0.2)  # what set-up left (parameter events ...)
    clock.publish(ros.msgs.Clock(clock=ros.msgs.stamp_from_ns(7_000_000_000)))
    t0 = time.monotonic()
    assert local.spin_once(0.3) == 0  # nothing but /clock: the whole timeout passes
    assert time.monotonic() - t0 >= 0.29
    assert node.now_ns() == 7_000_000_000
    clock.publish(ros.msgs.Clock(clock=ros.msgs.stamp_from_ns(8_000_000_000)))
    x.publish(ros.msgs.Float64(data=1.0))
    local.spin_until(time.monotonic() + 0.3)
    assert seen == [(1.0, 8_000_000_000)]
    node.parameters.set([("use_sim_time", False)])
    assert abs(node.now_ns() - time.time_ns()) < 5e9


ACKER_CHILD = f"""
import json, time
from drillstring_common.ros import qos
from drillstring_common.ros.transport import create_transport
with create_transport("dds", domain_id={LOCAL_DOMAIN}) as t:
    n = t.create_node("acker")
    n.create_subscription("/acks", "std_msgs/msg/Float64", qos.DEFAULT, lambda m: None)
    print(json.dumps({{"ready": True}}), flush=True)
    end = time.monotonic() + 30
    while time.monotonic() < end:
        t.spin_once(0.1)
"""


def test_wait_for_acks_true_when_acknowledged_false_on_timeout(ros, local):
    import signal

    node = local.create_node("acked")
    pub = node.create_publisher("/acks", "std_msgs/msg/Float64", ros.qos.DEFAULT)
    assert pub.wait_for_acks(0.5)  # nothing sent, nobody matched
    child = Child(ACKER_CHILD)
    try:
        child.expect(lambda m: m.get("ready"), 20, "ready")
        assert pub.wait_for_subscribers(1, 20.0)
        time.sleep(0.3)
        pub.publish(ros.msgs.Float64(data=1.0))
        assert pub.wait_for_acks(5.0)
        os.kill(child.proc.pid, signal.SIGSTOP)  # a reader that cannot answer
        try:
            pub.publish(ros.msgs.Float64(data=2.0))
            t0 = time.monotonic()
            assert pub.wait_for_acks(0.3) is False
            assert time.monotonic() - t0 >= 0.25
        finally:
            os.kill(child.proc.pid, signal.SIGCONT)
        assert pub.wait_for_acks(5.0)
    finally:
        child.proc.kill()
        child.proc.wait()
    pub.close()
    with pytest.raises(TransportError, match="closed"):
        pub.wait_for_acks(0.1)


def test_spin_until_returns_promptly_with_small_overhead(local):
    local.create_node("idle")
    lateness = []
    for _ in range(100):
        deadline = time.monotonic() + 0.002
        local.spin_until(deadline)
        lateness.append(time.monotonic() - deadline)
    lateness.sort()
    assert lateness[0] >= 0, "returned before the deadline"
    assert lateness[89] < 0.005, f"p90 lateness {lateness[89] * 1e3:.2f} ms"
    t0 = time.perf_counter()
    for _ in range(1000):
        local.spin_until(0.0)  # deadline in the past: one dispatch pass only
    per_call = (time.perf_counter() - t0) / 1000
    assert per_call < 100e-6, f"{per_call * 1e6:.1f} us per call"


def test_interrupt_from_another_thread_ends_a_long_spin(local):
    timer = threading.Timer(0.05, local.interrupt)
    timer.start()
    t0 = time.monotonic()
    local.spin_until(t0 + 20.0)
    assert time.monotonic() - t0 < 2.0
    timer.join()


def test_callback_exception_propagates_and_spinning_goes_on(ros, local):
    node = local.create_node("n")
    seen = []

    def callback(msg):
        seen.append(msg.data)
        if msg.data < 0:
            raise RuntimeError("bug in node code")

    node.create_subscription("/x", "std_msgs/msg/Float64", ros.qos.DEFAULT, callback)
    pub = node.create_publisher("/x", "std_msgs/msg/Float64", ros.qos.DEFAULT)
    assert pub.wait_for_subscribers(1, 5.0)
    pub.publish(ros.msgs.Float64(data=-1.0))
    with pytest.raises(RuntimeError, match="bug in node code"):
        local.spin_until(time.monotonic() + 2.0)
    pub.publish(ros.msgs.Float64(data=1.0))
    local.spin_until(time.monotonic() + 0.2)
    assert seen == [-1.0, 1.0]


def test_undecodable_sample_is_counted_not_delivered(ros, local):
    node = local.create_node("n")
    got = []
    sub = node.create_subscription("/raw_in", "std_msgs/msg/Float64", ros.qos.DEFAULT, got.append)
    dp = DomainParticipant(LOCAL_DOMAIN)  # joins the domain the project configured
    w = DataWriter(dp, Topic(dp, "rt/raw_in", RawFloat64), raw_qos(depth=10))
    wait_for(lambda w=w: w.get_publication_matched_status().current_count, 5, "match")
    assert ddspy_write(w._ref, bytes.fromhex("00070000") + bytes(8)) == 0  # XCDR2 header
    w.write(RawFloat64(4.0))
    local.spin_until(time.monotonic() + 0.3)
    assert got == [ros.msgs.Float64(data=4.0)]
    assert sub.invalid_count == 1 and sub.received_count == 1
    del w  # the writer leaving is a data-less sample: counted too, no callback
    local.spin_until(time.monotonic() + 0.3)
    assert sub.invalid_count == 2 and len(got) == 1


def test_raw_publish_and_raw_subscription_keep_the_bytes(ros, local):
    # for the bag replayer and recorder: bytes in and out unchanged, with source timestamps
    node = local.create_node("recorder")
    raw_got = []
    node.create_raw_subscription("/wob", "std_msgs/msg/Bool", ros.qos.DEFAULT, raw_got.append)
    pub = node.create_publisher("/wob", "std_msgs/msg/Bool", ros.qos.DEFAULT)
    assert pub.wait_for_subscribers(1, 5.0)
    data = ros.msgs.encode(ros.msgs.Bool(data=True))
    assert data == bytes.fromhex("0001000001")
    t0 = time.time_ns()
    pub.publish_raw(data)
    pub.publish(ros.msgs.Bool(data=False))
    local.spin_until(time.monotonic() + 0.3)
    assert [s.data for s in raw_got] == [data + bytes(3), bytes.fromhex("0001000000000000")]
    assert all(t0 - 10**9 < s.source_timestamp_ns < time.time_ns() + 10**9 for s in raw_got)
    with pytest.raises(ParameterError, match="classic CDR .XCDR1. header"):
        pub.publish_raw(bytes.fromhex("00070000") + bytes(4))


def test_discovery_info_is_republished_on_every_change(ros, local):
    dp = DomainParticipant(LOCAL_DOMAIN)
    reader = DataReader(
        dp,
        Topic(dp, "ros_discovery_info", RawParticipantInfo),
        raw_qos(keep_all=True, transient_local=True),
    )

    def latest():
        mine = [s for s in reader.read(N=1000) if bytes(s.gid.data) == local.participant_gid]
        return mine[-1] if mine else None

    def nodes():
        info = latest()
        return {
            (n.node_namespace, n.node_name): (
                {bytes(g.data) for g in n.reader_gid_seq},
                {bytes(g.data) for g in n.writer_gid_seq},
            )
            for n in (info.node_entities_info_seq if info else [])
        }

    node = local.create_node("pd", "/drillstring")
    pub = node.create_publisher("cmd", "std_msgs/msg/Float64", ros.qos.DEFAULT)
    sub = node.create_subscription("fb", "std_msgs/msg/Float64", ros.qos.SENSOR_DATA, print)
    expected = {("/drillstring", "pd"): ({sub.gid}, {pub.gid})}
    wait_for(lambda: nodes() == expected, 5, "node with its reader and writer")
    pub.close()
    wait_for(lambda: nodes() == {("/drillstring", "pd"): ({sub.gid}, set())}, 5, "writer gone")
    node.close()
    wait_for(lambda: nodes() == {}, 5, "node gone")


def test_publish_checks_type_and_state(ros, local):
    node = local.create_node("n")
    pub = node.create_publisher("/y", "std_msgs/msg/Float64", ros.qos.DEFAULT)
    with pytest.raises(ParameterError, match="sends std_msgs/msg/Float64, got Bool"):
        pub.publish(ros.msgs.Bool(data=True))
    pub.close()
    pub.close()  # idempotent
    with pytest.raises(TransportError, match="closed"):
        pub.publish(ros.msgs.Float64(data=1.0))
    with pytest.raises(TransportError, match="already carries"):
        node.create_subscription("/y", "std_msgs/msg/Bool", ros.qos.DEFAULT, print)
    node.close()
    with pytest.raises(TransportError, match="closed"):
        node.create_publisher("/z", "std_msgs/msg/Float64", ros.qos.DEFAULT)


# --- configuration and factory (no traffic) -------------------------------------------------


def test_config_precedence(ros, monkeypatch):
    select = ros.dds.select_config
    assert select().source == "loopback"
    xml = select().xml
    for needle in (
        'NetworkInterface name="lo"',
        '<Peer address="127.0.0.1"/>',
        "<ParticipantIndex>auto</ParticipantIndex>",
        "<MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>",
    ):
        assert needle in xml
    assert select(network=True) == ros.dds.ConfigChoice("network", None)
    monkeypatch.setenv(NETWORK_ENV, "1")
    assert select().source == "network"
    assert select(network=False).source == "loopback"
    monkeypatch.setenv(NETWORK_ENV, "maybe")
    with pytest.raises(ParameterError, match="DRILLSTRING_DDS_NETWORK='maybe'"):
        select()
    monkeypatch.setenv("CYCLONEDDS_URI", "file:///etc/cyclone.xml")  # the user's always wins
    assert select(network=False) == ros.dds.ConfigChoice("user", None)


def test_refuses_a_domain_it_did_not_configure(ros, raw):
    # DOMAIN was created by the raw fixture with its own config: no silent reuse
    with pytest.raises(TransportError, match="already exists in this process"):
        ros.dds.ensure_domain(DOMAIN)


@pytest.mark.parametrize(
    ("env", "given", "expected"),
    [(None, None, 0), ("7", None, 7), ("7", 3, 3), (" 232 ", None, 232)],
)
def test_domain_id_resolution(ros, monkeypatch, env, given, expected):
    if env is None:
        monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    else:
        monkeypatch.setenv("ROS_DOMAIN_ID", env)
    assert ros.transport.resolve_domain_id(given) == expected


@pytest.mark.parametrize(("env", "given"), [("233", None), ("-1", None), ("x", None), (None, 500)])
def test_bad_domain_ids_name_the_rule(ros, monkeypatch, env, given):
    monkeypatch.setenv("ROS_DOMAIN_ID", env or "0")
    with pytest.raises(ParameterError, match=r"0\.\.232"):
        ros.transport.resolve_domain_id(given)


def test_factory_backends(ros):
    with pytest.raises(UnknownNameError, match="'auto', 'dds' or 'rclpy'"):
        ros.transport.create_transport("zenoh")
    if not ros.transport.rclpy_available():
        with pytest.raises(TransportError, match="rclpy is not importable"):
            ros.transport.create_transport("rclpy", domain_id=LOCAL_DOMAIN)
        with ros.transport.create_transport("auto", domain_id=LOCAL_DOMAIN) as t:
            assert t.backend == "dds"
