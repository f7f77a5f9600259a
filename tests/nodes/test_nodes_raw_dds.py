"""The plant and controller nodes seen from an independent raw Cyclone DDS endpoint.

The nodes run as child processes (loopback-only by their own configuration). This test
process talks to them with cyclonedds entities defined here: its own ``IdlStruct`` types,
its own QoS, its own loopback configuration, and no import of ``drillstring_common.ros``.
It checks what a Jazzy node would see (``rt/`` names, type names, XCDR1, QoS), plays a
lockstep peer, injects bad input, and kills the controller.
"""


import math
import signal
import subprocess
import sys
import time

import pytest
from cyclonedds._clayer import ddspy_take, ddspy_write
from cyclonedds.builtin import (
    BuiltinDataReader,
    BuiltinTopicDcpsPublication,
    BuiltinTopicDcpsSubscription,
)
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration
from dds_peer import (
    ANY,
    FLOAT64_HASH,
    INFINITE,
    JOINT_STATE_HASH,
    NS,
    RAW_LOOPBACK,
    RawClock,
    RawDiagnostics,
    RawFloat64,
    RawHeader,
    RawJointState,
    RawTime,
    raw_qos,
)

pytestmark = [pytest.mark.dds, pytest.mark.timeout(90)]

def t_ns(stamp: RawTime) -> int:
    return stamp.sec * NS + stamp.nanosec


class Raw:
    """The test's participant on its own domain id, with readers and writers made on demand."""

    def __init__(self, domain_id: int) -> None:
        self.domain_id = domain_id
        self.domain = Domain(domain_id, RAW_LOOPBACK)
        self.dp = DomainParticipant(domain_id)
        self.publications = BuiltinDataReader(self.dp, BuiltinTopicDcpsPublication)
        self.subscriptions = BuiltinDataReader(self.dp, BuiltinTopicDcpsSubscription)
        self._topics: dict[str, Topic] = {}

    def topic(self, name: str, cls) -> Topic:
        if name not in self._topics:
            self._topics[name] = Topic(self.dp, name, cls)
        return self._topics[name]

    def reader(self, name: str, cls, q: Qos | None = None) -> DataReader:
        return DataReader(self.dp, self.topic(name, cls), q or raw_qos(keep_all=True))

    def writer(self, name: str, cls, q: Qos | None = None) -> DataWriter:
        return DataWriter(self.dp, self.topic(name, cls), q or raw_qos())


@pytest.fixture(scope="module")
def rawdds(helpers):
    return Raw(helpers.new_domain())


def valid(samples) -> list:
    return [s for s in samples if hasattr(s, "header") or hasattr(s, "data")
            or hasattr(s, "clock")]


def diag_values(d: RawDiagnostics) -> dict[str, str]:
    (status,) = d.status
    return {kv.key: kv.value for kv in status.values}


class Collector:
    """Takes whatever the readers have, into lists."""

    def __init__(self, **readers) -> None:
        self.readers = readers
        self.got: dict[str, list] = {k: [] for k in readers}

    def poll(self) -> None:
        for k, r in self.readers.items():
            self.got[k].extend(valid(r.take(N=1000)))

    def until(self, predicate, timeout: float, what: str):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.poll()
            value = predicate(self.got)
            if value:
                return value
            time.sleep(0.02)
        raise AssertionError(f"timed out after {timeout} s waiting for {what}; "
                             f"got {[(k, len(v)) for k, v in self.got.items()]}")


def find(reader: BuiltinDataReader, topic: str) -> list:
    return [e for e in reader.read(N=10_000) if e.topic_name == topic]


# --- (5) names, types, XCDR1 and QoS of the plant's own topics -------------------------------


def test_plant_topics_seen_by_an_independent_raw_endpoint(rawdds, nodes, h):
    raw = rawdds
    js = raw.reader("rt/drillstring/joint_states", RawJointState)
    tv = raw.reader("rt/drillstring/table_velocity", RawFloat64)
    bv = raw.reader("rt/drillstring/bit_velocity", RawFloat64)
    clk = raw.reader("rt/clock", RawClock, raw_qos(depth=1, reliable=False))
    diag = raw.reader("rt/diagnostics", RawDiagnostics)
    plant = nodes(raw.domain_id, "plant", "drillstring_sim.nodes.plant", "--time-mode", "sim",
                  "--rate", "1", "--wait-subscribers", "1", "--diagnostics-period", "0.2",
                  "--ros-args", "--params-file", h.paper)
    cmd = raw.writer("rt/drillstring/table_torque", RawFloat64)
    h.wait_for(lambda: cmd.get_publication_matched_status().current_count, 20, "plant reader")
    time.sleep(0.3)
    cmd.write(RawFloat64(1234.5))
    c = Collector(js=js, diag=diag)
    c.until(lambda g: any(m.effort[0] == 1234.5 for m in g["js"]), 20, "the command applied")

    # raw bytes: classic CDR little endian, decodable by the test's own types
    for reader, cls in ((tv, RawFloat64), (bv, RawFloat64), (js, RawJointState), (clk, RawClock)):
        data = h.wait_for(lambda r=reader: [d for d, i in ddspy_take(r._ref, ANY, 100)
                                            if i.valid_data], 5, "raw samples")
        assert all(d[:4] == b"\x00\x01\x00\x00" for d in data)
        cls.deserialize(data[-1])
    m = c.got["js"][-1]
    assert m.name == ["rotary_table", "drill_pipe", "drill_collar", "bit"]
    assert len(m.position) == len(m.velocity) == len(m.effort) == 4
    assert m.effort[1] == m.effort[2] == 0.0 and m.header.frame_id == ""
    stamps = [t_ns(s.header.stamp) for s in c.got["js"]]
    assert all(s % 10_000_000 == 0 for s in stamps)  # exact multiples of the 10 ms period
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
    d = c.until(lambda g: g["diag"], 5, "diagnostics")[-1]
    v = diag_values(d)
    assert d.status[0].name == "drillstring_plant: plant"
    assert v["watchdog"] == "ok" and v["mode"] in ("stick", "slip") and v["time_mode"] == "sim"

    # the writers as a Jazzy node sees them
    expect = {
        "rt/drillstring/joint_states": ("sensor_msgs::msg::dds_::JointState_", JOINT_STATE_HASH),
        "rt/drillstring/table_velocity": ("std_msgs::msg::dds_::Float64_", FLOAT64_HASH),
        "rt/drillstring/bit_velocity": ("std_msgs::msg::dds_::Float64_", FLOAT64_HASH),
    }
    for topic, (type_name, hash_) in expect.items():
        (pub,) = find(raw.publications, topic)
        assert pub.type_name == type_name
        q = pub.qos
        assert q[Policy.Reliability] == Policy.Reliability.Reliable(max_blocking_time=INFINITE)
        assert q[Policy.History] == Policy.History.KeepLast(10)
        assert q[Policy.Durability] == Policy.Durability.Volatile
        assert q[Policy.DataRepresentation] == Policy.DataRepresentation(
            use_cdrv0_representation=True, use_xcdrv2_representation=False)
        assert q[Policy.Userdata] == Policy.Userdata(f"typehash={hash_};".encode())
    (clock_pub,) = find(raw.publications, "rt/clock")
    assert clock_pub.type_name == "rosgraph_msgs::msg::dds_::Clock_"
    assert clock_pub.qos[Policy.Reliability] == Policy.Reliability.BestEffort
    assert clock_pub.qos[Policy.History] == Policy.History.KeepLast(1)
    (diag_pub,) = find(raw.publications, "rt/diagnostics")
    assert diag_pub.type_name == "diagnostic_msgs::msg::dds_::DiagnosticArray_"
    # and its readers
    # WOB takes latched and volatile publishers alike: a TRANSIENT_LOCAL reader (the value
    # latched before the plant joined) and a VOLATILE one (`ros2 topic pub`'s default)
    wob_subs = find(raw.subscriptions, "rt/drillstring/wob")
    assert sorted(str(w.qos[Policy.Durability]) for w in wob_subs) == sorted(
        [str(Policy.Durability.TransientLocal), str(Policy.Durability.Volatile)])
    for wob_sub in wob_subs:
        assert wob_sub.type_name == "std_msgs::msg::dds_::Float64_"
        assert wob_sub.qos[Policy.History] == Policy.History.KeepLast(1)
        assert wob_sub.qos[Policy.Reliability] == Policy.Reliability.Reliable(
            max_blocking_time=INFINITE)
    (tq_sub,) = find(raw.subscriptions, "rt/drillstring/table_torque")
    assert tq_sub.qos[Policy.History] == Policy.History.KeepLast(10)
    assert tq_sub.qos[Policy.DataRepresentation] == Policy.DataRepresentation(
        use_cdrv0_representation=True, use_xcdrv2_representation=False)
    assert plant.stop() == 0, plant.output()


# --- (2) a WOB step through drillstring-wob, lockstep with this test as the peer -------------


def slip_torque(speed: float, wob: float) -> float:
    """Karnopp-Stribeck slip torque with the paper's values, written out independently."""
    mu = 0.45 + (0.8 - 0.45) * math.exp(-0.9 * abs(speed))
    return math.copysign(mu * wob * 0.15, speed)


def test_wob_step_on_the_topic_changes_bit_friction_from_the_next_step(rawdds, nodes, h):
    raw = rawdds
    js = raw.reader("rt/drillstring/joint_states", RawJointState)
    ack = raw.writer("rt/drillstring/lockstep/ack", RawHeader)
    ros = ["--ros-args", "--params-file", h.paper, "-p", "physics_step:=0.01"]
    nodes(raw.domain_id, "controller", "drillstring_control.nodes.controller",
          "--ros-args", "--params-file", h.paper, "-p", "t_on:=0.0")
    plant = nodes(raw.domain_id, "plant", "drillstring_sim.nodes.plant", "--time-mode",
                  "lockstep", "--lockstep-peers", "1", "--wait-subscribers", "2",
                  "--lockstep-timeout", "30", "--duration", "7.2", *ros)
    h.wait_for(lambda: ack.get_publication_matched_status().current_count, 20, "ack reader")
    k_step = 700  # t = 7.00 s: the bit is slipping steadily (PD on from 0)
    samples: dict[int, RawJointState] = {}
    deadline = time.monotonic() + 60
    while len(samples) < 721 and time.monotonic() < deadline:
        for m in valid(js.take(N=100)):
            k = t_ns(m.header.stamp) // 10_000_000
            samples[k] = m
            if k == k_step:  # the plant waits at t_k while the value is delivered
                cp = subprocess.run(
                    [sys.executable, "-m", "drillstring_sim.nodes.wob", "20kN", "--timeout", "20"],
                    env=h.node_env(raw.domain_id), capture_output=True, text=True, timeout=40,
                    check=False)
                assert cp.returncode == 0, cp.stderr
                assert "delivered" in cp.stdout
            ack.write(RawHeader(stamp=m.header.stamp, frame_id="test_peer"))
        time.sleep(0.0005)
    assert sorted(samples) == list(range(721)), plant.output()
    for k in range(k_step - 20, 721):
        m = samples[k]
        w = m.velocity[-1]
        assert abs(w) > 1.0, f"bit not slipping at k = {k}"
        wob = 30e3 if k <= k_step else 20e3
        assert m.effort[-1] == pytest.approx(slip_torque(w, wob), rel=1e-12), k
    assert plant.proc.wait(timeout=20) == 0, plant.output()


# --- (3) controller killed mid-run: watchdog, safe torque, recovery --------------------------


def test_controller_kill_trips_the_watchdog_and_restart_recovers(rawdds, nodes, h):
    raw = rawdds
    c = Collector(js=raw.reader("rt/drillstring/joint_states", RawJointState),
                  diag=raw.reader("rt/diagnostics", RawDiagnostics))
    ros = ["--ros-args", "--params-file", h.paper, "-p", "t_on:=.inf"]  # constant u0 = 3450
    ctl = nodes(raw.domain_id, "controller", "drillstring_control.nodes.controller", *ros)
    plant = nodes(raw.domain_id, "plant", "drillstring_sim.nodes.plant", "--time-mode", "wall",
                  "--wait-subscribers", "2", "--diagnostics-period", "0.1",
                  "--ros-args", "--params-file", h.paper, "-p", "safe_torque:=-25.0")
    c.until(lambda g: sum(m.effort[0] == 3450.0 for m in g["js"]) > 50, 20, "loop running")
    ctl.kill()  # SIGKILL: no goodbye
    t_kill = time.monotonic()
    c.until(lambda g: any(diag_values(d)["watchdog"] == "tripped" for d in g["diag"]), 5,
            "watchdog tripped")
    assert time.monotonic() - t_kill > 0.3  # not before the 0.5 s timeout (minus latencies)
    tripped = next(d for d in c.got["diag"] if diag_values(d)["watchdog"] == "tripped")
    assert tripped.status[0].level == 1 and diag_values(tripped)["torque_applied"] == "-25.0"
    c.until(lambda g: g["js"][-1].effort[0] == -25.0, 2, "safe torque on the table")
    n_before = len(c.got["js"])
    nodes(raw.domain_id, "controller2", "drillstring_control.nodes.controller", *ros)
    c.until(lambda g: g["js"][-1].effort[0] == 3450.0 and len(g["js"]) > n_before + 20, 20,
            "the loop re-established")
    d = c.until(lambda g: [d for d in g["diag"][-5:] if diag_values(d)["watchdog"] == "ok"], 5,
                "watchdog ok again")[-1]
    v = diag_values(d)
    assert v["watchdog_trips"] == "1" and d.status[0].level == 0
    stamps = [t_ns(m.header.stamp) for m in c.got["js"]]
    assert stamps == sorted(stamps)  # the plant never stopped or restarted
    assert plant.proc.poll() is None
    assert plant.stop() == 0, plant.output()


# --- (4) bad messages from an independent writer ---------------------------------------------


def test_bad_messages_are_counted_and_ignored(rawdds, nodes, h):
    raw = rawdds
    c = Collector(js=raw.reader("rt/drillstring/joint_states", RawJointState),
                  diag=raw.reader("rt/diagnostics", RawDiagnostics))
    plant = nodes(raw.domain_id, "plant", "drillstring_sim.nodes.plant", "--time-mode", "wall",
                  "--wait-subscribers", "1", "--diagnostics-period", "0.1",
                  "--ros-args", "--params-file", h.paper, "-p", "watchdog_timeout:=100.0")
    tq = raw.writer("rt/drillstring/table_torque", RawFloat64)
    wob = raw.writer("rt/drillstring/wob", RawFloat64, raw_qos(depth=1, transient_local=True))
    for w in (tq, wob):
        h.wait_for(lambda w=w: w.get_publication_matched_status().current_count, 20, "match")
    time.sleep(0.3)
    tq.write(RawFloat64(1234.0))
    wob.write(RawFloat64(25e3))
    c.until(lambda g: g["js"] and g["js"][-1].effort[0] == 1234.0, 5, "valid command applied")
    for bad in (math.nan, math.inf, 2e6):
        tq.write(RawFloat64(bad))
    for bad in (-5.0, math.nan):  # depth 1: one at a time, or the second replaces the first
        wob.write(RawFloat64(bad))
        wob.wait_for_acks(duration(seconds=2))
    assert ddspy_write(tq._ref, bytes.fromhex("00070000") + bytes(8)) == 0  # XCDR2: undecodable
    tq.wait_for_acks(duration(seconds=2))
    wob.wait_for_acks(duration(seconds=2))

    def counted(g):
        for d in reversed(g["diag"]):
            v = diag_values(d)
            # the undecodable sample is dropped when its dispatch comes, which can be after a
            # status showing the rejections: wait for the status that shows all three
            if (v["rejected_torque"] == "3" and v["rejected_wob"] == "2"
                    and int(v["dropped_samples"]) >= 1):
                return v
        return None

    v = c.until(counted, 5, "rejections on /diagnostics")
    assert v["torque_commanded"] == "1234.0" and v["torque_applied"] == "1234.0"
    assert v["wob"] == "25000.0" and int(v["dropped_samples"]) >= 1
    assert v["watchdog"] == "ok" and v["commands"] == "1"
    n = len(c.got["js"])
    c.until(lambda g: len(g["js"]) > n + 20, 5, "the plant still publishing")
    assert all(m.effort[0] == 1234.0 for m in c.got["js"][-20:])
    assert plant.stop(signal.SIGINT) == 0, plant.output()  # Ctrl-C is a clean stop
    assert "rejected torque" in plant.output()


def test_wob_tool_without_a_subscriber_exits_1(rawdds, h):
    cp = subprocess.run([sys.executable, "-m", "drillstring_sim.nodes.wob", "20kN", "--timeout",
                         "0.5", "--namespace", "/nobody_here"], env=h.node_env(rawdds.domain_id),
                        capture_output=True, text=True, timeout=30, check=False)
    assert cp.returncode == 1 and "no subscriber on /nobody_here/wob" in cp.stderr
