"""The plant node's core with explicit node time: inputs, watchdog, counters, diagnostics."""

from __future__ import annotations

import logging
import math

import pytest

from drillstring_common.timebase import ns_to_s
from drillstring_sim.nodes._plant_node_core import OK, WARN, PlantNodeCore
from drillstring_sim.plant import Plant
from drillstring_sim.plant_config import PlantConfig

MS = 1_000_000  # ns


def core(**kw) -> PlantNodeCore:
    base = {"physics_step": 0.01, "watchdog_timeout": 0.5, "safe_torque": -7.0,
            "max_torque_command": 1e4}
    cfg = PlantConfig(**{**base, **kw})
    return PlantNodeCore(cfg)


def run_to(c: PlantNodeCore, t_ns: int, step_ns: int = 10 * MS) -> None:
    while c.t_ns < t_ns:
        c.apply_inputs()
        c.advance(c.t_ns + step_ns)


def test_watchdog_trips_after_the_timeout_and_recovers():
    c = core()
    c.on_torque(3000.0)
    assert c.apply_inputs() == 3000.0
    run_to(c, 500 * MS)  # exactly the timeout: not yet "more than"
    assert c.watchdog() == 3000.0 and not c.tripped
    run_to(c, 510 * MS)
    assert c.apply_inputs() == -7.0 and c.tripped
    assert c.plant.torque == -7.0 and c.sample().drive_torque == -7.0
    assert c.counts["watchdog_trips"] == 1
    d = c.diagnostics()
    assert d.level == WARN and d.as_dict()["watchdog"] == "tripped"
    assert d.as_dict()["torque_applied"] == "-7.0"
    assert d.as_dict()["torque_commanded"] == "3000.0"
    run_to(c, 900 * MS)
    assert c.counts["watchdog_trips"] == 1  # one trip per outage
    c.on_torque(2500.0)
    assert not c.tripped and c.apply_inputs() == 2500.0
    assert c.diagnostics().level == OK and c.diagnostics().as_dict()["watchdog"] == "ok"
    logs = [text for _, text in c.drain_logs()]
    assert any("safe torque" in t for t in logs) and any("back" in t for t in logs)


def test_the_start_counts_as_the_last_command():
    c = core(initial_torque=100.0)
    run_to(c, 500 * MS)
    assert c.apply_inputs() == 100.0
    run_to(c, 510 * MS)
    assert c.apply_inputs() == -7.0


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 1e4 + 1, -2e4, "1.0", True, None])
def test_bad_torque_is_rejected_the_last_valid_value_kept(bad):
    c = core()
    assert c.on_torque(1234.0)
    assert not c.on_torque(bad)
    assert c.commanded == 1234.0 and c.apply_inputs() == 1234.0
    assert c.counts["rejected_torque"] == 1 and c.counts["commands"] == 1


def test_bad_input_is_logged_once_per_incident():
    c = core()
    for _ in range(5):
        c.on_torque(math.nan)
    warnings = [t for lvl, t in c.drain_logs() if lvl == logging.WARNING]
    assert len(warnings) == 1 and "rejected torque nan" in warnings[0]
    assert c.counts["rejected_torque"] == 5
    c.on_torque(1.0)
    (log,) = c.drain_logs()
    assert log[1] == "torque input valid again after 5 rejected message(s)"
    c.on_torque(math.inf)  # a new incident is logged again
    assert len(c.drain_logs()) == 1


@pytest.mark.parametrize("bad", [math.nan, -1.0, -0.001, math.inf, "20kN"])
def test_bad_wob_is_rejected_the_last_valid_value_kept(bad):
    c = core()
    assert c.on_wob(20e3)
    c.apply_inputs()
    c.advance(10 * MS)
    assert c.plant.wob == 20e3
    assert not c.on_wob(bad)
    c.apply_inputs()
    c.advance(20 * MS)
    assert c.plant.wob == 20e3 and c.pending_wob is None
    assert c.counts["rejected_wob"] == 1 and c.counts["wob_messages"] == 2
    assert c.diagnostics().as_dict()["rejected_wob"] == "1"


def test_wob_takes_effect_at_the_next_step_boundary():
    c = core(watchdog_timeout=100.0)
    c.on_torque(3450.0)
    run_to(c, 2000 * MS)
    ref = Plant(c.cfg)  # the same inputs, WOB switched by hand at the boundary
    ref.set_torque(3450.0)
    for k in range(200):
        ref.advance(ns_to_s((k + 1) * 10 * MS))
    c.on_wob(10e3)
    assert c.sample().wob == 30e3  # not yet: received between boundaries
    c.apply_inputs()
    c.advance(2010 * MS)
    ref.advance(2.01)
    ref.set_wob(10e3)
    assert c.sample().wob == 10e3
    assert c.sample() == ref.sample()


def test_lockstep_counters_and_diagnostics_keys():
    c = core()
    c.command_missing()
    c.count_overrun()
    d = c.diagnostics({"dropped_samples": "3"})
    v = d.as_dict()
    assert d.name == "drillstring_plant: plant" and d.hardware_id == "drillstring_sim"
    assert v["missed_commands"] == "1" and v["overruns"] == "1" and v["dropped_samples"] == "3"
    assert v["mode"] in ("stick", "slip") and v["sim_time"] == "0.000000000"
    assert [k for k, _ in d.values][:6] == [
        "mode", "watchdog", "sim_time", "torque_applied", "torque_commanded", "wob"]


def test_a_stall_of_several_steps_is_one_overrun_incident():
    c = core()
    for after in (False, True, True, False, True):  # stall of 3 steps, then one of 2
        c.count_overrun(after_overrun=after)
    assert c.counts["overruns"] == 5 and c.counts["overrun_incidents"] == 2
    assert c.diagnostics().as_dict()["overrun_incidents"] == "2"


def test_the_core_steps_exactly_like_the_plant():
    c = core(watchdog_timeout=100.0)
    ref = Plant(c.cfg)
    for k in range(50):
        u = 3000.0 + k
        c.on_torque(u)
        c.apply_inputs()
        ref.set_torque(u)
        c.advance((k + 1) * 10 * MS)
        ref.advance(ns_to_s((k + 1) * 10 * MS))
        assert c.sample() == ref.sample()
