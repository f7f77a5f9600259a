"""The live view's logic without any network or DDS: outboxes, rate limits, operator
commands, the Foxglove bridge core and the console core (severity index included)."""

import json
import math
import re
import struct

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from drillstring_common.errors import ParameterError
from drillstring_common.ros import msgs, topics, typesupport
from drillstring_common.timebase import NS_PER_S
from drillstring_sim import metrics
from drillstring_sim.nodes._console_core import COLUMNS, ConsoleCore, VdRequests
from drillstring_sim.nodes._foxglove_core import BridgeCore, TimeSource, bridge_channels
from drillstring_sim.nodes._operator import RateLimit, operator_command
from drillstring_sim.nodes._outbox import Outbox, Outboxes
from drillstring_sim.result import SimResult

NS = NS_PER_S

# --- bounded outboxes ---------------------------------------------------------------------------


def test_outbox_keeps_the_newest_and_counts_what_it_dropped():
    box = Outbox(3)
    accepted = [box.put(i) for i in range(10)]
    assert accepted == [True] * 3 + [False] * 7
    assert (box.queued, box.dropped, len(box)) == (10, 7, 3)
    assert [box.take() for _ in range(4)] == [7, 8, 9, None]
    assert box.sent == 3


def test_a_stalled_client_loses_only_its_own_updates():
    boxes = Outboxes(capacity=4)
    boxes.add("reader")
    boxes.add("stalled")
    for i in range(100):
        boxes.broadcast(i)
        assert boxes["reader"].take() == i  # the reader keeps up: gets every update
    assert boxes["reader"].dropped == 0
    assert boxes["stalled"].dropped == 96
    assert [boxes["stalled"].take() for _ in range(4)] == [96, 97, 98, 99]
    boxes.remove("stalled")
    boxes.remove("stalled")  # idempotent
    assert boxes.dropped_total == 96  # a client that left still counts
    values = dict(boxes.diagnostic_values())
    assert values["clients"] == "1" and values["dropped_updates"] == "96"
    assert values["client reader: dropped"] == "0"
    assert values["clients_connected_total"] == "2"


def test_twenty_clients_each_get_every_update_while_memory_stays_bounded():
    boxes = Outboxes(capacity=8)
    for c in range(20):
        boxes.add(c)
    for i in range(1000):
        boxes.broadcast(i)
    assert all(len(boxes[c]) == 8 for c in boxes)  # bounded: 8 per client, not 1000
    assert boxes.dropped_total == 20 * 992


@pytest.mark.parametrize("capacity", [0, -1, 1.5, True, "4"])
def test_outbox_capacity_is_checked(capacity):
    with pytest.raises(ParameterError, match="capacity"):
        Outbox(capacity)


def test_a_client_cannot_have_two_outboxes():
    boxes = Outboxes(2)
    boxes.add(1)
    with pytest.raises(ParameterError, match="already"):
        boxes.add(1)


# --- rate limit -----------------------------------------------------------------------------------


def test_rate_limit_allows_a_burst_then_the_sustained_rate():
    lim = RateLimit(rate=10.0, burst=5)
    # 5 at once, then nothing more at t = 0
    assert [lim.allow(0.0) for _ in range(7)] == [True] * 5 + [False] * 2
    # 0.35 s later 3.5 tokens came back: 3 allowed
    assert [lim.allow(0.35) for _ in range(4)] == [True, True, True, False]
    assert lim.refused == 3
    # a flood of 1000 messages in 1 s gets burst + rate*1 s through (5 left + 10)
    lim2 = RateLimit(rate=10.0, burst=5)
    allowed = sum(lim2.allow(i / 1000) for i in range(1000))
    assert allowed == 5 + 9  # refill 10/s over 0.999 s: 9 whole tokens


# --- operator commands ----------------------------------------------------------------------------


@pytest.mark.parametrize("value, rule", [
    (math.nan, "finite"), (math.inf, "finite"), (-1.0, ">= 0"), (-1e-9, ">= 0"),
    ("20000", "real number"), ("20kN", "real number"), (True, "real number"),
    (None, "real number"), ([20000], "real number"),
])
def test_invalid_wob_is_refused_naming_value_and_rule(value, rule):
    with pytest.raises(ParameterError, match=rule) as exc:
        operator_command("wob", value)
    assert "WOB" in str(exc.value)


@given(st.floats(allow_nan=True, allow_infinity=True))
def test_wob_accepted_exactly_when_finite_and_not_negative(x):
    ok = math.isfinite(x) and x >= 0
    if ok:
        assert operator_command("wob", x).value == x
    else:
        with pytest.raises(ParameterError):
            operator_command("wob", x)


@pytest.mark.parametrize("value", [1, 0, "true", None, 1.0])
def test_enable_must_be_a_boolean(value):
    with pytest.raises(ParameterError, match="true or false"):
        operator_command("enable", value)


def test_unknown_command_kind_is_refused():
    with pytest.raises(ParameterError, match="one of"):
        operator_command("torque", 1.0)


# --- Foxglove bridge core -------------------------------------------------------------------------


def cdr_float64(x: float) -> bytes:
    # independent of msgs.encode: classic CDR LE header, then the double at offset 4
    return b"\x00\x01\x00\x00" + struct.pack("<d", x)


def test_bridge_has_one_channel_per_rig_topic_with_ros2msg_schemas():
    chans = bridge_channels("/rig2")
    assert [c.topic for c in chans] == [s.resolve("/rig2") for s in topics.ALL_TOPICS]
    js = next(c for c in chans if c.topic == "/rig2/joint_states")
    assert js.type_name == "sensor_msgs/msg/JointState"
    assert js.schema == typesupport.msgdef("sensor_msgs/msg/JointState")
    assert "MSG: std_msgs/Header" in js.schema
    # streams best effort (never hold a writer back), latched set-points as offered
    assert js.qos.reliability == "best_effort"
    wob = next(c for c in chans if c.topic == "/rig2/wob")
    assert wob.qos == topics.WOB.qos


def advertised(core: BridgeCore, topic="/drillstring/wob", encoding="cdr",
               schema="std_msgs/msg/Float64", client=1, channel=7):
    assert core.on_client_advertise(client, channel, topic, encoding, schema) is None
    return client, channel


@pytest.mark.parametrize("topic, encoding, schema, why", [
    ("/drillstring/table_torque", "cdr", "std_msgs/msg/Float64", "may publish only on"),
    ("/other/wob", "cdr", "std_msgs/msg/Float64", "may publish only on"),
    ("/drillstring/wob", "cdr", "std_msgs/msg/Bool", "carries std_msgs/msg/Float64"),
    ("/drillstring/wob", "protobuf", "std_msgs/msg/Float64", "encoding 'protobuf'"),
    ("/drillstring/controller/enable", "json", "std_msgs/msg/Float64", "carries std_msgs/msg/Bool"),
])
def test_bridge_refuses_channels_it_would_not_publish(topic, encoding, schema, why):
    core = BridgeCore()
    reason = core.on_client_advertise(1, 3, topic, encoding, schema)
    assert reason is not None and why in reason
    with pytest.raises(ParameterError, match=why):  # and every message on it
        core.on_client_message(1, 3, cdr_float64(1.0), now=0.0)
    assert core.counts["commands"] == 0 and core.counts["rejected"] == 2


def test_bridge_accepts_relative_topic_and_short_schema_name():
    core = BridgeCore()
    advertised(core, topic="wob", schema="std_msgs/Float64")
    assert core.on_client_message(1, 7, cdr_float64(20e3), now=0.0).value == 20e3


@pytest.mark.parametrize("payload, why", [
    (cdr_float64(math.nan), "finite"),
    (cdr_float64(-5.0), ">= 0"),
    (cdr_float64(math.inf), "finite"),
    (b"\x00\x01\x00\x00\x01", "malformed CDR"),           # a Bool's bytes, not a Float64
    (b"\x00\x03\x00\x00" + bytes(8), "classic CDR"),  # XCDR2
    (b"", "CDR header"),
])
def test_bridge_refuses_invalid_wob_in_cdr(payload, why):
    core = BridgeCore()
    advertised(core)
    with pytest.raises(ParameterError, match=why):
        core.on_client_message(1, 7, payload, now=0.0)
    assert core.counts["commands"] == 0 and re.search(why, core.last_rejection)


@pytest.mark.parametrize("text, why", [
    ('{"data": NaN}', "finite"), ('{"data": -1}', ">= 0"), ('{"data": "20000"}', "real number"),
    ('{"data": 1, "extra": 2}', "must be"), ('[20000]', "must be"), ("not json", "not JSON"),
    ('{"data": true}', "real number"),
])
def test_bridge_refuses_invalid_wob_in_json(text, why):
    core = BridgeCore()
    advertised(core, encoding="json")
    with pytest.raises(ParameterError, match=why):
        core.on_client_message(1, 7, text.encode(), now=0.0)


def test_bridge_turns_valid_client_messages_into_commands():
    core = BridgeCore()
    advertised(core, channel=1)
    advertised(core, topic="/drillstring/controller/enable", schema="std_msgs/msg/Bool",
               encoding="json", channel=2)
    assert core.on_client_message(1, 1, msgs.encode(msgs.Float64(data=20e3)), 0.0).value == 20e3
    cmd = core.on_client_message(1, 2, b'{"data": false}', 0.1)
    assert (cmd.kind, cmd.value) == ("enable", False)
    assert core.counts["commands"] == 2
    core.on_client_gone(1)
    with pytest.raises(ParameterError, match="not advertised"):
        core.on_client_message(1, 1, cdr_float64(1.0), 0.2)


def test_bridge_rate_limits_a_flooding_client_only():
    core = BridgeCore(rate=10.0, burst=10)
    advertised(core, client=1)
    advertised(core, client=2)
    ok = refused = 0
    for i in range(200):  # 200 messages in 0.2 s from client 1
        try:
            core.on_client_message(1, 7, cdr_float64(1.0), now=i * 1e-3)
            ok += 1
        except ParameterError:
            refused += 1
    assert ok == 10 + 1 and refused == 189  # burst, plus 0.199 s x 10/s
    assert core.counts["rate_limited"] == 189
    assert core.on_client_message(2, 7, cdr_float64(2.0), now=0.2).value == 2.0
    assert core.diagnostics().level == 1  # WARN: something was refused


def test_time_source_auto_is_wall_until_clock_then_sim():
    ts = TimeSource("auto")
    assert not ts.sim and ts.now_ns(1_700_000_000 * NS) == 1_700_000_000 * NS
    ts.on_clock(5 * NS)
    assert ts.sim and ts.now_ns(1_700_000_000 * NS) == 5 * NS
    assert TimeSource("sim").now_ns(123) == 0  # sim before any /clock: 0
    wall = TimeSource("wall")
    wall.on_clock(5 * NS)
    assert wall.now_ns(77) == 77
    with pytest.raises(ParameterError, match="clock mode"):
        TimeSource("ros")


def test_bridge_takes_sim_time_from_the_clock_bytes():
    core = BridgeCore(clock="auto")
    clock = msgs.encode(msgs.Clock(clock=msgs.Time(sec=12, nanosec=340_000_000)))
    assert core.on_sample("/drillstring/bit_velocity", cdr_float64(1.0), 99) == 99
    assert core.on_sample("/clock", clock, 100) == 12_340_000_000
    assert core.on_sample("/drillstring/bit_velocity", cdr_float64(1.0), 101) == 12_340_000_000
    d = dict(core.diagnostics().values)
    assert d["forwarded"] == "3" and d["time_source"] == "sim (/clock)"


# --- console core ---------------------------------------------------------------------------------


def feed(core: ConsoleCore, t_s, bit, table=None, period_ns=10_000_000, t0_ns=0):
    for k, w in enumerate(bit):
        tw = w if table is None else table[k]
        core.on_joint_state(t0_ns + k * period_ns, [0.1 * k, 0.0, 0.0, 0.3 * k], [tw, 0, 0, w],
                            [3450.0, 0, 0, -100.0])


def test_console_ssi_is_the_metrics_definition_on_the_trailing_window():
    # bit speed a0 + a sin(2 pi t / T) over whole periods: SSI = a / a0 (closed form)
    core = ConsoleCore(ssi_window_s=20.0)
    t = np.arange(0, 30.0 + 1e-9, 0.01)
    a0, a, period = 5.0, 2.0, 4.0
    w = a0 + a * np.sin(2 * np.pi * t / period)
    feed(core, t, w)
    ssi, note = core.severity()
    assert ssi == pytest.approx(a / a0, rel=2e-3)
    # two paths: the same number from metrics.severity_index on the whole record
    n = len(t)
    r = SimResult(t=t, position=np.zeros((n, 2)), velocity=np.column_stack([w, w]),
                  table_torque=np.zeros(n), bit_torque=np.zeros(n), wob=np.zeros(n),
                  mode=np.zeros(n, dtype=np.int8), disk_names=("t", "b"))
    # (the whole-record cumulative sum rounds differently from the window's own: 1e-12)
    assert ssi == pytest.approx(metrics.severity_index(r, 20.0)[1][-1], rel=1e-12)
    assert "20 s" in note


def test_console_ssi_waits_for_a_full_window_and_reports_a_stuck_bit_as_inf():
    core = ConsoleCore(ssi_window_s=20.0)
    feed(core, None, [1.0] * 1000)  # 10 s
    ssi, note = core.severity()
    assert ssi is None and "needs 20 s" in note
    stuck = ConsoleCore(ssi_window_s=20.0)
    feed(stuck, None, [0.0] * 2500)
    assert stuck.severity()[0] == math.inf
    s = stuck.status()
    assert s["ssi"] is None and s["ssi_inf"] is True
    json.dumps(s, allow_nan=False)  # the page gets valid JSON: no NaN / inf


def test_console_ssi_after_a_lost_sample_says_why_instead_of_guessing():
    core = ConsoleCore(ssi_window_s=1.0)
    ts = [k for k in range(300) if k != 250]
    for k in ts:
        core.on_joint_state(k * 10_000_000, [0, 0], [1, 1 + 0.1 * (k % 7)], [0])
    ssi, note = core.severity()
    assert ssi is None and "not uniformly sampled" in note


def test_console_history_is_bounded_in_time_and_updates_come_once():
    core = ConsoleCore(history_s=5.0)
    core.on_wob(30e3)
    feed(core, None, np.linspace(0, 1, 1000))  # 10 s at 100 Hz
    hist = core.history(max_points=100)
    assert hist["type"] == "history" and set(COLUMNS) <= set(hist)
    assert len(hist["t"]) <= 100 and hist["t"][-1] == pytest.approx(9.99)
    assert hist["t"][0] >= 9.99 - 5.0 - 1e-9  # only the last 5 s are kept
    new = core.take_new()
    assert len(new) == 1 and len(new[0]["t"]) == 1000 and new[0]["wob"][0] == 30e3
    assert core.take_new() == []
    # twist is bit angle minus table angle
    assert new[0]["twist"][10] == pytest.approx(0.3 * 10 - 0.1 * 10)


def test_console_starts_anew_when_the_plant_restarts():
    core = ConsoleCore()
    feed(core, None, [1.0] * 500)
    core.take_new()
    feed(core, None, [2.0] * 10)  # stamps from 0 again
    out = core.take_new()
    assert out[0] == {"type": "reset"} and len(out[1]["t"]) == 10
    assert core.counts["out_of_order"] == 0
    core.on_joint_state(50_000_000, [0, 0], [1, 1], [0])  # an old sample, not a restart
    core.on_joint_state(5 * NS, [0, 0], [1, 1], [0])
    core.on_joint_state(4 * NS, [0, 0], [1, 1], [0])
    assert core.counts["out_of_order"] == 2


@pytest.mark.parametrize("text, why", [
    ('{"op": "set_wob", "value": NaN}', "finite"),
    ('{"op": "set_wob", "value": -20000}', ">= 0"),
    ('{"op": "set_wob", "value": "20kN"}', "real number"),
    ('{"op": "set_wob"}', "must be"),
    ('{"op": "set_wob", "value": 1, "x": 0}', "must be"),
    ('{"op": "set_torque", "value": 1}', "must be one of"),
    ('{"op": "enable", "value": 1}', "true or false"),
    ("20000", "must be"),
    ("{", "not JSON"),
    ('{"op": "set_wob", "value": ' + "1" * 2000 + "}", "at most"),
])
def test_console_refuses_bad_page_messages(text, why):
    core = ConsoleCore()
    with pytest.raises(ParameterError, match=why):
        core.command(text)
    assert core.counts["rejected"] == 1 and core.last_rejection


@given(st.text(max_size=200))
def test_console_command_never_fails_other_than_by_refusing(text):
    core = ConsoleCore()
    try:
        cmd = core.command(text)
    except ParameterError:
        return
    assert cmd.kind in ("wob", "enable", "vd")


def test_console_vd_is_checked_then_a_request_to_the_controller():
    core = ConsoleCore()
    cmd = core.command('{"op": "set_vd", "value": 5}')
    assert (cmd.kind, cmd.value, type(cmd.value)) == ("vd", 5.0, float)  # a DOUBLE parameter
    for bad in ('{"op": "set_vd", "value": NaN}', '{"op": "set_vd", "value": "5"}',
                '{"op": "set_vd", "value": true}'):
        with pytest.raises(ParameterError, match="vd"):
            core.command(bad)


def test_vd_requests_report_the_controllers_answer_or_its_silence():
    ctrl = "/drillstring/drillstring_controller"
    req = VdRequests(ctrl, timeout_s=5.0, max_pending=2)
    a = req.add(client=1, vd=4.5, now=100.0)
    b = req.add(client=2, vd=-3.0, now=101.0)
    with pytest.raises(ParameterError, match="2 vd requests are waiting"):
        req.add(client=3, vd=7.0, now=101.5)  # a flood does not pile up
    assert req.answered(a, True, "") == (1, True, f"vd = 4.5 rad/s set on {ctrl}")
    assert req.answered(a, True, "") is None  # answered once
    assert req.expired(105.9) == []  # b's deadline is 106.0
    assert req.expired(106.0) == [(b, 2, f"vd = -3 rad/s: no answer from {ctrl} within 5 s")]
    assert req.answered(b, False, "late") is None  # given up on: a late answer is dropped
    c = req.add(client=3, vd=-1.0, now=110.0)
    assert req.answered(c, False, "vd must be >= 0") == (
        3, False, f"vd = -1 rad/s refused by {ctrl}: vd must be >= 0")
    assert req.counts == {"requested": 3, "applied": 1, "refused": 1, "unanswered": 1}
    assert len(req) == 0


def test_console_status_shows_the_plant_mode_and_wob_from_diagnostics():
    core = ConsoleCore()
    status = msgs.DiagnosticStatus(level=0, name="drillstring_plant: plant", message="running",
                                   values=[msgs.KeyValue(key="mode", value="slip"),
                                           msgs.KeyValue(key="wob", value="20000.0")])
    other = msgs.DiagnosticStatus(level=2, name="drillstring_console: console")
    core.on_diagnostics([other, status])
    core.on_controller_state([1.0, 6.0, 5.2, 0.8, 4000.0, 1.0])
    s = core.status()
    assert (s["mode"], s["plant_wob"], s["vd"], s["enabled"]) == ("slip", 20000.0, 6.0, True)
    # no set-point published yet: the WOB plotted is the plant's own
    core.on_joint_state(0, [0, 0], [1, 1], [0])
    core.on_wob(25000.0)
    core.on_joint_state(10_000_000, [0, 0], [1, 1], [0])
    assert core.take_new()[0]["wob"] == [20000.0, 25000.0]
