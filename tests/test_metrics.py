"""Metrics on synthetic results whose answers are known by construction."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from drillstring_common.errors import ParameterError
from drillstring_sim import metrics as M
from drillstring_sim.result import SLIP_NEG, SLIP_POS, STICK, SimResult

NAMES = ("rotary_table", "drill_pipe", "drill_collar", "bit")


def make_result(
    t,
    bit,
    table=None,
    *,
    mode=None,
    wob=None,
    torque=None,
    vd=None,
) -> SimResult:
    """A 4-disk result with the given table/bit speeds; positions integrate the speeds."""
    t = np.asarray(t, dtype=float)
    bit = np.broadcast_to(np.asarray(bit, dtype=float), t.shape).copy()
    table = bit.copy() if table is None else np.broadcast_to(np.asarray(table, float), t.shape)
    vel = np.column_stack([table, 0.5 * (table + bit), 0.5 * (table + bit), bit])
    pos = np.zeros_like(vel)
    if len(t) > 1:
        pos[1:] = np.cumsum(0.5 * (vel[1:] + vel[:-1]) * np.diff(t)[:, None], axis=0)
    n = len(t)
    if mode is None:
        mode = np.where(bit > 0, SLIP_POS, np.where(bit < 0, SLIP_NEG, STICK))
    return SimResult(
        t=t,
        position=pos,
        velocity=vel,
        table_torque=np.zeros(n) if torque is None else np.asarray(torque, float),
        bit_torque=np.zeros(n),
        wob=np.full(n, 30e3) if wob is None else np.asarray(wob, float),
        mode=np.asarray(mode, dtype=np.int8),
        disk_names=NAMES,
        vd=vd,
    )


def grid(t_end: float, dt: float) -> np.ndarray:
    """Uniform grid 0, dt, ..., t_end built from integers (no accumulated rounding)."""
    return np.arange(round(t_end / dt) + 1) * dt


# ------------------------------------------------------------------------------------------
# validation
# ------------------------------------------------------------------------------------------


# A result is checked once, when it is made: every metric and plot then trusts it.


def test_empty_result_rejected():
    with pytest.raises(ValueError, match="empty"):
        make_result(np.zeros(0), np.zeros(0))


@pytest.mark.parametrize("field", ["table_torque", "bit_torque", "wob", "mode", "drive_torque"])
def test_mismatched_lengths_rejected(field):
    r = make_result(grid(1.0, 0.1), 1.0)
    r = dataclasses.replace(r, drive_torque=np.asarray(r.table_torque))
    M.summary(r, final_window_s=0.5, severity_window_s=0.5)  # consistent: accepted
    with pytest.raises(ValueError, match=f"r.{field}"):
        dataclasses.replace(r, **{field: np.asarray(getattr(r, field))[:-1]})


def test_position_velocity_shape_mismatch_rejected():
    r = make_result(grid(1.0, 0.1), 1.0)
    with pytest.raises(ValueError, match="r.position"):
        dataclasses.replace(r, position=r.position[:-1])
    with pytest.raises(ValueError, match="r.velocity"):
        dataclasses.replace(r, velocity=r.velocity[:-1], position=r.position[:-1])


def test_non_increasing_time_rejected():
    with pytest.raises(ValueError, match="strictly increasing"):
        make_result(np.array([0.0, 1.0, 1.0, 2.0]), 1.0)


@pytest.mark.parametrize(
    "call",
    [
        lambda r: M.final_speeds(r, window_s=11.0),
        lambda r: M.severity_index(r, window_s=10.5),
        lambda r: M.steady_state_error(r, window_s=20.0),
        lambda r: M.settling_time(r, quantity="bit", window_s=11.0),
        lambda r: M.final_speeds(r, window_s=0.0),
        lambda r: M.final_speeds(r, window_s=math.nan),
    ],
)
def test_bad_windows_name_window_s(call):
    r = make_result(grid(10.0, 0.1), 1.0, vd=6.0)
    with pytest.raises(ValueError, match="window_s"):
        call(r)


def test_window_equal_to_run_is_allowed():
    r = make_result(grid(10.0, 0.1), 2.0)
    assert M.final_speeds(r, window_s=10.0) == pytest.approx((2.0, 2.0))
    ts, ssi = M.severity_index(r, window_s=10.0)
    assert ts.tolist() == [pytest.approx(10.0)] and ssi.tolist() == [0.0]


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"t_from": 5.0, "t_to": 4.0}, "t_from"), ({"t_from": 20.0}, "t_from")],
)
def test_bad_time_spans(kwargs, name):
    r = make_result(grid(10.0, 0.1), 1.0)
    with pytest.raises(ValueError, match=name):
        M.peak_bit_speed(r, **kwargs)


# ------------------------------------------------------------------------------------------
# peaks and final values
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("t_from", "t_to", "speed", "torque"),
    [
        # bit = t on [0, 10]; torque = -2 t (peak |u| at the span's end)
        (None, None, 10.0, 20.0),
        (2.0, 5.0, 5.0, 10.0),
        (None, 3.0, 3.0, 6.0),
        (7.0, None, 10.0, 20.0),
        (4.0, 4.0, 4.0, 8.0),
    ],
)
def test_peaks_over_spans(t_from, t_to, speed, torque):
    t = grid(10.0, 0.5)
    r = make_result(t, t, torque=-2.0 * t)
    assert M.peak_bit_speed(r, t_from, t_to) == pytest.approx(speed)
    assert M.peak_torque(r, t_from, t_to) == pytest.approx(torque)


def test_final_speeds_average_the_tail():
    # table 6 throughout; bit 0 until t = 80 s, then 5.26: the last 10 s see only 5.26.
    t = grid(100.0, 0.1)
    bit = np.where(t >= 80.0, 5.26, 0.0)
    r = make_result(t, bit, table=6.0, vd=6.0)
    assert M.final_speeds(r) == pytest.approx((6.0, 5.26))
    # A 40 s window: 401 samples, of which the last 201 (t >= 80) are 5.26.
    assert M.final_speeds(r, window_s=40.0)[1] == pytest.approx(5.26 * 201 / 401)
    assert M.steady_state_error(r) == pytest.approx(6.0 - 5.26)


def test_steady_state_error_needs_vd():
    r = make_result(grid(20.0, 0.1), 5.0)
    with pytest.raises(ValueError, match="vd"):
        M.steady_state_error(r)


# ------------------------------------------------------------------------------------------
# settling time
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("amp", "tau", "tol"),
    [(1.0, 2.0, 0.01), (3.0, 5.0, 0.01), (0.5, 1.0, 0.05)],
)
def test_settling_time_of_exponential_sync_error(amp, tau, tol):
    # table − bit = amp·exp(−t/τ) drops into the band at t* = τ ln(amp/tol) and stays: the
    # settling time is the first grid sample at or after t*.
    dt = 0.01
    t = grid(60.0, dt)
    bit = np.full_like(t, 4.0)
    r = make_result(t, bit, table=bit + amp * np.exp(-t / tau))
    t_star = tau * math.log(amp / tol)
    expected = t[np.searchsorted(t, t_star)]
    assert M.settling_time(r, tol) == pytest.approx(expected)


def test_settling_time_of_bit_ramp_relative_to_final_value():
    # bit = min(t, 5): the final value is 5; with dt = 0.25 and tol = 0.1 the last sample out of
    # band is t = 4.75 (error 0.25), so the bit settles at t = 5.0.
    t = grid(30.0, 0.25)
    r = make_result(t, np.minimum(t, 5.0), table=5.0)
    assert M.settling_time(r, tol=0.1, quantity="bit") == 5.0
    # The sync error (table 5 − bit) is the same signal here.
    assert M.settling_time(r, tol=0.1) == 5.0


def test_settling_time_special_cases():
    t = grid(30.0, 0.5)
    # Always in band: the first sample at or after t_from.
    r = make_result(t, 3.0)
    assert M.settling_time(r) == 0.0
    assert M.settling_time(r, t_from=7.2) == 7.5
    # Out of band at the last sample: never settles.
    r = make_result(t, 3.0, table=np.where(t >= 29.0, 4.0, 3.0))
    assert math.isnan(M.settling_time(r))
    # In band only for the last 2 s: settles at 28 s, unless hold_s asks for more.
    r = make_result(t, 3.0, table=np.where(t < 28.0, 4.0, 3.0))
    assert M.settling_time(r) == 28.0
    assert M.settling_time(r, hold_s=2.0) == 28.0
    assert math.isnan(M.settling_time(r, hold_s=2.5))


def test_settling_time_rejects_bad_options():
    r = make_result(grid(30.0, 0.5), 3.0)
    with pytest.raises(ValueError, match="quantity"):
        M.settling_time(r, quantity="torque")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="tol"):
        M.settling_time(r, tol=-1.0)
    with pytest.raises(ValueError, match="hold_s"):
        M.settling_time(r, hold_s=-1.0)


# ------------------------------------------------------------------------------------------
# severity index
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("mean", "amp", "period", "window"),
    [
        (4.0, 2.0, 10.0, 20.0),
        (4.0, 2.0, 10.0, 10.0),
        (5.0, 4.0, 5.0, 20.0),
        (1.0, 0.1, 2.0, 6.0),
    ],
)
def test_severity_of_sine_is_amplitude_over_mean(mean, amp, period, window):
    # ω = m + a sin(2πt/T), dt = T/400 so the crest (t = T/4) and trough (3T/4) are samples.
    # A window of whole periods contains both: ω_max − ω_min = 2a. Its trapezoidal mean is the
    # sum of one sample per step over whole periods (the equal endpoints count half each), and
    # the sum of sin over a whole period of equally spaced samples is 0, so ω_mean = m exactly.
    # SSI = 2a / (2m) = a/m, e.g. 2/4 = 0.5 for the first row.
    dt = period / 400
    t = grid(3 * period + window, dt)
    r = make_result(t, mean + amp * np.sin(2 * np.pi * t / period))
    ts, ssi = M.severity_index(r, window_s=window)
    m = round(window / dt)
    assert len(ts) == len(t) - m
    assert ts[0] == pytest.approx(window)
    np.testing.assert_array_equal(ts, t[m:])
    np.testing.assert_allclose(ssi, amp / mean, rtol=1e-9)


def test_severity_of_constant_speed_is_zero():
    r = make_result(grid(50.0, 0.1), 5.26)
    _, ssi = M.severity_index(r)
    np.testing.assert_array_equal(ssi, 0.0)


def test_severity_of_stuck_bit_is_inf():
    # ω_mean = 0 in every window: defined as +inf (no forward progress), never NaN.
    t = grid(40.0, 0.1)
    bit = np.where(t < 30.0, 0.0, 1.0)
    _, ssi = M.severity_index(make_result(t, bit), window_s=20.0)
    assert np.isinf(ssi[0]) and ssi[0] > 0
    assert np.all(np.isfinite(ssi[t[200:] > 30.05]))
    assert not np.any(np.isnan(ssi))


def test_severity_matches_brute_force_windows():
    rng = np.random.default_rng(7)
    t = grid(10.0, 0.05)
    bit = 1.0 + rng.random(t.size)
    ts, ssi = M.severity_index(make_result(t, bit), window_s=1.5)
    win = np.lib.stride_tricks.sliding_window_view(bit, 31)  # 30 steps = 1.5 s
    mean = (win.sum(axis=1) - 0.5 * (win[:, 0] + win[:, -1])) / 30
    np.testing.assert_allclose(ssi, (win.max(axis=1) - win.min(axis=1)) / (2 * mean))
    np.testing.assert_array_equal(ts, t[30:])


def test_severity_requires_uniform_sampling():
    t = grid(30.0, 0.1)
    t[5] += 0.03
    with pytest.raises(ValueError, match="uniform"):
        M.severity_index(make_result(t, 1.0))


def test_severity_window_shorter_than_a_step_rejected():
    with pytest.raises(ValueError, match="window_s"):
        M.severity_index(make_result(grid(30.0, 0.1), 1.0), window_s=0.04)


@settings(max_examples=60, deadline=None, database=None)
@given(
    speeds=arrays(np.float64, st.integers(12, 120), elements=st.floats(0.05, 20.0)),
    c=st.floats(1e-3, 1e3),
    steps=st.integers(1, 11),
)
def test_severity_is_scale_invariant_and_nonnegative(speeds, c, steps):
    t = np.arange(speeds.size) * 0.1
    window = steps * 0.1
    _, s1 = M.severity_index(make_result(t, speeds), window_s=window)
    _, s2 = M.severity_index(make_result(t, c * speeds), window_s=window)
    assert np.all(s1 >= 0)
    np.testing.assert_allclose(s2, s1, rtol=1e-9, atol=1e-12)


# ------------------------------------------------------------------------------------------
# stick phases
# ------------------------------------------------------------------------------------------

S, P, N = STICK, SLIP_POS, SLIP_NEG


@pytest.mark.parametrize(
    ("mode", "phases"),
    [
        ([P, S, S, P, P, S, P, S], [(1.0, 2.0), (5.0, 5.0), (7.0, 7.0)]),
        ([S, S, P, N, S, S, S, P], [(0.0, 1.0), (4.0, 6.0)]),
        ([P, P, N, P], []),
        ([S, S, S], [(0.0, 2.0)]),
        ([S], [(0.0, 0.0)]),
    ],
)
def test_stick_phases_from_mode(mode, phases):
    t = np.arange(len(mode), dtype=float)
    r = make_result(t, 1.0, mode=mode)
    assert M.stick_phases(r) == phases
    assert M.count_stick_phases(r) == len(phases)


def test_count_stick_phases_by_start_time():
    t = np.arange(8, dtype=float)
    r = make_result(t, 1.0, mode=[P, S, S, P, P, S, P, S])  # phases start at 1, 5, 7 s
    assert [M.count_stick_phases(r, t_to=x) for x in (0.0, 1.0, 4.9, 5.0, 7.0)] == [0, 1, 1, 2, 3]
    assert M.count_stick_phases(r, t_from=2.0) == 2  # the phase begun at 1 s is not counted


def test_stick_phases_from_speed_when_mode_is_guessed():
    # A bag's mode is never STICK; classify by |ω_b| <= speed_tol instead.
    t = np.arange(6, dtype=float)
    bit = np.array([1.0, 1e-9, 0.0, 2.0, -1e-8, 3.0])
    r = make_result(t, bit, mode=np.full(6, P))
    assert M.stick_phases(r) == []
    assert M.stick_phases(r, speed_tol=1e-6) == [(1.0, 2.0), (4.0, 4.0)]


# ------------------------------------------------------------------------------------------
# summary
# ------------------------------------------------------------------------------------------


def _controlled_run(vd):
    # Stick-slip until 30 s (bit 0 / 8 rad/s square wave, table 4), then both at 5.26 rad/s.
    t = grid(100.0, 0.1)
    slip = (np.floor(t / 2.0) % 2 == 1) & (t < 30.0)
    bit = np.where(t < 30.0, np.where(slip, 8.0, 0.0), 5.26)
    table = np.where(t < 30.0, 4.0, 5.26)
    mode = np.where(bit > 0, P, S)
    torque = np.where(t < 30.0, 3450.0, -8500.0)
    return make_result(t, bit, table, mode=mode, torque=torque, vd=vd)


def test_summary_fields_and_table():
    r = _controlled_run(vd=6.0)
    before = {k: np.copy(getattr(r, k)) for k in ("t", "velocity", "position", "mode")}
    m = M.summary(r)
    assert m.duration == pytest.approx(100.0)
    assert m.peak_bit_speed == 8.0
    assert m.peak_torque == 8500.0
    assert (m.final_table_speed, m.final_bit_speed) == pytest.approx((5.26, 5.26))
    assert m.settling_time == pytest.approx(30.0)
    assert m.settling_time_bit == pytest.approx(30.0)
    assert m.steady_state_error == pytest.approx(0.74)
    assert m.severity_final == pytest.approx(0.0)
    assert m.severity_max > 0.9
    assert m.n_stick_phases == 8  # stuck on [0,2), [4,6), ..., [28,30)
    d = m.as_dict()
    assert set(d) == {f.name for f in dataclasses.fields(M.Metrics)}
    assert d["peak_torque"] == 8500.0
    table = m.format_table()
    for text in ("rad/s", "kN·m", "8.5", "5.26", "0.74", "peak bit speed", " s"):
        assert text in table
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.peak_torque = 0.0  # type: ignore[misc]
    for k, v in before.items():  # metrics are pure: the result is untouched
        np.testing.assert_array_equal(getattr(r, k), v)


def test_summary_without_vd():
    m = M.summary(_controlled_run(vd=None))
    assert m.steady_state_error is None
    assert "n/a" in m.format_table()


# ---------------------------------------------------------------- array forms (lanes)


@settings(max_examples=40, deadline=None, database=None)
@given(lanes=st.integers(1, 6), n=st.integers(30, 400), seed=st.integers(0, 2**32 - 1),
       sev_window=st.floats(0.05, 0.29), fin_window=st.floats(0.01, 0.29))
def test_array_forms_equal_the_result_functions_lane_by_lane(lanes, n, seed, sev_window,
                                                             fin_window):
    """severity_series / trailing_mean of a (lanes, n) array equal severity_index /
    final_speeds of each lane's own result, float for float (one code path)."""
    rng = np.random.default_rng(seed)
    t = grid(0.001 * (n - 1), 0.001)
    bit = rng.uniform(-1.0, 6.0, (lanes, n))
    table = rng.uniform(0.0, 6.0, (lanes, n))
    sev_window = min(sev_window, float(t[-1]))
    fin_window = min(fin_window, float(t[-1]))
    t_end, ssi = M.severity_series(t, bit, sev_window)
    mean_bit = M.trailing_mean(t, bit, fin_window)
    mean_table = M.trailing_mean(t, table, fin_window)
    assert ssi.shape == (lanes, len(t_end)) and mean_bit.shape == (lanes,)
    for i in range(lanes):
        r = make_result(t, bit[i], table[i])
        t_r, ssi_r = M.severity_index(r, sev_window)
        assert np.array_equal(t_r, t_end) and np.array_equal(ssi_r, ssi[i])
        assert M.final_speeds(r, fin_window) == (mean_table[i], mean_bit[i])


def test_array_forms_check_their_arguments():
    t = grid(1.0, 0.01)
    with pytest.raises(ParameterError, match="last axis"):
        M.trailing_mean(t, np.zeros((2, 50)), 0.5)
    with pytest.raises(ParameterError, match="non-finite"):
        M.severity_series(t, np.full(len(t), np.nan), 0.5)
    with pytest.raises(ParameterError, match="strictly increasing"):
        M.trailing_mean(t[::-1], np.zeros(len(t)), 0.5)
    with pytest.raises(ParameterError, match="window_s"):
        M.severity_series(t, np.ones(len(t)), 2.0)
    # A trailing window over the tail of a longer run: the same samples as over the run.
    w = np.sin(t) + 2.0
    assert M.trailing_mean(t[60:], w[60:], 0.3) == M.trailing_mean(t, w, 0.3)
