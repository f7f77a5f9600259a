"""drillstring-replay against an independent raw Cyclone DDS subscriber in this process.

The subscriber uses its own IdlStruct types, QoS and loopback configuration and does not
import ``drillstring_common.ros``. It timestamps each sample in a listener (Cyclone's receive
thread) with ``time.monotonic()``. Checked: counts and values; the QoS each replay writer
offers (from DCPSPublication) equals the recorded one; timing.

Timing tolerance: with receive times r_i and recorded log times l_i, the schedule error is
e_i = (r_i - (l_i - l_0) / rate) - median over j of the same, and the inter-message error is
the difference of consecutive receive intervals from (l_i+1 - l_i) / rate. At rate 1 and at
rate 10: p95 |e| < 5 ms and max |e| < 20 ms; p95 of the interval error < 5 ms.
"""


import re
import statistics
import subprocess
import sys

import numpy as np
import pytest
from cyclonedds.core import Policy
from cyclonedds.internal import InvalidSample
from raw_dds import RawClock, RawFloat64, RawJointState, Receiver, raw_qos, wait_count
from rec_helpers import child_env
from rosbags.typesys import Stores, get_typestore

from drillstring_common.ros.qos import DEFAULT, LATCHED
from drillstring_sim.bag.writer import BagWriter

pytestmark = [pytest.mark.dds, pytest.mark.timeout(90)]

MS = 1_000_000
T0 = 1_000 * 10**9  # the bag starts at 1000 s of sim time
N_VEL = 200


def vel_log(i: int) -> int:
    """Irregular log times: steps of 10 ms plus 0/3/6 ms, so intervals of 13, 13, 4 ms."""
    return T0 + i * 10 * MS + (i % 3) * 3 * MS


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    """A bag written with independent CDR (rosbags): velocities, joint states, latched WOB."""
    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    path = tmp_path_factory.mktemp("replay") / "in.mcap"
    with BagWriter(path) as w:
        w.add_topic("/drillstring/table_velocity", "std_msgs/msg/Float64", DEFAULT)
        w.add_topic("/drillstring/joint_states", "sensor_msgs/msg/JointState", DEFAULT)
        w.add_topic("/drillstring/wob", "std_msgs/msg/Float64", LATCHED)
        f64 = "std_msgs/msg/Float64"
        w.write("/drillstring/wob", bytes(store.serialize_cdr(T[f64](data=5e4), f64)), T0)
        for i in range(N_VEL):
            if i % 5 == 0:
                t = vel_log(i)
                stamp = T["builtin_interfaces/msg/Time"](sec=t // 10**9, nanosec=t % 10**9)
                js = T["sensor_msgs/msg/JointState"](
                    header=T["std_msgs/msg/Header"](stamp=stamp, frame_id=""),
                    name=["rotary_table", "bit"], position=np.array([float(i), 0.0]),
                    velocity=np.array([1.0, 2.0]), effort=np.array([3.0, 4.0]))
                cdr = store.serialize_cdr(js, "sensor_msgs/msg/JointState")
                w.write("/drillstring/joint_states", bytes(cdr), t, t)
            w.write("/drillstring/table_velocity",
                    bytes(store.serialize_cdr(T[f64](data=float(i)), f64)), vel_log(i))
    return path


def replay(bag, *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    done = subprocess.run(
        [sys.executable, "-m", "drillstring_sim.nodes.replay", str(bag), "--delay", "1.0", *args],
        check=False, capture_output=True, text=True, env=child_env(), timeout=timeout,
    )
    assert done.returncode == 0, done.stderr
    return done


@pytest.mark.parametrize("rate", [1.0, 10.0])
def test_replay_counts_values_qos_and_timing(raw, bag, rate):
    ns = f"/rate{int(rate)}"
    vel = Receiver(raw, f"rt{ns}/table_velocity", RawFloat64, raw_qos(keep_all=True))
    js = Receiver(raw, f"rt{ns}/joint_states", RawJointState, raw_qos(keep_all=True))
    wob = Receiver(raw, f"rt{ns}/wob", RawFloat64, raw_qos(keep_all=True, transient_local=True))
    done = replay(bag, "--rate", str(rate), "--remap", f"/drillstring:={ns}")
    wait_count(vel, N_VEL)
    assert [s.data for s in vel.samples()] == [float(i) for i in range(N_VEL)]
    got_js = js.samples()
    assert [s.position for s in got_js] == [[float(i), 0.0] for i in range(0, N_VEL, 5)]
    assert all(s.name == ["rotary_table", "bit"] and s.effort == [3.0, 4.0] for s in got_js)
    stamps = [s.header.stamp.sec * 10**9 + s.header.stamp.nanosec for s in got_js]
    assert stamps == [vel_log(i) for i in range(0, N_VEL, 5)]
    assert [s.data for s in wob.samples()] == [5e4]
    assert "published 241 messages" in done.stderr

    # the QoS the replay's writers offered, as discovery reported them
    # (the replay has exited: its publications are disposed, read() still has their data;
    # data-less samples of other endpoints that went away are skipped)
    pubs = {p.topic_name: p.qos for p in raw.publications.read(N=10_000)
            if not isinstance(p, InvalidSample)
            and (p.topic_name or "").startswith(f"rt{ns}/")}  # key-only: no name
    latched, vq = pubs[f"rt{ns}/wob"], pubs[f"rt{ns}/table_velocity"]
    assert latched[Policy.Durability] == Policy.Durability.TransientLocal
    assert latched[Policy.History] == Policy.History.KeepLast(1)
    assert isinstance(latched[Policy.Reliability], Policy.Reliability.Reliable)
    assert vq[Policy.Durability] == Policy.Durability.Volatile
    assert vq[Policy.History] == Policy.History.KeepLast(10)
    assert isinstance(vq[Policy.Reliability], Policy.Reliability.Reliable)
    assert vq[Policy.DataRepresentation].use_cdrv0_representation

    # timing, against the recorded log times
    r = vel.times()
    expected = (np.array([vel_log(i) for i in range(N_VEL)]) - vel_log(0)) / 1e9 / rate
    offset = statistics.median(r - expected)
    err = np.abs(r - expected - offset)
    d_err = np.abs(np.diff(r) - np.diff(expected))
    p95, worst, p95_d = np.percentile(err, 95), err.max(), np.percentile(d_err, 95)
    print(f"rate {rate}: p95 |e| {p95 * 1e3:.3f} ms, max {worst * 1e3:.3f} ms, "
          f"p95 interval error {p95_d * 1e3:.3f} ms")
    assert p95 < 5e-3 and worst < 20e-3 and p95_d < 5e-3


def test_replay_window_clock_and_topic_filter(raw, bag):
    ns = "/window"
    vel = Receiver(raw, f"rt{ns}/table_velocity", RawFloat64, raw_qos(keep_all=True))
    js = Receiver(raw, f"rt{ns}/joint_states", RawJointState, raw_qos(keep_all=True))
    wob = Receiver(raw, f"rt{ns}/wob", RawFloat64, raw_qos(keep_all=True, transient_local=True))
    clock = Receiver(raw, "rt/clock", RawClock, raw_qos(keep_all=True, reliable=False))
    replay(bag, "--clock", "--start", "0.5", "--duration", "0.5", "--rate", "2",
           "--topics", "/drillstring/table_velocity", "/drillstring/wob",
           "--remap", f"/drillstring:={ns}")
    window = [i for i in range(N_VEL) if T0 + 500 * MS <= vel_log(i) <= T0 + 1000 * MS]
    wait_count(vel, len(window))
    assert [s.data for s in vel.samples()] == [float(i) for i in window]
    assert js.samples() == []  # not selected
    # the latched WOB (recorded at the bag's start) is the window's initial state
    assert [s.data for s in wob.samples()] == [5e4]
    clocks = [c.clock.sec * 10**9 + c.clock.nanosec for c in clock.samples()]
    # one /clock per log time, = the log time; the window start first (for the WOB)
    assert clocks == [T0 + 500 * MS] + [vel_log(i) for i in window]


def test_replay_bad_input_is_exit_2(tmp_path, bag):
    for args in ([str(tmp_path / "missing.mcap")], [str(bag), "--rate", "0"],
                 [str(bag), "--topics", "/nope"], [str(bag), "--remap", "a=b"]):
        done = subprocess.run([sys.executable, "-m", "drillstring_sim.nodes.replay", *args],
                              check=False, capture_output=True, text=True, env=child_env(), timeout=30)
        assert done.returncode == 2, args
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("drillstring-replay: error: "), lines


def test_replay_bar_on_a_terminal_only_and_quiet_prints_nothing(bag):
    from pty_run import run_on_pty, screen

    opts = ["--delay", "0.2", "--rate", "2", "--remap", "/drillstring:=/bar"]
    argv = [sys.executable, "-m", "drillstring_sim.nodes.replay", str(bag), *opts]
    rc, raw = run_on_pty(argv, env=child_env(), timeout=60)  # 2 s of log time, played in 1 s
    assert rc == 0, raw
    assert re.search(r"replay in\.mcap:\s+\d+%\|.*\| t = [\d.]+/1\.99\d* s \[", raw), raw
    report = replay(bag, *opts).stderr
    assert "\r" not in report and report.startswith("drillstring-replay: published 241 ")
    late = re.compile(r"mean [\d.]+ ms, max [\d.]+ ms")  # lateness differs run to run
    # the same report, the bar erased
    assert [late.sub("", x) for x in screen(raw)] == late.sub("", report).splitlines()
    rc, raw = run_on_pty([*argv, "-q"], env=child_env(), timeout=60)
    assert (rc, raw) == (0, "")
    assert replay(bag, *opts, "-q").stderr == ""
