"""result_from_bag: a recording back as a SimResult (arrays, WOB hold, modes, namespaces)."""

from __future__ import annotations

import numpy as np
import pytest
from mcap.reader import make_reader

from drillstring_common.errors import BagError, BagRecoveryWarning, ParameterError
from drillstring_common.ros.qos import LATCHED, SENSOR_DATA
from drillstring_sim.bag.to_result import result_from_bag
from drillstring_sim.bag.writer import BagWriter
from drillstring_sim.result import SLIP_NEG, SLIP_POS, STICK

JS, F64 = "sensor_msgs/msg/JointState", "std_msgs/msg/Float64"
MS = 1_000_000


def _bag(path, cdr, js_times_ms, bit_speeds, wob, ns="/drillstring", names=None):
    """joint_states at ``js_times_ms`` with bit speed ``bit_speeds``; wob = [(ms, N)]."""
    names = names or ("rotary_table", "drill_pipe", "drill_collar", "bit")
    n = len(names)
    with BagWriter(path) as bag:
        bag.add_topic(f"{ns}/joint_states", JS, SENSOR_DATA)
        bag.add_topic(f"{ns}/wob", F64, LATCHED)
        events = [(t, 0, w) for t, w in wob] + [
            (t, 1, v) for t, v in zip(js_times_ms, bit_speeds)
        ]
        for t, kind, value in sorted(events, key=lambda e: (e[0], e[1])):
            if kind == 0:
                bag.write(f"{ns}/wob", cdr.float64(value), t * MS)
            else:
                # Header stamp 1 ms before the receive time: t must come from the stamp.
                bag.write(
                    f"{ns}/joint_states",
                    cdr.joint_state(
                        (t - 1) * MS,
                        [t * 0.001 * (k + 1) for k in range(n)],
                        [5.0] * (n - 1) + [value],
                        [100.0 + t] + [0.0] * (n - 2) + [-(50.0 + t)],
                        names=names,
                    ),
                    t * MS,
                )


def test_arrays_and_wob_zero_order_hold(tmp_path, cdr):
    path = tmp_path / "run.mcap"
    times = [10, 20, 30, 40, 50, 60]
    _bag(path, cdr, times, [1.0] * 6, wob=[(25, 4.0e4), (50, 6.0e4)])
    r = result_from_bag(path)
    np.testing.assert_array_equal(r.t, [(t - 1) / 1000 for t in times])
    # Before the first WOB message: its value; at exactly 50 ms the new value already holds.
    np.testing.assert_array_equal(r.wob, [4e4, 4e4, 4e4, 4e4, 6e4, 6e4])
    np.testing.assert_array_equal(r.table_torque, [100.0 + t for t in times])
    np.testing.assert_array_equal(r.drive_torque, r.table_torque)
    np.testing.assert_array_equal(r.bit_torque, [-(50.0 + t) for t in times])
    assert r.position.shape == r.velocity.shape == (6, 4)
    np.testing.assert_array_equal(r.position[:, -1], [t * 0.004 for t in times])
    assert r.disk_names == ("rotary_table", "drill_pipe", "drill_collar", "bit")
    assert r.vd is None and r.meta["namespace"] == "/drillstring"


@pytest.mark.parametrize(
    ("speed", "mode"),
    [(0.0, STICK), (-0.0, STICK), (1e-300, SLIP_POS), (3.0, SLIP_POS), (-1e-12, SLIP_NEG)],
)
def test_mode_from_bit_speed(tmp_path, cdr, speed, mode):
    path = tmp_path / "m.mcap"
    _bag(path, cdr, [1, 2], [speed, speed], wob=[(0, 1.0)])
    r = result_from_bag(path)
    assert r.mode.dtype == np.int8
    assert list(r.mode) == [mode, mode]


@pytest.mark.parametrize("ns", ["/rig1", "/rig1/", "/a/b"])
def test_other_namespace(tmp_path, cdr, ns):
    path = tmp_path / "ns.mcap"
    _bag(path, cdr, [1, 2, 3], [1.0] * 3, wob=[(0, 2.0)], ns=ns.rstrip("/"))
    r = result_from_bag(path, namespace=ns)
    assert len(r.t) == 3
    with pytest.raises(BagError, match=r"no messages on /drillstring/joint_states.*topics"):
        result_from_bag(path)


def test_two_disk_names_from_the_message(tmp_path, cdr):
    path = tmp_path / "two.mcap"
    _bag(path, cdr, [1, 2], [1.0, 2.0], wob=[(0, 1.0)], names=("table", "bit"))
    r = result_from_bag(path)
    assert r.disk_names == ("table", "bit")
    np.testing.assert_array_equal(r.bit_speed, [1.0, 2.0])


@pytest.mark.parametrize("ns", ["drillstring", "/bad ns", "/a__b", ""])
def test_bad_namespace(sample_bag, ns):
    path, _ = sample_bag
    with pytest.raises(ParameterError, match="namespace"):
        result_from_bag(path, namespace=ns)


def test_wob_without_wob_messages_from_diagnostics_or_the_default(tmp_path, cdr):
    from drillstring_common.ros import msgs, qos

    path = tmp_path / "nowob.mcap"
    _bag(path, cdr, [1, 2], [1.0, 1.0], wob=[])
    r = result_from_bag(path)  # neither WOB nor diagnostics: the paper's 30 kN, said so
    assert list(r.wob) == [30e3, 30e3] and "default 30000 N" in r.meta["wob_source"]
    # the plant's /diagnostics report (a live recording nobody stepped WOB in)
    diag = tmp_path / "diag.mcap"
    with BagWriter(diag) as bag:
        bag.add_topic("/drillstring/joint_states", "sensor_msgs/msg/JointState", qos.DEFAULT)
        bag.add_topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", qos.DEFAULT)
        for k, wob in ((0, "21000.0"), (2, "22000.0")):
            status = msgs.DiagnosticStatus(name="drillstring_plant: plant", values=[
                msgs.KeyValue(key="mode", value="slip"), msgs.KeyValue(key="wob", value=wob)])
            bag.write("/diagnostics", msgs.encode(msgs.DiagnosticArray(status=[status])),
                      k * 1_000_000)
        for k in range(4):
            bag.write("/drillstring/joint_states", msgs.encode(msgs.JointState(
                header=msgs.Header(stamp=msgs.stamp_from_ns(k * 1_000_000)), name=["t", "b"],
                position=[0.0, 0.0], velocity=[1.0, 1.0], effort=[0.0, 0.0])), k * 1_000_000)
    r = result_from_bag(diag)
    assert list(r.wob) == [21000.0, 21000.0, 22000.0, 22000.0]
    assert "/diagnostics" in r.meta["wob_source"]
    bad = tmp_path / "badtype.mcap"
    with BagWriter(bad) as bag:
        bag.add_topic("/drillstring/joint_states", F64, SENSOR_DATA)
        bag.write("/drillstring/joint_states", cdr.float64(1.0), 0)
    with pytest.raises(BagError, match="expected sensor_msgs/msg/JointState"):
        result_from_bag(bad)


def test_inconsistent_joint_states(tmp_path, cdr):
    path = tmp_path / "ragged.mcap"
    with BagWriter(path) as bag:
        bag.add_topic("/drillstring/joint_states", JS, SENSOR_DATA)
        bag.add_topic("/drillstring/wob", F64, LATCHED)
        bag.write("/drillstring/wob", cdr.float64(1.0), 0)
        bag.write("/drillstring/joint_states",
                  cdr.joint_state(1, [0, 0], [0, 0], [], names=("a", "b")), 1)
    with pytest.raises(BagError, match="must each have 2 entries"):
        result_from_bag(path)


def test_truncated_recording_still_converts(tmp_path, make_sample):
    path = tmp_path / "live.mcap"
    sample = make_sample(path, n=40, flush_interval_s=0)
    data = path.read_bytes()
    with open(path, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    path.write_bytes(data[: chunks[len(chunks) // 2].chunk_start_offset + 10])
    with pytest.warns(BagRecoveryWarning):
        r = result_from_bag(path)
    assert 0 < len(r.t) < sample.n_js
    assert np.all(np.diff(r.t) > 0)
    assert set(r.wob) <= {40_000.0, 60_000.0}
