"""Bit-speed observer from surface signals: errors against the true bit speed on Well B.

The plant runs the ``well_b_softspeed`` scenario (stick-slip under a stiff speed loop, cured
by SoftSpeed from 30 s); the observer gets only the top-drive speed and surface torque every
10 ms, and the WOB. Bounds are about twice the errors measured by
``benchmarks/observer_errors.py`` (model = plant: rms 0.19 rad/s in stick-slip, 0.016 after
the cure; the naive "bit = top drive" estimate: 9.3 and 0.23). To keep the suite short, the
runs started late stop at 90 s (window 60-90 s: rms 0.025 started at 20 s; with the rock
trim 0.045, the trim at 1.2496 by then).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from drillstring_common.errors import ParameterError
from drillstring_sim.physics.friction import FrictionParams
from drillstring_sim.wells.observer import BitSpeedObserver
from drillstring_sim.wells.scenarios import load_well_scenario, run_well_scenario

SCENARIO = (Path(__file__).resolve().parents[2] / "config" / "wells" / "scenarios"
            / "well_b_softspeed.yaml")
WOB = 60e3
STICK_SLIP, CURED, CURED_SHORT = (10.0, 30.0), (60.0, 120.0), (60.0, 90.0)

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def scenario():
    return load_well_scenario(SCENARIO)


@pytest.fixture(scope="module")
def run(scenario):
    return run_well_scenario(scenario)


def _estimate(run, string, start=0.0, stop=None, **kw):
    obs = BitSpeedObserver(string, wob=WOB, **kw)
    est = np.full(len(run.t), np.nan)
    scale = np.full(len(run.t), np.nan)
    end = len(run.t) if stop is None else round(stop / 0.01) + 1
    for k in range(round(start / 0.01), end):
        e = obs.update(run.t[k], run.top_drive_speed[k], run.surface_torque[k])
        est[k], scale[k] = e.bit_speed, e.rock_scale
    return est, scale


def _err(run, est, window):
    w = (run.t >= window[0]) & (run.t < window[1])
    e = est[w] - run.bit_speed[w]
    return math.sqrt(float(np.mean(e * e))), float(np.abs(e).max())


def test_the_scenario_stick_slips_then_is_cured(run):
    w = (run.t >= STICK_SLIP[0]) & (run.t < STICK_SLIP[1])
    assert np.mean(run.mode[w] == 0) > 0.2 and run.bit_speed[w].max() > 2.0 * 10.47
    assert np.all(run.mode[run.t >= CURED[0]] != 0)
    assert np.ptp(run.bit_speed[run.t >= 90.0]) < 1.0


def test_observer_tracks_stick_slip_and_the_cure(run, scenario):
    est, scale = _estimate(run, scenario.plant.string)
    rms, mx = _err(run, est, STICK_SLIP)
    naive, _ = _err(run, run.top_drive_speed, STICK_SLIP)
    assert rms < 0.4 and mx < 2.0 and rms < 0.05 * naive
    rms, mx = _err(run, est, CURED)
    assert rms < 0.04 and mx < 0.3
    assert np.nanmax(np.abs(scale - 1.0)) < 0.05  # the right model needs no trim


def test_a_coarser_model_still_tracks(run, scenario):
    est, _ = _estimate(run, scenario.plant.string, cell_time=2e-3)
    assert _err(run, est, STICK_SLIP)[0] < 0.5
    assert _err(run, est, CURED)[0] < 0.04


def test_started_mid_run_it_converges(run, scenario):
    est, _ = _estimate(run, scenario.plant.string, start=20.0, stop=CURED_SHORT[1])
    assert _err(run, est, CURED_SHORT)[0] < 0.04


def test_rock_trim_corrects_a_wrong_bit_model(scenario):
    st = scenario.plant.string
    f = st.bit.friction
    rough = replace(st, bit=replace(st.bit, friction=FrictionParams(
        1.25 * f.mu_static, 1.25 * f.mu_dynamic, f.stribeck_decay, f.stick_band)))
    run = run_well_scenario(replace(scenario, duration=CURED_SHORT[1]),
                            plant=replace(scenario.plant, string=rough))
    est_off, _ = _estimate(run, st, start=50.0, adapt_gain=0.0)
    est_on, scale = _estimate(run, st)
    off, on = _err(run, est_off, CURED_SHORT)[0], _err(run, est_on, CURED_SHORT)[0]
    assert off > 1.0            # a 25 % rock-torque error biases the copy's bit speed
    assert on < 0.08 and on < 0.1 * off
    assert scale[-1] == pytest.approx(1.25, rel=0.02)


def test_update_contract(scenario):
    obs = BitSpeedObserver(scenario.plant.string, wob=WOB)
    a = obs.update(0.0, 0.0, 0.0)
    assert a.bit_speed == 0.0 and a.t == 0.0
    b = obs.update(0.01, 0.1, 500.0)
    assert obs.update(0.01, 0.1, 500.0) is b  # same time: the same estimate
    with pytest.raises(ParameterError, match="before the observer's time"):
        obs.update(0.005, 0.1, 500.0)
    with pytest.raises(ParameterError, match="surface_torque"):
        obs.update(0.02, 0.1, math.nan)
    with pytest.raises(ParameterError, match="wob"):
        obs.set_wob(-1.0)
    obs.reset()
    assert obs.update(5.0, 0.0, 0.0).t == 5.0


def test_steady_start_carries_the_measured_torque(scenario):
    # started on a rotating string, the copy's twist carries the measured surface torque
    obs = BitSpeedObserver(scenario.plant.string, wob=0.0, cell_time=2e-3)
    e = obs.update(0.0, 4.0, 15000.0)
    s = obs.stepper
    assert s.surface_torque == pytest.approx(15000.0)
    assert e.bit_speed == 4.0 and e.model_surface_speed == 4.0
