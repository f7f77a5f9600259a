"""The hybrid stepper: argument checks, convergence order, events, time handling."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from drillstring_common.errors import ParameterError, UnknownNameError
from drillstring_sim.physics import DrillStringModel, paper_chain, paper_friction
from drillstring_sim.physics.model import SLIP_POS, STICK, reaction_torque
from drillstring_sim.physics.stepper import RK_METHODS, HybridStepper, held
from tests.physics.test_model import linear_matrix

X0 = [0.3, 0.1, -0.2, 0.0, 0.0, 0.5, 0.0, 2.0]


@pytest.mark.parametrize(
    "kw, err, needle",
    [
        ({"method": "rk45"}, UnknownNameError, "rk4"),
        ({"max_step": 0.0}, ParameterError, "max_step"),
        ({"max_step": math.nan}, ParameterError, "max_step"),
        ({"event_tol": -1.0}, ParameterError, "event_tol"),
        ({"mode": 7}, ParameterError, "mode"),
    ],
)
def test_bad_arguments(paper_model, kw, err, needle):
    with pytest.raises(err, match=needle):
        HybridStepper(paper_model, X0, wob=0.0, **kw)


def test_bad_state(paper_model):
    with pytest.raises(ParameterError, match="8 states"):
        HybridStepper(paper_model, [0.0] * 6, wob=0.0)
    with pytest.raises(ParameterError, match="finite"):
        HybridStepper(paper_model, [math.nan] + [0.0] * 7, wob=0.0)


def test_time_semantics(paper_model):
    s = HybridStepper(paper_model, X0, wob=0.0, max_step=0.01)
    s.advance(0.0, held(0.0), 0.0)  # dt == 0: nothing happens
    assert s.t == 0.0 and s.x == X0 and s.n_steps == 0
    s.advance(0.1, held(0.0), 0.0)
    assert s.t == 0.1 and s.n_steps == 10
    with pytest.raises(ParameterError, match="before"):  # dt < 0: time never runs back
        s.advance(0.05, held(0.0), 0.0)


@pytest.mark.parametrize("method", sorted(RK_METHODS))
def test_convergence_order(paper_model, method):
    """Halving the step divides the error by about 2^order (frictionless chain vs expm).

    (``expo`` is exact here at any step: see tests/physics/test_expo.py.)"""
    A = linear_matrix(paper_model)
    exact = scipy.linalg.expm(A * 2.0) @ np.array(X0)
    errs = []
    order = RK_METHODS[method][1]
    base = {"euler": 2e-3, "heun": 1e-2, "rk4": 5e-2}[method]
    for h in (base, base / 2):
        s = HybridStepper(paper_model, X0, wob=0.0, max_step=h, method=method)
        s.advance(2.0, held(0.0), 0.0)
        errs.append(np.max(np.abs(np.array(s.x) - exact)))
    ratio = errs[0] / errs[1]
    assert 2 ** order * 0.8 < ratio < 2 ** order * 1.25, (errs, ratio)


def test_stick_event_located_not_waited_for(paper_model):
    """A sliding bit slowed by friction sticks at an event: its speed is exactly 0 afterwards
    (a fixed step would never land inside |ω| < ζ = 1e-6), and it stays put."""
    x0 = [0.0] * 7 + [1.0]  # bit sliding at 1 rad/s, string relaxed
    s = HybridStepper(paper_model, x0, wob=30e3, max_step=0.01)
    assert s.mode == SLIP_POS
    s.advance(2.0, held(0.0), 30e3)
    assert s.mode == STICK and s.n_sticks == 1
    assert s.x[-1] == 0.0
    phi_b = s.x[3]
    s.advance(4.0, held(0.0), 30e3)
    assert s.x[3] == phi_b and s.x[-1] == 0.0


def test_break_away_at_static_torque(paper_model):
    """A stuck bit breaks away when |T_r| reaches T_s = μs WOB Rb, located to event_tol."""
    s = HybridStepper(paper_model, [0.0] * 8, wob=30e3, max_step=0.01)
    assert s.mode == STICK
    ts = paper_model.static_torque(30e3)
    while s.mode == STICK:
        before = (list(s.x), s.t)
        s.advance(s.t + 0.01, held(3450.0), 30e3)
    # Re-integrate the last step finely: the crossing of T_s happens inside it.
    fine = HybridStepper(paper_model, before[0], t0=before[1], wob=30e3, max_step=1e-5,
                         mode=STICK)
    while fine.mode == STICK:
        last = fine.t
        fine.advance(fine.t + 1e-5, held(3450.0), 30e3)
    assert abs(reaction_torque(fine.x, paper_model)) >= ts - 1e-3
    assert before[1] < last < s.t


def test_wob_step_frees_stuck_bit(paper_model):
    x = [0.0, 0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # T_r = 910 * 3 = 2730 N·m
    s = HybridStepper(paper_model, x, wob=30e3, max_step=0.01)
    assert s.mode == STICK  # 2730 < T_s(30 kN) = 3600
    s.check_inputs(20e3)  # T_s(20 kN) = 2400 < 2730
    assert s.mode == SLIP_POS


def test_coulomb_law_runs_and_sticks():
    model = DrillStringModel(paper_chain(), paper_friction(), "karnopp_coulomb")
    s = HybridStepper(model, [0.0] * 8, wob=30e3, max_step=0.01)
    s.advance(60.0, held(3450.0), 30e3)
    assert s.n_slips >= 1
