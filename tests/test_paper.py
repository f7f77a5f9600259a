"""The paper's reported results (Lin & Liu Figs. 2-5) and the closed-form steady state."""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from drillstring_control import PDController
from drillstring_sim import metrics
from drillstring_sim.scenario import preset
from drillstring_sim.simulate import simulate
from drillstring_sim.steady_state import pd_steady_state


@cache
def run(name: str):
    return simulate(preset(name))


def test_fig2_sustained_stick_slip():
    r = run("fig2_open_loop")
    # Several stick phases before 33 s (when Fig. 3 switches the PD law on), and still at the end.
    assert metrics.count_stick_phases(r, t_to=33.0) >= 4
    assert metrics.count_stick_phases(r, t_from=150.0) >= 2
    assert metrics.peak_bit_speed(r) == pytest.approx(3.5, abs=0.1)
    # The bit's peak is well above the table's (paper: "much greater").
    assert metrics.peak_bit_speed(r) > r.table_speed.max() + 0.5
    # The bit acceleration changes sign (Fig. 2b).
    acc = np.gradient(r.bit_speed, r.t)
    assert acc.max() > 1.0 and acc.min() < -1.0


def test_fig3_pd_suppresses_stick_slip():
    r = run("fig3_pd")
    assert metrics.peak_torque(r) == pytest.approx(8.5e3, abs=0.3e3)
    assert r.bit_speed[-1] == pytest.approx(5.26, abs=0.01)
    settle = metrics.settling_time(r, tol=0.01, t_from=33.0)
    assert 170.0 <= settle <= 230.0
    assert metrics.count_stick_phases(r, t_from=60.0) == 0


def test_fig5_wob_steps_slow_the_bit():
    r = run("fig5_wob_steps")
    at = {t: r.bit_speed[round(t / 0.01)] for t in (199.0, 349.0, 500.0)}
    model = preset("fig5_wob_steps").plant.model()
    pd = preset("fig5_wob_steps").controller.build()
    for t, wob in ((199.0, 30e3), (349.0, 20e3)):
        assert at[t] == pytest.approx(pd_steady_state(model, pd, wob).speed, abs=5e-3)
    assert at[199.0] > at[349.0] > at[500.0]
    # A small fluctuation at each step, no return of stick-slip.
    assert metrics.count_stick_phases(r, t_from=60.0) == 0


def test_closed_form_gives_paper_value(paper_model):
    assert pd_steady_state(paper_model, PDController(), 30e3).speed == pytest.approx(5.26, abs=5e-3)


@pytest.mark.slow
@pytest.mark.parametrize("law", ["karnopp_stribeck", "karnopp_coulomb"])
@pytest.mark.parametrize("wob", [30e3, 20e3, 10e3])
def test_simulated_steady_state_equals_closed_form(law, wob):
    """PD on from t = 0, from rest; after 700 s all disks turn at the closed-form speed."""
    sc = preset("fig3_pd")
    sc = replace(
        sc,
        duration=700.0,
        plant=replace(sc.plant, wob=wob, friction_law=law),
        controller=sc.controller.with_values({"t_on": 0.0}),
    )
    r = simulate(sc)
    ss = pd_steady_state(sc.plant.model(), sc.controller.build(), wob)
    assert r.bit_speed[-1] == pytest.approx(ss.speed, abs=1e-6)
    assert r.table_speed[-1] == pytest.approx(ss.speed, abs=1e-6)
    assert r.table_torque[-1] == pytest.approx(ss.torque, abs=1e-3)
    assert -r.twist[-1] == pytest.approx(ss.twist, abs=1e-6)
    # The PD law has no integral action: it cannot reach vd.
    assert ss.speed < sc.controller.reference
