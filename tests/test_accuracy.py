"""Two-path oracle: the fixed-step hybrid stepper against solve_ivp with exact events."""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from drillstring_sim.reference_run import reference_run
from drillstring_sim.scenario import preset
from drillstring_sim.simulate import simulate

SCENARIOS = ["fig2_open_loop", "fig3_pd", "fig5_wob_steps"]
#: Whole preset runs in continuous mode. Sampled mode has its own two-path oracle, tighter
#: (1e-7 rad/s) over 240 s of each preset, in tests/physics/test_expo.py: the sampled
#: reference restarts solve_ivp every control period, and repeating it over 500 s here cost a
#: minute of the suite for a looser bound.
MODES = ["continuous"]


def scenario(name: str, mode: str, physics_step: float | None = None):
    sc = preset(name).with_overrides(control_mode=mode)
    if physics_step is not None:
        sc = replace(sc, plant=replace(sc.plant, physics_step=physics_step))
    return sc


@cache
def reference(name: str, mode: str):
    return reference_run(scenario(name, mode), rtol=1e-10, atol=1e-10)


@cache
def ours(name: str, mode: str, physics_step: float | None = None):
    return simulate(scenario(name, mode, physics_step))


@pytest.mark.slow
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("name", SCENARIOS)
def test_bit_speed_within_1e3_of_reference(name, mode):
    t_ref, x_ref = reference(name, mode)
    r = ours(name, mode)
    np.testing.assert_array_equal(r.t, t_ref)
    err = np.max(np.abs(r.bit_speed - x_ref[:, -1]))
    assert err < 1e-3, f"max |Δω_b| = {err:.3g} rad/s"
    # Angles too (they integrate every speed error).
    assert np.max(np.abs(r.position - x_ref[:, :4])) < 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("name", SCENARIOS)
def test_halving_the_step_changes_results_by_less(name):
    mode = "continuous"
    _, x_ref = reference(name, mode)
    full = ours(name, mode)
    half = ours(name, mode, full.meta["physics_step"] / 2)
    change = np.max(np.abs(full.bit_speed - half.bit_speed))
    err_full = np.max(np.abs(full.bit_speed - x_ref[:, -1]))
    err_half = np.max(np.abs(half.bit_speed - x_ref[:, -1]))
    assert change < 1e-3
    assert err_half <= err_full * 1.01 + 1e-8


def test_sampled_converges_to_continuous_first_order():
    """Sampled control with the torque held: gap to continuous shrinks like the period."""
    base = preset("fig3_pd").with_overrides(duration=120.0)
    cont = simulate(base)
    gaps = []
    for period in (0.02, 0.01):
        sc = base.with_overrides(control_mode="sampled", control_period=period)
        sc = replace(sc, plant=replace(sc.plant, physics_step=period / 2))
        r = simulate(sc)
        gaps.append(np.max(np.abs(r.bit_speed - cont.bit_speed)))
    ratio = gaps[0] / gaps[1]
    assert 1.6 < ratio < 2.5, gaps
    assert gaps[1] < 5e-2
