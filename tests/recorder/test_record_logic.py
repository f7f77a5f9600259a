"""The recorder's time logic and the replay's QoS/remap rules, with explicit times (no DDS).

Times: ``src`` is the sender's DDS source timestamp (wall ns), ``mono`` the recorder's
monotonic receive time (s). A lockstep step k: the plant sends /clock = t_k, then sample k;
the controller then sends the command for k; only then does the plant send /clock = t_k+1.
"""

from __future__ import annotations

import struct

import pytest

from drillstring_common.errors import ParameterError
from drillstring_common.ros import msgs
from drillstring_common.ros.qos import CLOCK, DEFAULT, LATCHED, QosProfile, lossless
from drillstring_sim.bag.qos_yaml import OfferedQos
from drillstring_sim.nodes.recorder import Sequencer, resolve_topics, stamp_of
from drillstring_sim.nodes.replay import merge_offers, parse_remaps, remap

TYPES = {
    "/clock": "rosgraph_msgs/msg/Clock",
    "/drillstring/joint_states": "sensor_msgs/msg/JointState",
    "/drillstring/table_torque": "std_msgs/msg/Float64",
    "/drillstring/wob": "std_msgs/msg/Float64",
}
MS = 1_000_000


def clock(t_ns: int) -> bytes:
    return msgs.encode(msgs.Clock(clock=msgs.stamp_from_ns(t_ns)))


def js(t_ns: int) -> bytes:
    return msgs.encode(msgs.JointState(header=msgs.Header(stamp=msgs.stamp_from_ns(t_ns))))


def f64(x: float) -> bytes:
    return msgs.encode(msgs.Float64(data=x))


def test_stamp_of_reads_header_and_clock_stamps_in_both_byte_orders():
    assert stamp_of(TYPES["/clock"], clock(3 * 10**9 + 7)) == 3 * 10**9 + 7
    assert stamp_of(TYPES["/drillstring/joint_states"], js(12_345)) == 12_345
    big = b"\x00\x00\x00\x00" + struct.pack(">iI", 2, 5)
    assert stamp_of("rosgraph_msgs/msg/Clock", big) == 2 * 10**9 + 5
    assert stamp_of("std_msgs/msg/Float64", f64(1.0)) is None  # no header
    negative = b"\x00\x01\x00\x00" + struct.pack("<iI", -1, 0)
    assert stamp_of("rosgraph_msgs/msg/Clock", negative) is None
    assert stamp_of("rosgraph_msgs/msg/Clock", b"\x00\x01\x00\x00") is None  # truncated


def test_lockstep_commands_get_the_sample_time_whatever_the_take_order():
    seq = Sequencer(TYPES, mode="sim")
    # taken in a bad order: the command for sample 0 after /clock = t_1, a /clock last
    arrivals = [
        ("/drillstring/joint_states", js(0), 101),
        ("/clock", clock(1 * MS), 200),
        ("/drillstring/table_torque", f64(-0.0), 150),  # command for sample 0
        ("/drillstring/joint_states", js(1 * MS), 201),
        ("/clock", clock(0), 100),
        ("/drillstring/table_torque", f64(-1.0), 250),  # command for sample 1
        ("/clock", clock(2 * MS), 300),
    ]
    for i, (topic, data, src) in enumerate(arrivals):
        seq.add(topic, data, src, 10_000 + i, mono=1.0)
    out = seq.release(now_mono=1.0)
    logs = [(t, log) for t, _, log, _ in out]
    assert logs == [
        ("/clock", 0),
        ("/drillstring/joint_states", 0),
        ("/drillstring/table_torque", 0),
        ("/clock", 1 * MS),
        ("/drillstring/joint_states", 1 * MS),
        ("/drillstring/table_torque", 1 * MS),
        ("/clock", 2 * MS),
    ]
    # publish time: header stamp, clock value, else the log time
    assert [p for _, _, _, p in out] == [0, 0, 0, MS, MS, MS, 2 * MS]


def test_messages_after_the_newest_clock_wait_for_the_next_or_for_the_hold():
    seq = Sequencer(TYPES, mode="sim", hold_s=0.1)
    seq.add("/clock", clock(5 * MS), 100, 0, mono=0.0)
    seq.add("/drillstring/table_torque", f64(1.0), 110, 0, mono=0.01)
    assert [t for t, *_ in seq.release(now_mono=0.02)] == ["/clock"]
    assert seq.pending == 1  # a /clock sent before it might still be on its way
    out = seq.release(now_mono=0.2)  # no /clock for 0.1 s: released with the current time
    assert [(t, log) for t, _, log, _ in out] == [("/drillstring/table_torque", 5 * MS)]


def test_sim_time_is_zero_before_the_first_clock():
    seq = Sequencer(TYPES, mode="sim", hold_s=0.1)
    seq.add("/drillstring/wob", f64(5e4), 50, 0, mono=0.0)
    assert seq.release(now_mono=0.05) == []
    seq.add("/clock", clock(7 * MS), 60, 0, mono=0.06)
    out = seq.release(now_mono=0.07)
    assert [(t, log) for t, _, log, _ in out] == [("/drillstring/wob", 0), ("/clock", 7 * MS)]


def test_auto_chooses_sim_on_a_clock_and_wall_after_the_wait():
    sim = Sequencer(TYPES, mode="auto", clock_wait_s=2.0)
    sim.add("/drillstring/wob", f64(1.0), 10, 111, mono=0.0)
    assert sim.release(now_mono=1.0) == [] and sim.chosen is None
    sim.add("/clock", clock(MS), 20, 112, mono=1.5)
    assert [log for _, _, log, _ in sim.release(now_mono=1.5)] == [0, MS]
    assert sim.chosen == "sim"

    # latched setpoints come long before the plant's first /clock: no wait started by them
    late = Sequencer(TYPES, mode="auto", clock_wait_s=2.0, latched=frozenset({"/drillstring/wob"}))
    late.add("/drillstring/wob", f64(1.0), 10, 111, mono=0.0)
    assert late.release(now_mono=10.0) == [] and late.chosen is None
    late.add("/clock", clock(MS), 20, 112, mono=10.5)
    assert [log for _, _, log, _ in late.release(now_mono=10.5)] == [0, MS]

    wall = Sequencer(TYPES, mode="auto", clock_wait_s=2.0)
    wall.add("/drillstring/wob", f64(1.0), 10, 111_000, mono=0.0)
    assert wall.release(now_mono=1.9) == []
    out = wall.release(now_mono=2.0)
    assert wall.chosen == "wall" and [(log, pub) for _, _, log, pub in out] == [(111_000,) * 2]
    wall.add("/clock", clock(MS), 20, 222_000, mono=2.5)  # too late: stays wall
    assert [log for _, _, log, _ in wall.release(now_mono=2.5)] == [222_000]


def test_final_release_flushes_everything():
    seq = Sequencer(TYPES, mode="auto")
    seq.add("/drillstring/wob", f64(1.0), 10, 111, mono=0.0)
    assert len(seq.release(now_mono=0.0, final=True)) == 1 and seq.chosen == "wall"


def test_bad_clock_mode_is_rejected():
    with pytest.raises(ParameterError, match="clock mode"):
        Sequencer(TYPES, mode="rtc")  # type: ignore[arg-type]


def test_recorder_qos_matches_the_offer_and_keeps_all():
    assert lossless(DEFAULT) == QosProfile("keep_all", 10, "reliable", "volatile")
    assert lossless(LATCHED) == QosProfile("keep_all", 1, "reliable", "transient_local")
    assert lossless(CLOCK).reliability == "best_effort"  # matches best-effort /clock


def test_resolve_topics_defaults_and_subsets():
    every = dict(resolve_topics("/rig2", None))
    assert "/rig2/joint_states" in every and "/clock" in every and "/diagnostics" in every
    sub = resolve_topics("/rig2", ["joint_states", "/clock"])
    assert [n for n, _ in sub] == ["/rig2/joint_states", "/clock"]
    with pytest.raises(ParameterError, match="not a rig topic"):
        resolve_topics("/rig2", ["/drillstring/joint_states"])


def test_replay_merges_offers_like_rosbag2():
    rel = OfferedQos.from_profile(LATCHED)
    best = OfferedQos.from_profile(QosProfile("keep_last", 5, "best_effort", "volatile"))
    assert merge_offers([rel]) == LATCHED
    assert merge_offers([rel, best]) == QosProfile("keep_last", 1, "best_effort", "volatile")
    assert merge_offers([]) == DEFAULT


def test_remaps():
    rules = parse_remaps(["/drillstring:=/rig2"])
    assert remap("/drillstring/joint_states", rules) == "/rig2/joint_states"
    assert remap("/drillstring", rules) == "/rig2"
    assert remap("/drillstring_x/a", rules) == "/drillstring_x/a"  # whole segments only
    assert remap("/clock", rules) == "/clock"
    assert remap("/a", parse_remaps(["/:=/sim"])) == "/sim/a"
    with pytest.raises(ParameterError, match="/from:=/to"):
        parse_remaps(["drillstring=rig2"])
