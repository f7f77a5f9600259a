"""Maps of a well: the distributed string's lanes against single runs, and the CLI on a well.

Two-path oracle, as ``test_batch_lanes.py`` for the chain: each lane of ``run_batch`` on a
well's map scenario against ``simulate(map_point(...))`` of its point (the single run
through the plant's ``PlantModel``, ``DistributedStepper``) reduced by ``metrics``. Every
figure must equal bit for bit: the lanes run the single run's sub-step kernel, elementwise
over the lanes, with ``math.exp`` per lane in the rock-bit law (``EXP_PER_LANE``); there is
no event path. (With numpy's vectorised ``exp`` there a 1-ulp difference grows through
stick-slip to 2.5 % of a figure in a Well B map of 30 s runs; the tests would catch it.)

The well is Well B's preset coarsened to 30 elements (the scheme is the same at any
resolution; 890 elements would only make the test slow) with less wall friction, 6 s runs.
"""

from __future__ import annotations

import csv
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from drillstring_common.errors import ConfigError
from drillstring_sim import metrics
from drillstring_sim.maps import run_batch
from drillstring_sim.maps.batch import map_point, scenario_map
from drillstring_sim.maps.cli import main
from drillstring_sim.physics.distributed import DistributedStepper
from drillstring_sim.physics.distributed_lanes import DistributedLanes
from drillstring_sim.simulate import simulate

WELLS = Path(__file__).resolve().parents[2] / "config" / "wells"
DURATION = 6.0
#: off bottom, stick-slip, fast, a bit held by the rock
POINTS = [(0.0, 6.0), (30e3, 4.0), (60e3, 10.0), (120e3, 3.0)]
#: 30 elements, and a third of the preset's wall friction so that the bit breaks away within
#: the short runs under every law (the preset's string holds it for longer under slow laws).
COARSE = {"cell_time": 0.0, "cells": 30, "wall.mu_static": 0.1, "wall.mu_dynamic": 0.065}
ZETA = 498.25563273288  # N m s/rad: the drill pipe's impedance (the well scenarios' tuning)
CONTROLLERS = {
    "pd": {"controller": "pd", "pd.k1": 300.0, "pd.k2": ZETA, "pd.k3": 5 * ZETA},
    "softspeed": {"controller": "softspeed", "u0": 0.0, "softspeed.kp": 2 * ZETA,
                  "softspeed.ki": 3391.546},
    "ztorque": {"controller": "ztorque", "u0": 0.0, "ztorque.kp": 5 * ZETA,
                "ztorque.ki": 3391.546, "ztorque.impedance": ZETA, "ztorque.tau_f": 1.85},
    "pid+actuator": {"controller": "pid", "torque_limit": 40000.0,
                     "actuator.slew_rate": 2e5, "actuator.lag": 0.05, "actuator.delay": 0.02},
}
WALLS = {
    "threshold": {},  # the preset's (the anchor's law)
    "stribeck": {"wall.law": "karnopp_stribeck", "wall.stribeck_decay": 0.5},
    "coulomb": {"wall.law": "karnopp_coulomb", "bit.law": "karnopp_coulomb"},
}


def write_scenario(tmp_path, ctrl: dict, plant: dict | None = None, **extra) -> str:
    doc = {"name": "coarse_well_b", "params_file": str(WELLS / "aarsnes_shor_well_b.yaml"),
           "duration": DURATION, "control_period": 0.01,
           "plant": {**COARSE, **(plant or {})}, "controller": {"vd": 6.0, **ctrl}, **extra}
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return str(path)


def figures_of_single_run(sc, w, v):
    r = simulate(map_point(sc, w, v))
    sev = metrics.severity_index(r, DURATION)[1][-1]
    table, bit = metrics.final_speeds(r, DURATION)
    events = r.meta["n_bit_sticks"] + r.meta["n_bit_slips"]
    return (sev, metrics.steady_state_error(r, DURATION), metrics.peak_torque(r), table, bit,
            events)


def figures_of_lane(b, i):
    return (b.severity[i], b.ss_error[i], b.peak_torque[i], b.final_table_speed[i],
            b.final_bit_speed[i], b.n_events[i])


@pytest.mark.parametrize("ctrl, wall", [("pd", "threshold"), ("softspeed", "stribeck"),
                                        ("ztorque", "coulomb"), ("pid+actuator", "threshold")])
def test_well_lanes_equal_single_runs_bit_for_bit(tmp_path, ctrl, wall):
    sc = scenario_map(write_scenario(tmp_path, CONTROLLERS[ctrl], WALLS[wall]))
    assert sc.plant.mesh.cells == 30 and sc.controller.t_on == 0.0
    b = run_batch(sc, [p[0] for p in POINTS], [p[1] for p in POINTS])
    for i, (w, v) in enumerate(POINTS):
        got, want = figures_of_lane(b, i), figures_of_single_run(sc, w, v)
        # severity is inf where the bit never turns (0 mean speed): equal as floats too
        assert got == want, (ctrl, wall, w, v, got, want)
    assert b.n_events.sum() > 0  # some lane sticks and slips


def test_lanes_equal_the_stepper_over_uneven_intervals():
    """Held torques over intervals that are not whole physics steps (evenly split steps)."""
    sc_mesh = scenario_map(str(WELLS / "scenarios" / "well_b_softspeed_from_rest.yaml"))
    cfg = replace(sc_mesh.plant, cell_time=0.0, cells=24)
    mesh = replace(cfg, string=replace(cfg.string, wall=replace(
        cfg.string.wall, mu_static=0.1, mu_dynamic=0.065))).mesh
    wob, u = np.array([0.0, 40e3, 90e3]), np.array([18e3, 30e3, 45e3])
    lanes = DistributedLanes(mesh, wob=wob, max_step=1e-3)
    single = [DistributedStepper(mesh, max_step=1e-3) for _ in wob]
    t = 0.0
    for k in range(500):
        t += 0.0073  # 7.3 physics steps: 8 equal steps of 0.9125 ms each call
        uk = u * (0.6 + 0.6 * np.sin(k / 25.0))  # down to 0: a bit sticks again
        lanes.advance(t, uk)
        for s, w, ui in zip(single, wob.tolist(), uk.tolist()):
            s.advance(t, ui, w)
    for i, s in enumerate(single):
        assert np.array_equal(np.concatenate([lanes.phi[i], lanes.omega[i]]), s.x)
        assert (lanes.bit_mode[i], lanes.n_bit_sticks[i], lanes.n_bit_slips[i]) == (
            s.bit_mode, s.n_bit_sticks, s.n_bit_slips)
    assert lanes.n_substeps == single[0].n_substeps
    assert lanes.n_bit_slips.sum() > 0 and lanes.n_bit_sticks.sum() > 0


def test_scenario_map_of_a_well_scenario_with_a_start_law():
    """well_b_pd: the speed loop hands over to PD at 30 s in a single run; a map point runs
    PD from rest, at the grid's WOB (the schedule dropped), on the preset's 890 elements."""
    sc = scenario_map(str(WELLS / "scenarios" / "well_b_pd.yaml"), 40.0)
    v = sc.controller.values()
    assert sc.controller.law == "pd" and sc.controller.t_on == 0.0
    assert v["start_law"] == "none" and v["pd.k1"] == 300.0
    assert sc.plant.mesh.cells == 890 and sc.plant.wob == 0.0 and not sc.wob_schedule
    assert sc.duration == 40.0 and sc.control_mode == "sampled"
    assert scenario_map(str(WELLS / "scenarios" / "well_b_pd.yaml")).duration == 120.0


@pytest.mark.parametrize("name", ["well_b_stick_slip.yaml", "well_b_startup.yaml"])
def test_a_drive_only_well_scenario_is_refused(capsys, name):
    path = str(WELLS / "scenarios" / name)
    with pytest.raises(ConfigError, match="drive-only.*speed_loop"):
        scenario_map(path)
    assert main(["--scenario", path, "--wob", "10kN:20kN:2", "--vd", "4:8:2"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("drillstring-map: error:") and name in err and err.count("\n") == 1


def test_cli_controller_must_match_the_scenario(tmp_path, capsys):
    path = write_scenario(tmp_path, CONTROLLERS["pd"])
    assert main(["--scenario", path, "--controller", "pid"]) == 2
    assert "--controller pid" in capsys.readouterr().err


def test_cli_maps_a_well_as_run_batch_does(tmp_path, capsys):
    path = write_scenario(tmp_path, CONTROLLERS["softspeed"])
    table = tmp_path / "m.csv"
    rc = main(["--scenario", path, "--wob", "30kN:60kN:2", "--vd", "4:10:2",
               "--batch-size", "3", "--csv", str(table)])
    assert rc == 0
    out = capsys.readouterr().out
    assert "softspeed on coarse_well_b (distributed, 30 cells): 4 points" in out
    assert f"of {DURATION:g} s" in out  # the scenario's duration
    rows = list(csv.DictReader(table.open()))
    b = run_batch(scenario_map(path), [30e3, 30e3, 60e3, 60e3], [4.0, 10.0, 4.0, 10.0])
    for i, row in enumerate(rows):
        assert float(row["severity"]) == b.severity[i]
        assert float(row["peak_torque_Nm"]) == b.peak_torque[i]
