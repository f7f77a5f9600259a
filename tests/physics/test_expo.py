"""The exponential method (``expo``): exactness on linear dynamics, events, fallback, sampling.

``expo`` integrates the chain's linear part exactly and collocates the scalar friction term
over steps of many base steps; these tests hold it to closed forms (``scipy.linalg.expm``),
to the solve_ivp reference, and to the Runge-Kutta path it falls back on.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import cache

import numpy as np
import pytest
import scipy.linalg

from drillstring_common.errors import ParameterError
from drillstring_common.measurement import Measurement
from drillstring_common.timebase import ns_to_s
from drillstring_control import ConstantTorque, PDController
from drillstring_sim.physics import DrillStringModel, _expo, paper_chain, paper_friction
from drillstring_sim.physics.model import SLIP_POS, STICK, reaction_torque
from drillstring_sim.physics.reference import ReferenceIntegrator
from drillstring_sim.physics.stepper import METHODS, AffineTorque, HybridStepper, held
from drillstring_sim.plant import Plant
from drillstring_sim.reference_run import reference_run
from drillstring_sim.scenario import preset
from drillstring_sim.simulate import simulate
from tests.physics.test_model import linear_matrix

PD = PDController(t_on=0.0)


def affine_matrix(model: DrillStringModel, law: AffineTorque) -> np.ndarray:
    """``[[A + e_t g / J_t, e_t u0 / J_t], [0, 0]]``: the frictionless chain under ``law``."""
    n2 = 2 * model.n
    a = linear_matrix(model)
    big = np.zeros((n2 + 1, n2 + 1))
    big[:n2, :n2] = a
    big[model.n, :n2] += np.array(law.gain_for(n2)) / model.chain.inertia[0]
    big[model.n, n2] = law.offset / model.chain.inertia[0]
    return big


def exact(model: DrillStringModel, law: AffineTorque, x0, t: float) -> np.ndarray:
    return (scipy.linalg.expm(affine_matrix(model, law) * t) @ np.append(x0, 1.0))[:-1]


# --------------------------------------------------------------------- linear exactness
X_SPIN = [0.3, 0.1, -0.2, 0.0, 1.0, 1.5, 1.0, 2.0]  # the bit keeps turning forward: no event


@pytest.mark.parametrize("max_step", [0.01, 0.0037, 0.05, 0.3])
@pytest.mark.parametrize("law", [held(0.0), held(1500.0), PD.affine_law(0.0, 4)],
                         ids=["free", "held", "pd"])
def test_frictionless_chain_is_exact_at_any_step(paper_model, max_step, law):
    """WOB = 0 leaves the chain linear: expo equals the matrix exponential to rounding."""
    s = HybridStepper(paper_model, X_SPIN, wob=0.0, max_step=max_step, method="expo")
    s.advance(10.0, law, 0.0)
    want = exact(paper_model, law, X_SPIN, 10.0)
    assert s.n_events == 0 and s.n_fallback == 0
    np.testing.assert_allclose(s.x, want, rtol=0, atol=1e-12 * (1 + np.abs(want).max()))


def test_grid_samples_are_exact(paper_model):
    law = PD.affine_law(0.0, 4)
    s = HybridStepper(paper_model, X_SPIN, wob=0.0, max_step=0.01, method="expo")
    g = s.advance_grid(25.0, law, 0.0, 1000)
    prop = scipy.linalg.expm(affine_matrix(paper_model, law) * 0.025)
    y = np.append(X_SPIN, 1.0)
    want = []
    for _ in range(1000):
        y = prop @ y
        want.append(y[:-1])
    np.testing.assert_allclose(g.x, want, rtol=0, atol=1e-10)
    assert np.all(g.mode == SLIP_POS) and list(g.x[-1]) == s.x and s.t == 25.0
    assert s.n_steps < 30  # 2500 base steps in a few matrix products


def test_coulomb_slip_is_exact(paper_model):
    """Constant slip friction is an affine input too: still exact while the bit slides."""
    model = DrillStringModel(paper_chain(), paper_friction(), "karnopp_coulomb")
    x0 = [0.0] * 4 + [6.0] * 4
    law = PD.affine_law(0.0, 4)
    s = HybridStepper(model, x0, wob=30e3, max_step=0.01, method="expo")
    s.advance(20.0, law, 30e3)
    friction = AffineTorque(law.gain, law.offset)  # bit friction as an offset on the bit row
    big = affine_matrix(model, friction)
    big[7, 8] = -0.45 * 30e3 * 0.15 / 450.0
    want = (scipy.linalg.expm(big * 20.0) @ np.append(x0, 1.0))[:-1]
    assert s.mode == SLIP_POS and s.n_fallback == 0
    np.testing.assert_allclose(s.x, want, rtol=0, atol=1e-10)


def test_constant_stribeck_curve_is_exact():
    """γ = 0 makes μ = μs at every speed: a constant friction term, integrated exactly."""
    fr = replace(paper_friction(), stribeck_decay=0.0)
    model = DrillStringModel(paper_chain(), fr)
    x0 = [0.0] * 4 + [6.0] * 4
    law = PD.affine_law(0.0, 4)
    s = HybridStepper(model, x0, wob=20e3, max_step=0.01, method="expo")
    s.advance(10.0, law, 20e3)
    big = affine_matrix(model, law)
    big[7, 8] = -0.8 * 20e3 * 0.15 / 450.0
    want = (scipy.linalg.expm(big * 10.0) @ np.append(x0, 1.0))[:-1]
    assert s.n_steps == 1 and s.n_fallback == 0
    np.testing.assert_allclose(s.x, want, rtol=0, atol=1e-10)


def test_large_angles_are_harmless(paper_model):
    """Angles are integrated relative to the bit's: a rigid offset of 1e4 rad changes the
    results by the rounding of the offset state itself (1e4 · 2e-16), not more."""
    law = PD.affine_law(0.0, 4)
    a = HybridStepper(paper_model, X_SPIN, wob=30e3, max_step=0.01, method="expo")
    shifted = [v + 1e4 for v in X_SPIN[:4]] + X_SPIN[4:]
    b = HybridStepper(paper_model, shifted, wob=30e3, max_step=0.01, method="expo")
    a.advance(50.0, law, 30e3)
    b.advance(50.0, law, 30e3)
    np.testing.assert_allclose(np.array(b.x[:4]) - 1e4, a.x[:4], rtol=0, atol=1e-10)
    np.testing.assert_allclose(b.x[4:], a.x[4:], rtol=0, atol=1e-10)


# --------------------------------------------------------------------- nonlinear accuracy
@pytest.mark.parametrize("law", [held(3450.0), PD.affine_law(0.0, 4),
                                 AffineTorque((-200.0, 0, 0, 0, -300.0, 0, 0, 0), 2500.0)],
                         ids=["held", "pd", "not-shift-invariant"])
def test_matches_reference_through_events(paper_model, law):
    """From rest through stick-slip: expo against solve_ivp at tight tolerance."""
    s = HybridStepper(paper_model, [0.0] * 8, wob=30e3, max_step=0.01, method="expo")
    ref = ReferenceIntegrator(paper_model, [0.0] * 8, wob=30e3, rtol=1e-12, atol=1e-12)
    for t in (7.0, 15.0, 40.0):
        s.advance(t, law, 30e3)
        ref.advance(t, law, 30e3)
        assert s.mode == ref.mode
        np.testing.assert_allclose(s.x, ref.x, rtol=0, atol=1e-7)
    assert s.n_steps < 400


def test_stick_event_located(paper_model):
    """A sliding bit stopped by friction sticks at a located event: its speed is exactly 0,
    at the same time and state as the reference integrator's event."""
    x0 = [0.0] * 7 + [1.0]
    s = HybridStepper(paper_model, x0, wob=30e3, max_step=0.01, method="expo")
    ref = ReferenceIntegrator(paper_model, x0, wob=30e3, rtol=1e-12, atol=1e-12)
    s.advance(2.0, held(0.0), 30e3)
    ref.advance(2.0, held(0.0), 30e3)
    assert s.mode == STICK == ref.mode and s.n_sticks == 1 and s.x[-1] == 0.0
    np.testing.assert_allclose(s.x, ref.x, rtol=0, atol=1e-9)
    phi_b = s.x[3]
    s.advance(4.0, held(0.0), 30e3)  # held: a stuck bit's angle does not drift by rounding
    assert s.x[3] == phi_b and s.x[-1] == 0.0


def test_break_away_located(paper_model):
    """A stuck bit breaks away where |T_r| reaches T_s; expo's stuck phase is exact."""
    s = HybridStepper(paper_model, [0.0] * 8, wob=30e3, max_step=0.01, method="expo")
    ref = ReferenceIntegrator(paper_model, [0.0] * 8, wob=30e3, rtol=1e-12, atol=1e-12)
    while s.mode == STICK:
        s.advance(s.t + 0.5, held(3450.0), 30e3)
    ref.advance(s.t, held(3450.0), 30e3)
    assert ref.mode == s.mode == SLIP_POS and ref.n_events == s.n_events == 1
    np.testing.assert_allclose(s.x, ref.x, rtol=0, atol=1e-9)


@pytest.mark.parametrize("method", ["rk4", "expo"])
@pytest.mark.parametrize("x", [[0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -0.00390625, 0.0],
                               [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, -4.359365787498193e-177, 0.0]])
def test_slide_from_rest_that_turns_back(paper_model, method, x):
    """Zero WOB, bit at rest with a small negative T_r: it starts sliding backwards and the
    string turns it round within the first step (for a tiny T_r, at once). The stop is that
    later zero of ω_b, or the bit slides forwards straight away; neither chatters at the
    start ("more than 64 events in one step", found by the energy property test). Zero WOB
    leaves the chain linear, so the result is the matrix exponential's."""
    s = HybridStepper(paper_model, x, wob=0.0, max_step=1e-2, method=method)
    s.advance(4.0, held(0.0), 0.0)
    want = scipy.linalg.expm(linear_matrix(paper_model) * 4.0) @ np.array(x)
    assert s.n_events <= 3
    np.testing.assert_allclose(s.x, want, rtol=0, atol=1e-8)


def test_wob_step_frees_stuck_bit(paper_model):
    x = [0.0, 0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # T_r = 2730 N·m
    s = HybridStepper(paper_model, x, wob=30e3, max_step=0.01, method="expo")
    assert s.mode == STICK  # T_s(30 kN) = 3600 N·m
    s.check_inputs(20e3)  # T_s(20 kN) = 2400 N·m < T_r
    assert s.mode == SLIP_POS
    ref = ReferenceIntegrator(paper_model, s.x, wob=20e3, rtol=1e-12, atol=1e-12)
    s.advance(3.0, held(0.0), 20e3)
    ref.advance(3.0, held(0.0), 20e3)
    assert s.mode == ref.mode
    np.testing.assert_allclose(s.x, ref.x, rtol=0, atol=1e-8)


# --------------------------------------------------------------------- fallback
def test_non_affine_input_falls_back_to_rk4(paper_model):
    """A plain callable has no affine form: expo takes exactly the rk4 steps instead."""
    def law(t, x):
        return min(4000.0, 3450.0 + 10.0 * math.sin(t))

    runs = {}
    for method in ("rk4", "expo"):
        s = HybridStepper(paper_model, [0.0] * 8, wob=30e3, max_step=0.01, method=method)
        s.advance(12.0, law, 30e3)
        runs[method] = s
    assert runs["expo"].x == runs["rk4"].x and runs["expo"].mode == runs["rk4"].mode
    assert runs["expo"].n_fallback == runs["expo"].n_steps == 1200


def test_saturated_pd_falls_back_in_simulate():
    """A torque limit makes the PD law non-affine: simulate still runs expo, on rk4 steps
    from the switch on, and agrees with the rk4 integrator."""
    sc = preset("fig3_pd").with_overrides(duration=40.0)
    sc = replace(sc, controller=sc.controller.with_values({"torque_limit": 5000.0}))
    assert sc.controller.build().affine_law(40.0, 4) is None
    ours = simulate(sc)
    rk = simulate(replace(sc, plant=replace(sc.plant, integrator="rk4")))
    assert ours.meta["n_fallback"] >= 700  # every base step after the switch at 33 s
    assert np.max(np.abs(ours.velocity - rk.velocity)) < 1e-6
    assert np.max(ours.table_torque) == 5000.0


# --------------------------------------------------------------------- accuracy, convergence
SCENARIOS = ["fig3_pd", "fig5_wob_steps"]


def short(name: str, mode: str, method: str, step: float = 0.01, duration: float = 240.0):
    sc = preset(name).with_overrides(control_mode=mode, duration=duration)
    if name == "fig5_wob_steps":
        sc = sc.with_overrides(wob_schedule=((120.0, 20e3), (180.0, 10e3)))
    return replace(sc, plant=replace(sc.plant, integrator=method, physics_step=step))


@cache
def short_reference(name: str, mode: str):
    return reference_run(short(name, mode, "rk4"), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
@pytest.mark.parametrize("method", ["rk4", "expo"])
@pytest.mark.parametrize("name", SCENARIOS)
def test_accuracy_against_reference(name, mode, method):
    t_ref, x_ref = short_reference(name, mode)
    r = simulate(short(name, mode, method))
    np.testing.assert_array_equal(r.t, t_ref)
    err = np.max(np.abs(r.bit_speed - x_ref[:, -1]))
    # rk4 at 10 ms: ~1e-8; expo: the reference's own error (~1e-9).
    assert err < {"rk4": 1e-7, "expo": 2e-8}[method], f"max |Δω_b| = {err:.3g} rad/s"
    assert np.max(np.abs(r.position - x_ref[:, :4])) < 1e-6


@pytest.mark.parametrize("name", SCENARIOS)
def test_expo_does_not_depend_on_its_step(name):
    """Halving (and quartering) the base step changes expo's results only at the level of
    its error tolerance: it is not a step-size-limited method."""
    runs = [simulate(short(name, "continuous", "expo", step)) for step in (0.01, 0.005, 0.0025)]
    for other in runs[1:]:
        assert np.max(np.abs(other.bit_speed - runs[0].bit_speed)) < 1e-8
        assert np.max(np.abs(other.position - runs[0].position)) < 1e-8


def test_off_grid_breakpoint():
    """A switch between publish times (t_on = 10.005 s): the interval driver reaches the
    switch on its own, records the grid on either side with the right branch of the law,
    and agrees with the reference, which integrates up to the switch exactly."""
    sc = preset("fig3_pd").with_overrides(duration=30.0)
    sc = replace(sc, controller=sc.controller.with_values({"t_on": 10.005}))
    _, x_ref = reference_run(sc, rtol=1e-12, atol=1e-12)
    r = simulate(sc)
    assert np.max(np.abs(r.bit_speed - x_ref[:, -1])) < 2e-8
    assert r.table_torque[1000] == 3450.0  # t = 10.00 s: before the switch
    m = Measurement.from_state(list(r.position[1001]) + list(r.velocity[1001]))
    assert r.table_torque[1001] == pytest.approx(sc.controller.build().law(m), abs=1e-9)


def test_result_does_not_depend_on_the_cache(paper_model):
    """Cached operators are pure: a cold run gives the same floats as a warm one."""
    sc = short("fig5_wob_steps", "continuous", "expo", duration=150.0)
    warm = simulate(sc)
    _expo.clear_cache()
    cold = simulate(sc)
    np.testing.assert_array_equal(warm.velocity, cold.velocity)
    np.testing.assert_array_equal(warm.bit_torque, cold.bit_torque)


def test_simulate_result_contents_match_rk4():
    """The interval driver records what the per-period driver did: same grid, same torque
    conventions, modes and WOB; values agree to the integrators' accuracy."""
    sc = short("fig5_wob_steps", "continuous", "expo", duration=200.0)
    ours = simulate(sc)
    rk = simulate(replace(sc, plant=replace(sc.plant, integrator="rk4")))
    np.testing.assert_array_equal(ours.t, rk.t)
    np.testing.assert_array_equal(ours.wob, rk.wob)
    np.testing.assert_array_equal(ours.mode, rk.mode)
    np.testing.assert_array_equal(ours.drive_torque, ours.table_torque)
    np.testing.assert_allclose(ours.table_torque, rk.table_torque, rtol=0, atol=1e-4)
    np.testing.assert_allclose(ours.bit_torque, rk.bit_torque, rtol=0, atol=1e-4)
    assert ours.table_torque[3299] == 3450.0 and ours.table_torque[0] == 3450.0
    assert ours.meta["integrator"] == "expo" and ours.meta["n_steps"] < 1000


# --------------------------------------------------------------------- sampled / live stepping
def test_plant_per_period_equals_simulate_sampled():
    """The live plant steps Plant one control period at a time; with expo it must give
    the offline sampled run's floats exactly (a lockstep rig compares bit for bit)."""
    sc = preset("fig3_pd").with_overrides(control_mode="sampled", duration=45.0)
    r = simulate(sc)
    plant = Plant(sc.plant)
    ctrl = sc.controller.build()
    for k in range(len(r.t)):
        x = plant.state
        assert x == r.position[k].tolist() + r.velocity[k].tolist()
        assert plant.sample().bit_torque == r.bit_torque[k]
        u = ctrl.update(ns_to_s(k * 10**7), 0.01, Measurement.from_state(x))
        assert u == r.table_torque[k]
        plant.set_torque(u)
        plant.advance(ns_to_s((k + 1) * 10**7))


def test_sampled_hold_is_affine_and_fast():
    sc = preset("fig3_pd").with_overrides(control_mode="sampled", duration=60.0)
    r = simulate(sc)
    assert r.meta["n_fallback"] <= r.meta["n_events"]  # rk4 only for the event steps


# --------------------------------------------------------------------- API
def test_affine_torque():
    law = AffineTorque((1.0, 0.0, 0.0, -1.0, -2.0, 0.0, 0.0, -3.0), 10.0)
    x = [2.0, 0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 1.0]
    assert law(0.0, x) == 10.0 + 2.0 - 0.5 - 2.0 - 3.0
    assert AffineTorque((0.0,) * 8, 5.0) == held(5.0) and held(5.0).gain == ()
    assert held(5.0)(1.0, x) == 5.0 and held(5.0).gain_for(8) == (0.0,) * 8
    with pytest.raises(ParameterError, match="gain"):
        AffineTorque((math.nan,), 0.0)
    with pytest.raises(ParameterError, match="offset"):
        AffineTorque((), math.inf)
    with pytest.raises(ParameterError, match="8"):
        law.gain_for(6)


def test_pd_affine_law_equals_command():
    rng = np.random.default_rng(3)
    c = PDController(t_on=33.0)
    on, off = c.affine_law(33.0, 4), c.affine_law(10.0, 4)
    for _ in range(20):
        x = rng.normal(size=8).tolist()
        m = Measurement.from_state(x)
        assert on(40.0, x) == pytest.approx(c.command(40.0, m), rel=1e-14, abs=1e-9)
        assert off(10.0, x) == c.command(10.0, m) == 3450.0
    assert PDController(torque_limit=100.0).affine_law(1.0, 4) is None
    assert PDController(torque_limit=100.0, t_on=5.0).affine_law(1.0, 4) == held(100.0)
    assert ConstantTorque(12.0).affine_law(0.0, 3) == held(12.0)


def test_grid_api_checks(paper_model):
    s = HybridStepper(paper_model, X_SPIN, wob=0.0, max_step=0.01, method="expo")
    with pytest.raises(ParameterError, match="output times"):
        s.advance_grid(1.0, held(0.0), 0.0, 0)
    with pytest.raises(ParameterError, match="out holds"):
        s.advance_grid(1.0, held(0.0), 0.0, 5, s.advance_grid(0.5, held(0.0), 0.0, 4))
    g = s.advance_grid(s.t, held(0.0), 0.0, 3)  # dt == 0: the current state, n times
    assert np.all(g.x == np.array(s.x))
    with pytest.raises(ParameterError, match="expo_tol"):
        HybridStepper(paper_model, X_SPIN, wob=0.0, method="expo", expo_tol=0.0)
    with pytest.raises(ParameterError, match="gain"):
        s.advance(1.0, AffineTorque((1.0, 2.0), 0.0), 0.0)
    assert "expo" in METHODS


def test_grid_equals_advance_for_rk4(paper_model):
    """For a fixed-step method the grid API is the same integration, sampled."""
    a = HybridStepper(paper_model, [0.0] * 8, wob=30e3, max_step=0.01)
    b = HybridStepper(paper_model, [0.0] * 8, wob=30e3, max_step=0.01)
    g = a.advance_grid(8.0, held(3450.0), 30e3, 400)
    for k in range(400):
        b.advance((k + 1) * 0.02, held(3450.0), 30e3)
        np.testing.assert_allclose(g.x[k], b.x, rtol=0, atol=1e-12)
        assert g.mode[k] == b.mode
    assert reaction_torque(a.x, paper_model) == pytest.approx(reaction_torque(b.x, paper_model))
