"""Batched lanes equal single runs: the model functions over a lanes axis, BatchedStepper
against one HybridStepper per lane, and the stepper's public single-step API.

Two-path oracles. With numpy's ``exp`` in the single runs (``tests/lanes_oracle.py``) the
operations are the same and the comparison is bit for bit; the Coulomb law has no ``exp``
and is compared bit for bit as it is.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drillstring_common.errors import IntegrationError, ParameterError, UnknownNameError
from drillstring_sim.physics.batched import BATCHED_METHODS, BatchedStepper
from drillstring_sim.physics.friction import FRICTION_LAWS, FrictionParams, slip_coefficients
from drillstring_sim.physics.model import (
    SLIP_NEG,
    SLIP_POS,
    STICK,
    DrillStringModel,
    bit_torque,
    bit_torques,
    event_free,
    event_value,
    reaction_torque,
    rhs,
)
from drillstring_sim.physics.params import ChainParams, paper_chain, paper_friction
from drillstring_sim.physics.stepper import HybridStepper, held
from tests.lanes_oracle import exp_differs_somewhere, numpy_exp


def chain(n: int, scale: float = 1.0) -> ChainParams:
    """An n-disk chain unlike the paper's (heavier table, stiffer bottom)."""
    return ChainParams(
        inertia=tuple(scale * (900.0 - 90.0 * i) for i in range(n)),
        stiffness=tuple(800.0 + 60.0 * i for i in range(n - 1)),
        damping=tuple(140.0 + 15.0 * i for i in range(n - 1)),
        table_damping=380.0,
        bit_damping=95.0,
        bit_radius=0.11,
        disk_names=tuple(f"d{i}" for i in range(n)),
    )


CHAINS = {"paper": paper_chain(), "2-disk": chain(2), "3-disk": chain(3), "5-disk": chain(5)}
FRICTIONS = {
    "paper": paper_friction(),
    "gamma 0.3": FrictionParams(stribeck_decay=0.3),
    "gamma 2.5, mu .7/.3": FrictionParams(mu_static=0.7, mu_dynamic=0.3, stribeck_decay=2.5),
}

# Lanes: (WOB N, mean torque N·m, torque swing N·m, swing period s): stick-slip, nearly no
# WOB, backward sliding, heavy stick, drives that reverse.
LANES = [
    (30e3, 3450.0, 0.0, 1.0),
    (20e3, 3000.0, 800.0, 7.0),
    (1e3, 0.0, 2000.0, 3.0),
    (15e3, -2500.0, 500.0, 5.0),
    (50e3, 4000.0, 0.0, 1.0),
    (10e3, 0.0, 8000.0, 4.0),
    (40e3, 500.0, 9000.0, 3.0),
]


def torques(k: int, dt: float) -> np.ndarray:
    """The held torque of every lane on interval k, N·m."""
    return np.array([u + a * math.sin(2.0 * math.pi * k * dt / p) for _, u, a, p in LANES])


def run_both(model, method="rk4", max_step=0.01, dt=0.01, n=3000):
    """(batched x, modes, stepper), (single x, modes, steppers) after each of n intervals."""
    wob = np.array([w for w, *_ in LANES])
    lanes = len(LANES)
    x0 = np.zeros((lanes, 2 * model.n))
    b = BatchedStepper(model, x0, wob=wob, max_step=max_step, method=method)
    singles = [HybridStepper(model, row, wob=w, max_step=max_step, method=method)
               for row, w in zip(x0, wob.tolist())]
    bx, bm = np.empty((n, lanes, 2 * model.n)), np.empty((n, lanes), dtype=int)
    sx, sm = np.empty_like(bx), np.empty_like(bm)
    for k in range(n):
        u = torques(k, dt)
        b.advance((k + 1) * dt, u)
        bx[k], bm[k] = b.x, b.mode
        for i, s in enumerate(singles):
            s.advance((k + 1) * dt, held(u[i]), float(wob[i]))
            sx[k, i], sm[k, i] = s.x, s.mode
    return (bx, bm, b), (sx, sm, singles)


def assert_same(batched, single, exact=True, tol=0.0):
    (bx, bm, b), (sx, sm, singles) = batched, single
    if exact:
        np.testing.assert_array_equal(bx, sx)
        np.testing.assert_array_equal(bm, sm)
    else:
        assert np.max(np.abs(bx - sx)) <= tol
    assert b.n_events.tolist() == [s.n_events for s in singles]
    assert b.n_sticks.tolist() == [s.n_sticks for s in singles]
    assert b.n_slips.tolist() == [s.n_slips for s in singles]
    # The runs hold what the event path is for: sticks, break-aways, backward slides.
    assert b.n_sticks.sum() >= 1 and b.n_slips.sum() >= 2 and (bm == SLIP_NEG).any()
    assert b.n_event_steps.sum() >= b.n_sticks.sum()


@pytest.mark.parametrize("law", sorted(FRICTION_LAWS))
@pytest.mark.parametrize("chain_name", sorted(CHAINS))
def test_lanes_equal_single_runs_every_law_and_chain(law, chain_name):
    model = DrillStringModel(CHAINS[chain_name], paper_friction(), law)
    with numpy_exp():
        assert_same(*run_both(model))


@pytest.mark.parametrize("friction", sorted(FRICTIONS))
@pytest.mark.parametrize("method, max_step", [("rk4", 0.004), ("heun", 0.0025)])
def test_lanes_equal_single_runs_every_method_and_friction(method, max_step, friction):
    """Several base steps per interval (0.01 s split evenly), each method, γ and μ."""
    model = DrillStringModel(paper_chain(), FRICTIONS[friction], "karnopp_stribeck")
    with numpy_exp():
        assert_same(*run_both(model, method, max_step, n=1500))


def test_lanes_equal_single_runs_euler_sliding():
    """Euler on lanes that slide throughout (no events). With events, a single euler run
    stops at its first located break-away: there |T_r| = T_s to the float, the one-stage slide
    cannot move, and the stepper alternates stick and slip until 'more than 64 stick/slip
    events' (HybridStepper as it is on main, e.g. fig2_open_loop with integrator euler); the
    lanes take their event steps by that stepper and would stop the same way."""
    model = DrillStringModel(paper_chain(), paper_friction())
    x0 = np.zeros((4, 8))
    x0[:, 4:] = [[4.0] * 4, [6.0] * 4, [9.0] * 4, [3.0] * 4]
    wob = np.array([20e3, 30e3, 10e3, 5e3])
    b = BatchedStepper(model, x0, wob=wob, max_step=0.002, method="euler")
    singles = [HybridStepper(model, row, wob=w, max_step=0.002, method="euler")
               for row, w in zip(x0.tolist(), wob.tolist())]
    with numpy_exp():
        for k in range(500):
            u = np.array([6000.0, 8000.0, 4000.0, 3000.0]) + 500.0 * math.sin(0.1 * k)
            b.advance((k + 1) * 0.01, u)
            for i, st_i in enumerate(singles):
                st_i.advance((k + 1) * 0.01, held(u[i]), float(wob[i]))
                assert b.x[i].tolist() == st_i.x and b.mode[i] == st_i.mode
    assert b.n_events.sum() == 0 and b.mode.tolist() == [SLIP_POS] * 4


def test_coulomb_lanes_equal_single_runs_with_math_exp():
    """No exp in the law: the lanes equal the untouched single runs bit for bit."""
    model = DrillStringModel(chain(3), paper_friction(), "karnopp_coulomb")
    assert_same(*run_both(model))


def test_stribeck_lanes_with_math_exp_single_runs():
    """Untouched single runs (math.exp): the last-bit differences of exp stay at rounding
    level over 30 s of stick-slip (stated tolerance 1e-9 in rad and rad/s)."""
    batched, single = run_both(DrillStringModel(paper_chain(), paper_friction()))
    assert_same(batched, single, exact=False, tol=1e-9)
    if exp_differs_somewhere():  # on a machine with a SIMD exp the paths do differ
        assert not np.array_equal(batched[0], single[0])


# ---------------------------------------------------------------- the model functions


def _lane_setup(draw_n, lanes, seed):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-8.0, 8.0, (2 * draw_n, lanes))
    mode = rng.choice([STICK, SLIP_POS, SLIP_NEG], lanes)
    x[-1, mode == STICK] = rng.choice([0.0, 0.3], int(np.sum(mode == STICK)))
    return x, mode, rng.uniform(-9e3, 9e3, lanes), rng.uniform(0.0, 8e4, lanes)


@settings(max_examples=60, deadline=None, database=None)
@given(n=st.integers(2, 5), lanes=st.integers(1, 7), seed=st.integers(0, 2**32 - 1),
       law=st.sampled_from(sorted(FRICTION_LAWS)), gamma=st.floats(0.0, 5.0),
       scale=st.floats(0.2, 5.0))
def test_property_rhs_and_events_of_lanes_are_the_single_functions(n, lanes, seed, law, gamma,
                                                                   scale):
    model = DrillStringModel(chain(n, scale), FrictionParams(stribeck_decay=gamma), law)
    x, mode, u, wob = _lane_setup(n, lanes, seed)
    ts = model.static_torque(wob)
    with numpy_exp():
        for modes in (mode, mode.astype(float), mode.astype(np.int8)):
            got = rhs(0.0, x, u, wob, modes, model)
            g = event_value(x, modes, ts, model)
            free = event_free(g, modes)
            tr = reaction_torque(x, model)
            for i in range(lanes):
                xi = x[:, i].tolist()
                m = int(mode[i])
                want = rhs(0.0, xi, float(u[i]), float(wob[i]), m, model)
                assert [float(c[i]) for c in got] == want
                gi = event_value(xi, m, model.static_torque(float(wob[i])), model)
                assert float(g[i]) == gi and bool(free[i]) == event_free(gi, m)
                assert float(tr[i]) == reaction_torque(xi, model)


@pytest.mark.parametrize("law", sorted(FRICTION_LAWS))
def test_friction_laws_have_one_formula_for_floats_and_arrays(law):
    p = FrictionParams(mu_static=0.75, mu_dynamic=0.4, stribeck_decay=1.3)
    speed = np.linspace(0.0, 15.0, 3001)
    arr = slip_coefficients(law, speed, p)
    assert arr.shape == speed.shape and arr.flags.writeable
    scalar = np.array([FRICTION_LAWS[law](v, p) for v in speed.tolist()])
    with_np = np.array([FRICTION_LAWS[law](v, p, np) for v in speed.tolist()])
    np.testing.assert_array_equal(arr, with_np)  # numpy's exp: the same floats
    # math.exp: at most one unit in the last place of exp, so ~1e-16 relative
    np.testing.assert_allclose(arr, scalar, rtol=4e-16, atol=0.0)
    assert arr[0] == pytest.approx(0.75 if law == "karnopp_stribeck" else 0.4, abs=1e-15)


@pytest.mark.parametrize("law", sorted(FRICTION_LAWS))
def test_bit_torques_are_bit_torque_per_sample(law):
    model = DrillStringModel(chain(3), paper_friction(), law)
    x, mode, _, wob = _lane_setup(3, 50, seed=3)
    with numpy_exp():
        got = bit_torques(x.T, wob, mode.astype(np.int8), model)
        want = [bit_torque(x[:, i].tolist(), float(wob[i]), int(mode[i]), model)
                for i in range(50)]
    assert got.tolist() == want and got.shape == (50,)


def test_event_free_rule():
    g = np.array([-1.0, 0.0, 0.0, 1e-300, np.nan])
    mode = np.array([SLIP_POS, STICK, SLIP_NEG, STICK, SLIP_POS])
    assert event_free(g, mode).tolist() == [True, True, False, False, False]
    assert [event_free(float(a), int(m)) for a, m in zip(g, mode)] == [True, True, False,
                                                                       False, False]


# ---------------------------------------------------------------- HybridStepper.step


def test_step_is_one_base_step_of_advance(paper_model):
    a = HybridStepper(paper_model, [0.0] * 8, wob=30e3, max_step=0.01)
    b = HybridStepper(paper_model, [0.0] * 8, wob=30e3, max_step=0.01)
    for k in range(2000):  # across sticks and slips
        u = held(3450.0 + 2000.0 * math.sin(0.05 * k))
        t_end = (k + 1) * 0.01
        h = t_end - a.t  # the step advance takes
        a.advance(t_end, u, 30e3)
        b.step(h, u, 30e3)
        assert (a.x, a.mode) == (b.x, b.mode)
    assert a.n_events > 4
    assert (a.n_steps, a.n_events, a.n_sticks, a.n_slips, a.n_rhs) == (
        b.n_steps, b.n_events, b.n_sticks, b.n_slips, b.n_rhs)
    assert b.t == pytest.approx(20.0, abs=1e-9)


def test_set_state_then_step_continues_from_that_state(paper_model):
    ref = HybridStepper(paper_model, [0.0] * 8, wob=30e3, max_step=0.01)
    ref.advance(3.0, held(3450.0), 30e3)
    st = HybridStepper(paper_model, [0.0] * 8, wob=30e3, max_step=0.01)
    st.set_state(ref.t, ref.x, ref.mode)
    ref.advance(3.5, held(3450.0), 30e3)
    for _ in range(50):
        st.step(0.01, held(3450.0), 30e3)
    assert st.x == ref.x and st.mode == ref.mode


def test_set_state_holds_a_stuck_bit_and_checks(paper_model):
    st = HybridStepper(paper_model, [0.0] * 8, wob=30e3)
    st.set_state(2.0, [0.0] * 7 + [0.4], STICK)
    assert st.t == 2.0 and st.x[-1] == 0.0 and st.mode == STICK
    for args, needle in [((0.0, [0.0] * 6, STICK), "8 states"),
                         ((0.0, [math.inf] + [0.0] * 7, STICK), "finite"),
                         ((0.0, [0.0] * 8, 2), "mode"),
                         ((math.nan, [0.0] * 8, STICK), "t = nan")]:
        with pytest.raises(ParameterError, match=needle):
            st.set_state(*args)
    for h in (0.0, -0.01, math.inf):
        with pytest.raises(ParameterError, match="h = "):
            st.step(h, held(0.0), 30e3)


def test_step_reports_a_non_finite_state(paper_model):
    st = HybridStepper(paper_model, [0.0] * 7 + [1e308], wob=0.0, max_step=0.01)
    with pytest.raises(IntegrationError, match="non-finite"):
        for _ in range(10):
            st.step(0.01, held(1e308), 0.0)
    assert st.status == "failed"


# ---------------------------------------------------------------- BatchedStepper checks


@pytest.mark.parametrize(
    "kw, err, needle",
    [
        ({"method": "expo"}, UnknownNameError, "no batched form"),
        ({"x0": np.zeros((3, 6))}, ParameterError, "shape"),
        ({"x0": np.zeros(8)}, ParameterError, "shape"),
        ({"x0": np.full((3, 8), np.nan)}, ParameterError, "finite"),
        ({"wob": [1.0, -2.0, 3.0]}, ParameterError, "WOB"),
        ({"wob": [1.0, 2.0]}, ValueError, "broadcast"),
        ({"mode": [0, 1, 5]}, ParameterError, "mode"),
        ({"max_step": 0.0}, ParameterError, "max_step"),
    ],
)
def test_batched_bad_arguments(paper_model, kw, err, needle):
    args = {"x0": np.zeros((3, 8)), "wob": 1e4, **kw}
    with pytest.raises(err, match=needle):
        BatchedStepper(paper_model, **args)


def test_batched_time_and_input_checks(paper_model):
    b = BatchedStepper(paper_model, np.zeros((2, 8)), wob=[1e4, 2e4], max_step=0.01)
    b.advance(0.0, 100.0)
    assert b.t == 0.0 and b.n_steps == 0
    b.advance(0.1, [100.0, 200.0])
    assert b.t == 0.1 and b.n_steps == 10 and b.x.shape == (2, 8)
    with pytest.raises(ValueError):
        b.x[0, 0] = 1.0  # the states are read-only: replaced by the next advance
    with pytest.raises(ParameterError, match="before"):
        b.advance(0.05, 0.0)
    for bad in ([1.0, 2.0, 3.0], [math.nan, 0.0]):
        with pytest.raises(ParameterError, match="torque"):
            b.advance(0.2, bad)
    assert tuple(BATCHED_METHODS) == ("rk4", "heun", "euler")


def test_batched_diverging_lane_fails_the_run(paper_model):
    x0 = np.zeros((2, 8))
    x0[1, 4] = 1e306  # the table's damping torque overflows
    b = BatchedStepper(paper_model, x0, wob=1e4, max_step=0.01)
    with pytest.raises(IntegrationError, match="non-finite"):
        for k in range(50):
            b.advance(0.01 * (k + 1), 0.0)
    assert b.status == "failed" or b.t < 0.5
