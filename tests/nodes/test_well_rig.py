"""The distributed string on the rig's nodes, over DDS on loopback.

- ``drillstring-rig`` in lockstep on a well scenario (Well B, coarse grid, MAIN.m's speed loop
  handing over to Z-Torque reading the torque sub, a WOB step) equals ``drillstring-sim`` of
  it float for float, every joint's effort included;
- surface-only PD: ``drillstring-rig`` on a scenario whose controller takes
  ``bit_velocity_estimate`` starts ``drillstring-observer`` beside plant and controller; in
  lockstep the run equals its offline twin (the same cores, no DDS) float for float, and the
  bit, stuck at start-up, never sticks again and its torsional swing halves.

Domains from the ``domain`` fixture (``DRILLSTRING_TEST_DOMAINS``).
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from drillstring_common.timebase import ns_to_s, s_to_ns
from drillstring_control.nodes._controller_core import (
    ControllerCore,
    measurement_from_joint_state,
)
from drillstring_control.registry import ControllerSpec, surface_coupling
from drillstring_sim.nodes._plant_node_core import PlantNodeCore
from drillstring_sim.scenario import load_scenario
from drillstring_sim.simulate import simulate
from drillstring_sim.wells.config import load_well
from drillstring_sim.wells.observer import BitSpeedObserver

pytestmark = [pytest.mark.dds, pytest.mark.timeout(120)]

WELL = Path(__file__).resolve().parents[2] / "config" / "wells" / "aarsnes_shor_well_b.yaml"
T_ON = 1.5  # s: the speed loop hands over to Z-Torque
ZTORQUE_SCENARIO = f"""\
name: well_b_ztorque_short
description: Well B on a 10 ms grid, speed loop then Z-Torque from 1.5 s, WOB 60 -> 40 kN at 3 s
params_file: {WELL}
duration: 5.0
control_period: 0.01
plant: {{cell_time: 0.01}}
controller: {{controller: ztorque, start_law: speed_loop, vd: 10.47, u0: 0.0, t_on: {T_ON},
             ztorque.kp: 2491.3, ztorque.ki: 3391.5, ztorque.impedance: 498.26,
             ztorque.tau_f: 1.85}}
wob_schedule: [[0.0, 60000.0], [3.0, 40000.0]]
"""


def test_well_scenario_on_the_lockstep_rig_equals_offline(h, domain, tmp_path):
    path = tmp_path / "well.yaml"
    path.write_text(ZTORQUE_SCENARIO)
    out = tmp_path / "live.npz"
    cp = subprocess.run(
        [sys.executable, "-m", "drillstring_sim.nodes.rig", str(path), "--save-result",
         str(out), "-q"], env=h.node_env(domain), cwd=tmp_path, capture_output=True,
        text=True, timeout=110, check=False)
    assert cp.returncode == 0, cp.stdout + cp.stderr
    assert "distributed string (top_drive, torque_sub, pipe_1000m, bha_top, bit)" in cp.stderr
    live = dict(np.load(out))
    r = simulate(load_scenario(path))
    assert r.disk_names == ("top_drive", "torque_sub", "pipe_1000m", "bha_top", "bit")
    assert np.array_equal(live["t_ns"], np.round(r.t * 1e9).astype(np.int64))
    for name, got, want in [
        ("position", live["position"], r.position),
        ("velocity", live["velocity"], r.velocity),
        ("command", live["commands"], r.table_torque),
        ("effort", live["effort"], r.effort),  # drive, torque sub, pipe at 2 depths, rock
        ("wob", live["wob"], r.wob),
    ]:
        assert got.shape == want.shape, name
        assert np.array_equal(got, want), f"{name}: max error {np.max(np.abs(got - want))}"
    assert set(r.wob) == {60e3, 40e3}
    # MAIN.m's loop from rest: first command kp r_0, r_0 one lag step; the rig played the
    # hand-over on controller/enable at 1.5 s (the node held t_on = inf)
    assert live["commands"][0] == 38e3 * (0.0 + (10.47 - 0.0) * 0.01 / 1.0)
    assert "controller enabled" in cp.stderr
    # Z-Torque read the torque sub: after the hand-over the surface torque moved the command
    k = round(T_ON / 0.01)
    assert np.ptp(r.effort[k:, 1]) > 1e3 and np.ptp(r.table_torque[k:]) > 1e3


# --- surface-only PD on the estimate --------------------------------------------------------

CELL_TIME, WOB, DURATION = 5e-3, 20e3, 30.0
#: PD (eq. 3) without the twist term, which needs the bit angle: k2 on the top-drive speed,
#: k3 on the estimated bit speed. At 100 rpm this string stick-slips under every PD tried
#: (the well_b_pd scenario's note); at 30 rad/s with k2 = 6 ζ the estimate-fed loop
#: frees the bit after the start-up stick and damps the swing.
PD = {"controller": "pd", "vd": 30.0, "u0": 0.0, "t_on": 0.0, "pd.k1": 0.0, "pd.k2": 3000.0,
      "pd.k3": 500.0, "sensor.bit_speed_source": "estimate"}


def offline_twin(cfg, spec: ControllerSpec, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The three nodes' cores stepped in lockstep order without DDS: bit speed and command
    at every sample."""
    plant = PlantNodeCore(cfg)
    obs = BitSpeedObserver(cfg.string, cell_time=CELL_TIME, physics_step=cfg.physics_step,
                           wob=cfg.wob)
    values = spec.values()
    ctrl = ControllerCore(spec.build(), surface_coupling(values),
                          bit_speed_source=values["sensor.bit_speed_source"])
    names = plant.plant.joint_names
    bit, cmd = np.empty(n + 1), np.empty(n + 1)
    for k in range(n + 1):
        s = plant.sample()
        t = ns_to_s(plant.t_ns)
        ctrl.on_estimate(obs.update(t, s.velocity[0], s.effort[1]).bit_speed)
        m = measurement_from_joint_state(s.position, s.velocity, ctrl.coupling, names=names,
                                         effort=s.effort)
        u = ctrl.step(t, ctrl.with_estimate(t, m)).command
        plant.on_torque(u)
        bit[k], cmd[k] = s.velocity[-1], u
        if k < n:
            plant.apply_inputs()
            plant.advance((k + 1) * plant.period_ns)
    return bit, cmd


def test_the_rig_runs_surface_only_pd_with_its_observer(h, domain, tmp_path):
    cfg = replace(load_well(WELL), cell_time=CELL_TIME, wob=WOB)
    spec = ControllerSpec.from_params(PD)
    path = tmp_path / "pd_estimate.yaml"
    path.write_text(f"""\
name: well_b_pd_estimate
params_file: {WELL}
duration: {DURATION}
control_period: 0.01
plant: {{cell_time: {CELL_TIME}, wob: {WOB}}}
controller: {PD}
""")
    out = tmp_path / "live.npz"
    cp = subprocess.run(
        [sys.executable, "-m", "drillstring_sim.nodes.rig", str(path), "--save-result",
         str(out), "-q"], env=h.node_env(domain), cwd=tmp_path, capture_output=True,
        text=True, timeout=110, check=False)
    assert cp.returncode == 0, cp.stdout + cp.stderr
    n = s_to_ns(DURATION) // s_to_ns(cfg.publish_period)
    twin_bit, twin_cmd = offline_twin(cfg, spec, n)
    live = dict(np.load(out))
    live_bit, live_cmd = live["velocity"][:, -1], live["commands"]
    assert "bit speed estimate" in cp.stderr and "missed_commands 0" in cp.stderr
    assert "estimates 3001, rejected_estimates 0" in cp.stderr, cp.stderr
    assert np.array_equal(live_bit, twin_bit) and np.array_equal(live_cmd, twin_cmd)
    # physics: stuck at start-up, then the bit never sticks again and the torsional swing
    # (period about 5 s) halves from 5-10 s to 25-30 s (offline: 38 -> 20 rad/s), about
    # a mean below vd (PD has no integral action)
    t = np.arange(n + 1) * cfg.publish_period
    assert np.mean(live_bit[t < 2.0] == 0.0) > 0.5
    early, late = live_bit[(t >= 5.0) & (t < 10.0)], live_bit[t >= 25.0]
    assert np.min(live_bit[t >= 5.0]) > 5.0
    assert np.ptp(late) < 0.6 * np.ptp(early)
    assert 20.0 < np.mean(late) < PD["vd"]


def test_the_observer_needs_a_well_before_any_dds(h, domain, tmp_path):
    cp = subprocess.run([sys.executable, "-m", "drillstring_sim.nodes.rig", "fig2_open_loop",
                         "--observer", "-q"], env=h.node_env(domain), cwd=tmp_path,
                        capture_output=True, text=True, timeout=60, check=False)
    assert cp.returncode == 2 and "needs a well preset's string" in cp.stderr, cp.stderr
