"""The lockstep rig (plant, controller, launcher as separate processes over DDS on loopback)
reproduces the offline simulator in sampled mode, float for float."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from drillstring_sim.scenario import load_scenario
from drillstring_sim.simulate import simulate

pytestmark = [pytest.mark.dds, pytest.mark.timeout(120)]

WOB_SCENARIO = """\
name: wob_steps_short
description: PD on at 10 s, WOB 30 -> 20 -> 12 kN at 20 s and 30 s
duration: 40.0
physics_step: 0.01
control_mode: sampled
controller: {controller: pd, u0: 3450.0, t_on: 10.0}
wob_schedule: [[20.0, 20000.0], [30.0, 12000.0]]
"""
FINE_STEP_SCENARIO = """\
name: fine_step
duration: 8.0
controller: {controller: pd, u0: 3450.0, t_on: 6.0}
wob_schedule: [[7.0, 25000.0]]
"""


def run_rig(h, tmp_path, scenario: str, *extra: str) -> tuple[subprocess.CompletedProcess, dict]:
    out = tmp_path / "live.npz"
    cp = subprocess.run(
        [sys.executable, "-m", "drillstring_sim.nodes.rig", scenario, "--save-result", str(out),
         *extra], env=h.node_env(h.new_domain()), cwd=tmp_path, capture_output=True, text=True,
        timeout=110, check=False,
    )
    assert cp.returncode == 0, cp.stdout + cp.stderr
    return cp, dict(np.load(out))


def offline(scenario, duration=None):
    sc = load_scenario(scenario)
    if duration is not None:
        sc = replace(sc, duration=duration)
    return simulate(sc.with_overrides(control_mode="sampled",
                                      control_period=sc.plant.publish_period))


def assert_same(live: dict, r) -> None:
    n = len(r.t)
    assert len(live["t_ns"]) == n and len(live["commands"]) == n
    assert np.array_equal(live["t_ns"], np.round(r.t * 1e9).astype(np.int64))
    # bit for bit: the same floats go through CDR; 1e-9 is the acceptance bound
    for name, got, want in [
        ("position", live["position"], r.position),
        ("velocity", live["velocity"], r.velocity),
        ("command", live["commands"], r.table_torque),
        ("drive torque", live["effort"][:, 0], r.drive_torque),
        ("bit torque", live["effort"][:, -1], r.bit_torque),
        ("wob", live["wob"], r.wob),
    ]:
        err = np.max(np.abs(got - want))
        assert err <= 1e-9, f"{name}: max error {err}"
        assert np.array_equal(got, want), f"{name}: equal to 1e-9 ({err}) but not bit-exact"


def test_fig3_shortened_equals_offline_sampled(h, tmp_path):
    # the paper's Fig. 3 preset cut to 40 s: open loop, then the PD switch at 33 s on the topic
    cp, live = run_rig(h, tmp_path, "fig3_pd", "--duration", "40", "-q")
    assert_same(live, offline("fig3_pd", 40.0))
    assert "controller enabled" in cp.stderr and "steps/s" in cp.stderr


def test_wob_steps_equal_offline_sampled(h, tmp_path):
    path = tmp_path / "wob.yaml"
    path.write_text(WOB_SCENARIO)
    cp, live = run_rig(h, tmp_path, str(path), "-q", "--plant-args", "--stats stats.json")
    r = offline(str(path))
    assert_same(live, r)
    assert set(r.wob) == {30e3, 20e3, 12e3}
    assert "WOB -> 20000 N" in cp.stderr
    # the launcher is on the round trip only where it has something to play: the plant held
    # for its ack at t = 0 and before the switch at 10 s and the steps at 20 s and 30 s
    stats = json.loads((tmp_path / "stats.json").read_text())
    assert stats["lockstep_holds"] == 4 and stats["missed_commands"] == 0


def test_fine_physics_step_equals_offline_sampled(h, tmp_path):
    # ten 1 ms physics steps per sample, as the live plant's default
    path = tmp_path / "fine.yaml"
    path.write_text(FINE_STEP_SCENARIO)
    _cp, live = run_rig(h, tmp_path, str(path), "-q")
    assert_same(live, offline(str(path)))


@pytest.mark.skipif(importlib.util.find_spec("drillstring_sim.nodes.recorder") is None,
                    reason="the recorder (drillstring_sim.nodes.recorder) is not installed yet")
def test_recorded_bag_equals_offline_sampled(h, tmp_path):
    from drillstring_sim.bag.to_result import result_from_bag

    bag, fig = tmp_path / "run.mcap", tmp_path / "run.png"
    cp, _live = run_rig(h, tmp_path, "fig3_pd", "--duration", "40", "-o", str(bag),
                        "--plot", str(fig))
    r = offline("fig3_pd", 40.0)
    got = result_from_bag(bag)
    assert np.array_equal(got.position, r.position) and np.array_equal(got.velocity, r.velocity)
    assert np.array_equal(got.bit_torque, r.bit_torque)
    assert np.array_equal(got.drive_torque, r.drive_torque)
    assert fig.stat().st_size > 0 and "peak bit speed" in cp.stdout


LAW_SCENARIO = """\
name: law_{law}
description: {law} on at 5 s, behind a drive with lag, WOB 30 -> 20 kN at 12 s
duration: 20.0
physics_step: 0.01
control_mode: sampled
control_period: 0.01
controller: {{controller: {law}, u0: 3450.0, t_on: 5.0, actuator.lag: {lag}}}
wob_schedule: [[12.0, 20000.0]]
"""


@pytest.mark.parametrize(("law", "lag"), [("pid", 0.0), ("softspeed", 0.0), ("ztorque", 0.0),
                                          ("pd", 0.05)])
def test_every_law_and_the_drive_run_on_the_rig_as_offline(h, tmp_path, law, lag):
    # the launcher once refused all but pd and constant ("cannot be expressed as node
    # parameters"): every registered law goes through the params file, state and all
    path = tmp_path / f"{law}.yaml"
    path.write_text(LAW_SCENARIO.format(law=law, lag=lag))
    _cp, live = run_rig(h, tmp_path, str(path), "-q")
    assert_same(live, offline(str(path)))
