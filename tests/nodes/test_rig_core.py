"""The launcher's pure parts: scenario -> params round trip, event schedule, collected result."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from drillstring_common.errors import NodeFailed
from drillstring_common.ros.params_file import load_params
from drillstring_common.ros.topics import CONTROLLER_FQN, PLANT_FQN
from drillstring_control import ConstantTorque, PDController, PDGains, registry
from drillstring_control.registry import ControllerSpec
from drillstring_sim.nodes._live_result import LiveResult
from drillstring_sim.nodes._rig_core import EventSchedule, controller_params, write_params_file
from drillstring_sim.plant_config import PlantConfig, plant_config_from_params, plant_params
from drillstring_sim.scenario import Scenario, node_values, preset

MS = 1_000_000


def test_params_file_round_trip_is_exact(tmp_path):
    cfg = replace(preset("fig3_pd").plant, wob=12345.678901234567, physics_step=0.001,
                  safe_torque=-0.1, friction_law="karnopp_coulomb")
    ctrl = PDController(PDGains(500.1, 300.2, 200.3), vd=5.9, u0=3450.5, t_on=33.0,
                        torque_limit=9000.0)
    spec = ControllerSpec.of(ctrl)
    f = write_params_file(tmp_path / "p.yaml", plant_params(cfg), controller_params(spec))
    doc = load_params(f)
    assert plant_config_from_params(node_values(doc, PLANT_FQN)) == cfg
    assert registry.build(node_values(doc, CONTROLLER_FQN)) == ctrl
    # keyed by the nodes' names in the namespace given: another rig's nodes take nothing
    g = write_params_file(tmp_path / "q.yaml", plant_params(cfg), controller_params(spec), "/rig2")
    assert node_values(load_params(g), PLANT_FQN) == {}
    assert plant_config_from_params(node_values(load_params(g), "/rig2/drillstring_plant")) == cfg
    inf = registry.build(controller_params(spec, t_on=math.inf))
    assert inf == replace(ctrl, t_on=math.inf)
    const = ConstantTorque(1.5)
    assert registry.build(controller_params(ControllerSpec.of(const))) == const


def test_event_schedule_hands_out_events_one_sample_ahead():
    sc = Scenario(name="x", plant=PlantConfig(wob=30e3), controller=PDController(t_on=33.0),
                  wob_schedule=((0.0, 25e3), (200.0, 20e3), (200.005, 15e3)))
    s = EventSchedule(sc, 10 * MS)
    assert s.initial_wob == 25e3 and s.controller_t_on == math.inf
    assert s.due(0) == []
    assert [(e.kind, e.value) for e in s.due(32_990 * MS)] == [("enable", True)]
    assert s.due(33_000 * MS) == []
    (w,) = s.due(199_990 * MS)
    assert (w.t_ns, w.value) == (200_000 * MS, 20e3)
    (w,) = s.due(200_000 * MS)  # between grid points: at the next sample
    assert w.value == 15e3
    assert s.due(10**15) == []


@pytest.mark.parametrize("t_on, steps", [
    (33.0, ((0.0, 25e3), (200.0, 20e3), (200.005, 15e3))),  # on and between grid points
    (0.02, ((0.01, 1e3), (0.03, 2e3), (0.04, 3e3))),  # events on consecutive samples
    (math.inf, ()),  # nothing to play: one ack covers the run
])
def test_acks_ahead_stop_the_plant_at_every_event_and_nowhere_else(t_on, steps):
    """Walk the samples as the plant sends them: the launcher sees a sample only when its
    last ack does not cover it; every event must be played on its own sample."""
    sc = Scenario(name="x", controller=PDController(t_on=t_on), wob_schedule=steps)
    s, end = EventSchedule(sc, 10 * MS), 300_000 * MS
    due_at = {}  # sample -> events due there, from a schedule no ack walk touched
    ref = EventSchedule(sc, 10 * MS)
    for k in range(30_001):
        if ev := ref.due(k * 10 * MS):
            due_at[k * 10 * MS] = ev
    horizon, acks, played = -1, [], {}
    for k in range(30_001):
        t = k * 10 * MS
        if t <= horizon:  # the plant passes without waiting: nothing may be due here
            assert t not in due_at
            continue
        played[t] = s.due(t)
        horizon = s.ack_horizon(t, end)
        acks.append(horizon)
    assert {t: ev for t, ev in played.items() if ev} == due_at
    assert horizon == end and acks == sorted(acks)
    # one ack per sample with events due, and one for the first sample if it has none
    assert len(acks) == len(due_at) + (0 not in due_at)


@pytest.mark.parametrize("t_on, expect", [(0.0, 0.0), (-1.0, -1.0), (math.inf, math.inf)])
def test_switch_at_or_before_start_or_never_is_a_parameter(t_on, expect):
    s = EventSchedule(Scenario(name="x", controller=PDController(t_on=t_on)), 10 * MS)
    assert s.controller_t_on == expect and s.events == []


def test_constant_controller_has_no_switch():
    s = EventSchedule(Scenario(name="x", controller=ConstantTorque()), 10 * MS)
    assert s.controller_t_on is None and s.events == []


def test_live_result_holds_commands_and_wob():
    live = LiveResult(30e3)
    names = ("t", "b")
    live.on_sample(0, names, [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], wall_s=5.0)
    live.on_command(3450.0)
    live.wob_from_next_sample(20e3)
    live.on_sample(10 * MS, names, [0.1, 0.0], [1.0, -0.5], [3450.0, -7.0], wall_s=5.25)
    assert live.stepping_s == 0.25
    r = live.result(vd=6.0)
    assert list(r.t) == [0.0, 0.01] and list(r.wob) == [30e3, 20e3]
    assert list(r.table_torque) == [3450.0, 3450.0]  # no command yet for the last: the drive's
    assert list(r.drive_torque) == [0.0, 3450.0] and list(r.bit_torque) == [0.0, -7.0]
    assert list(r.mode) == [0, -1] and r.vd == 6.0 and r.disk_names == names
    assert np.array_equal(r.position, [[0.0, 0.0], [0.1, 0.0]])


def test_live_result_file_round_trips_whole_and_is_written_atomically(tmp_path):
    live = LiveResult(30e3)
    names = ("table", "pipe", "bit")
    for k in range(5):  # the plant's way: the WOB in force at each sample, given
        live.on_sample(k * 10 * MS, names, [0.1 * k] * 3, [1.0 + k, 2.0, -0.5 * k],
                       [3450.0, 0.0, -7.0 * k], wall_s=100.0 + 0.001 * k,
                       wob=30e3 if k < 3 else 20e3)
        live.on_command(3450.0 + k)
    path = tmp_path / "run.npz"
    live.save_npz(path)
    assert [p.name for p in tmp_path.iterdir()] == ["run.npz"]  # no temporary left beside
    back = LiveResult.load_npz(path)
    assert back.names == names and back.t_ns == live.t_ns and back.wob == live.wob
    assert back.commands == live.commands
    assert back.stepping_s == pytest.approx(0.004)
    for a in ("position", "velocity", "effort"):
        np.testing.assert_array_equal(getattr(back, a), getattr(live, a))
    a, b = live.result(), back.result()
    np.testing.assert_array_equal(a.table_torque, b.table_torque)
    np.testing.assert_array_equal(a.wob, [30e3, 30e3, 30e3, 20e3, 20e3])


def test_live_result_refuses_files_that_are_not_rig_results(tmp_path):
    np.savez(tmp_path / "other.npz", t_ns=np.arange(3))
    with pytest.raises(NodeFailed, match=r"other\.npz: not a rig result \(no position"):
        LiveResult.load_npz(tmp_path / "other.npz")
    live = LiveResult(0.0)
    live.on_sample(0, ("a", "b"), [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], wall_s=0.0)
    with pytest.raises(NodeFailed, match="has 3 joints, the run 2"):
        live.on_sample(1, ("a", "b", "c"), [0.0] * 3, [0.0] * 3, [0.0] * 3, wall_s=0.0)
