"""The equations of motion: closed-form oracles, energy, purity."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from drillstring_sim.physics import DrillStringModel, paper_chain, paper_friction
from drillstring_sim.physics.model import (
    SLIP_NEG,
    SLIP_POS,
    STICK,
    bit_torque,
    classify_mode,
    energy,
    reaction_torque,
    rhs,
)
from drillstring_sim.physics.params import ChainParams
from drillstring_sim.physics.stepper import HybridStepper, held


def linear_matrix(model: DrillStringModel) -> np.ndarray:
    """The chain's A matrix with no friction (WOB = 0), built from J, C, K as paper eq. 1."""
    c = model.chain
    n = c.n_disks
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    for i, (k, d) in enumerate(zip(c.stiffness, c.damping)):
        K[i:i + 2, i:i + 2] += k * np.array([[1, -1], [-1, 1]])
        C[i:i + 2, i:i + 2] += d * np.array([[1, -1], [-1, 1]])
    C[0, 0] += c.table_damping
    C[-1, -1] += c.bit_damping
    Jinv = np.diag(1.0 / np.array(c.inertia))
    return np.block([[np.zeros((n, n)), np.eye(n)], [-Jinv @ K, -Jinv @ C]])


def test_rhs_matches_matrix_form_when_sliding_without_friction(paper_model):
    rng = np.random.default_rng(1)
    A = linear_matrix(paper_model)
    for _ in range(20):
        x = rng.normal(size=8)
        x[-1] = abs(x[-1]) + 0.1
        got = rhs(0.0, x, 0.0, 0.0, SLIP_POS, paper_model)
        np.testing.assert_allclose(got, A @ x, rtol=1e-12, atol=1e-12)


def test_single_spring_damper_free_response():
    """Two equal disks, one spring-damper, no ground damping, no friction: the twist is a
    damped oscillator with ωn² = k (1/J1 + 1/J2), ζ ωn = c (1/J1 + 1/J2) / 2."""
    j, k, c = 2.0, 50.0, 1.0
    chain = ChainParams((j, j), (k,), (c,), 0.0, 0.0, 0.1, ("a", "b"))
    model = DrillStringModel(chain, paper_friction())
    wn2 = k * 2 / j
    a = c * 2 / j / 2
    wd = np.sqrt(wn2 - a * a)
    x0 = [0.1, -0.1, 0.0, 1e-3]  # initial twist 0.2 rad, bit sliding
    st_ = HybridStepper(model, x0, wob=0.0, max_step=1e-3)
    t_end = 2.0
    st_.advance(t_end, held(0.0), 0.0)
    twist0 = 0.2
    rel_speed0 = -1e-3
    # q'' + 2a q' + wn² q = 0, q(0) = twist0, q'(0) = rel_speed0
    q = np.exp(-a * t_end) * (
        twist0 * np.cos(wd * t_end) + (rel_speed0 + a * twist0) / wd * np.sin(wd * t_end)
    )
    assert st_.x[0] - st_.x[1] == pytest.approx(q, abs=1e-9)
    # The mean speed is conserved (no ground damping): momentum (J ω1 + J ω2) constant, up to
    # the zeroing of the bit speed at each located reversal (event_tol 1e-10 s × |ω̇| ~ 1e-10).
    assert st_.x[2] + st_.x[3] == pytest.approx(1e-3, abs=1e-9)
    assert st_.n_events >= 3


def test_modal_frequencies_against_eigvals(paper_model):
    """Free response of the frictionless chain equals expm(A t) x0 (its modes are eigvals(A))."""
    A = linear_matrix(paper_model)
    lam = np.linalg.eigvals(A)
    # Under-damped modes exist: that is why the string winds up past the static torque.
    assert np.any(np.abs(lam.imag) > 0.1)
    x0 = np.array([0.3, 0.1, -0.2, 0.0, 0.0, 0.5, 0.0, 2.0])
    st_ = HybridStepper(paper_model, x0, wob=0.0, max_step=1e-2)
    st_.advance(10.0, held(0.0), 0.0)
    expected = scipy.linalg.expm(A * 10.0) @ x0
    np.testing.assert_allclose(st_.x, expected, rtol=0, atol=1e-8)


def test_stick_holds_bit(paper_model):
    x = [0.5, 0.2, 0.1, 0.0, 1.0, 0.5, 0.2, 0.0]
    d = rhs(0.0, x, 100.0, 30e3, STICK, paper_model)
    assert d[3] == 0.0 and d[7] == 0.0
    assert bit_torque(x, 30e3, STICK, paper_model) == reaction_torque(x, paper_model)


def test_classify_mode(paper_model):
    ts = paper_model.static_torque(30e3)
    assert ts == pytest.approx(0.8 * 30e3 * 0.15)
    at_rest = [0.0] * 8
    assert classify_mode(at_rest, 30e3, paper_model) == STICK
    wound = [0.0, 0.0, 5.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # kb * 5 rad = 4550 N·m > 3600
    assert classify_mode(wound, 30e3, paper_model) == SLIP_POS
    assert classify_mode([0, 0, 0, 0, 0, 0, 0, -1.0], 30e3, paper_model) == SLIP_NEG


@pytest.mark.parametrize("law, mu_at_5", [("karnopp_stribeck", 0.45 + 0.35 * np.exp(-4.5)),
                                          ("karnopp_coulomb", 0.45)])
def test_slip_torque_laws(law, mu_at_5):
    m = DrillStringModel(paper_chain(), paper_friction(), law)
    assert m.slip_torque(5.0, 30e3) == pytest.approx(mu_at_5 * 30e3 * 0.15, rel=1e-14)
    assert m.slip_torque(-5.0, 30e3) == m.slip_torque(5.0, 30e3)


states = st.lists(st.floats(-10, 10, allow_nan=False), min_size=8, max_size=8)


@settings(max_examples=200, deadline=None, database=None)
@given(x=states, u=st.floats(-1e4, 1e4), wob=st.floats(0, 6e4),
       mode=st.sampled_from([STICK, SLIP_POS, SLIP_NEG]))
def test_property_rhs_is_pure(paper_model, x, u, wob, mode):
    before_model = copy.deepcopy(paper_model)
    xs = list(x)
    a = rhs(1.0, xs, u, wob, mode, paper_model)
    b = rhs(1.0, xs, u, wob, mode, paper_model)
    assert a == b
    assert xs == list(x)
    assert paper_model == before_model


@settings(max_examples=40, deadline=None, database=None)
@given(
    x=st.lists(st.floats(-3, 3, allow_nan=False), min_size=8, max_size=8),
    wob=st.sampled_from([0.0, 10e3, 30e3]),
    law=st.sampled_from(["karnopp_stribeck", "karnopp_coulomb"]),
)
def test_property_unforced_energy_never_rises(x, wob, law):
    """With no drive torque, dampers and rock friction only dissipate: E(t) is non-increasing,
    through stick and slip events alike."""
    model = DrillStringModel(paper_chain(), paper_friction(), law)
    st_ = HybridStepper(model, x, wob=wob, max_step=1e-2)
    e_prev = energy(st_.x, model)
    scale = max(e_prev, 1.0)
    for k in range(1, 201):
        st_.advance(k * 0.02, held(0.0), wob)
        e = energy(st_.x, model)
        assert e <= e_prev + 1e-9 * scale
        e_prev = e
