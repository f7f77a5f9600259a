"""The measures themselves (see :mod:`drillstring_sim.metrics`)."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from scipy.ndimage import maximum_filter1d, minimum_filter1d

from drillstring_common.errors import ParameterError
from drillstring_sim.result import STICK, SimResult, check_times

# Relative / absolute tolerance on the sample period for "uniform sampling". The absolute part
# admits nanosecond-rounded bag timestamps.
_DT_RTOL = 1e-6
_DT_ATOL = 2e-9


def _check_series(t, values, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(t, values) for the array forms: ``values`` (..., n) finite, sampled at ``t`` (n,)."""
    t = check_times(t)
    v = np.asarray(values, dtype=float)
    if v.ndim < 1 or v.shape[-1] != t.shape[0]:
        raise ParameterError(
            f"{name} has shape {v.shape}: its last axis must be the {t.shape[0]} samples of t"
        )
    if not np.all(np.isfinite(v)):
        raise ParameterError(f"{name} contains non-finite values")
    return t, v


def _check_positive(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0:
        raise ParameterError(f"{name} must be a positive finite number, got {value!r}")
    return value


def _duration(r: SimResult) -> float:
    return float(r.t[-1] - r.t[0])


def _check_window(name: str, window_s: float, t: np.ndarray) -> float:
    window_s = _check_positive(name, window_s)
    duration = float(t[-1] - t[0])
    # A window equal to the run, up to rounding of the time grid, is allowed.
    if window_s > duration * (1 + 1e-9) + 1e-12:
        raise ParameterError(
            f"{name}={window_s!r} s is longer than the run ({duration!r} s from t={t[0]!r})"
        )
    return window_s


def _span(t: np.ndarray, t_from: float | None, t_to: float | None) -> slice:
    """Index slice of the samples with ``t_from <= t <= t_to`` (None = run start / end)."""
    t = np.asarray(t)
    lo_t = float(t[0]) if t_from is None else float(t_from)
    hi_t = float(t[-1]) if t_to is None else float(t_to)
    for name, v in (("t_from", lo_t), ("t_to", hi_t)):
        if math.isnan(v):
            raise ParameterError(f"{name} must not be NaN")
    if lo_t > hi_t:
        raise ParameterError(f"t_from={lo_t!r} s is after t_to={hi_t!r} s")
    lo = int(np.searchsorted(t, lo_t, side="left"))
    hi = int(np.searchsorted(t, hi_t, side="right"))
    if lo >= hi:
        raise ParameterError(
            f"no samples in [t_from, t_to] = [{lo_t!r}, {hi_t!r}] s "
            f"(run covers [{t[0]!r}, {t[-1]!r}] s)"
        )
    return slice(lo, hi)


def _uniform_dt(t: np.ndarray) -> float:
    t = np.asarray(t, dtype=float)
    if t.shape[0] < 2:
        raise ParameterError("t needs at least two samples for a windowed measure")
    dts = np.diff(t)
    dt = float(np.median(dts))
    dev = float(np.max(np.abs(dts - dt)))
    if dev > _DT_RTOL * dt + _DT_ATOL:
        raise ParameterError(
            f"r.t is not uniformly sampled (median step {dt!r} s, largest deviation {dev!r} s); "
            "resample the result onto a uniform grid first"
        )
    return dt


def peak_bit_speed(r: SimResult, t_from: float | None = None, t_to: float | None = None) -> float:
    """Largest (signed) bit speed over ``t_from <= t <= t_to``.

    Parameters
    ----------
    r : SimResult
        The run.
    t_from, t_to : float, optional, s
        Absolute time span, inclusive; ``None`` means the start / end of the run.

    Returns
    -------
    float, rad/s
        ``max(r.bit_speed)`` over the span (the paper's "bit peak ≈ 3.5 rad/s" of Fig. 2).
    """
    return float(np.max(r.bit_speed[_span(r.t, t_from, t_to)]))


def peak_torque(r: SimResult, t_from: float | None = None, t_to: float | None = None) -> float:
    """Largest magnitude of the table (control) torque over ``t_from <= t <= t_to``.

    Parameters as :func:`peak_bit_speed`.

    Returns
    -------
    float, N·m
        ``max(|r.table_torque|)`` over the span (the paper's ≈ 8.5 kN·m of Fig. 3b).
    """
    return float(np.max(np.abs(np.asarray(r.table_torque)[_span(r.t, t_from, t_to)])))


def final_speeds(r: SimResult, window_s: float = 10.0) -> tuple[float, float]:
    """Mean table and bit speeds over the last ``window_s`` seconds.

    Parameters
    ----------
    r : SimResult
        The run.
    window_s : float, s
        Length of the trailing window; the samples with ``t >= t[-1] - window_s`` are averaged
        (plain sample mean). Must be positive and no longer than the run.

    Returns
    -------
    (table, bit) : tuple of float, rad/s
    """
    return (float(trailing_mean(r.t, r.table_speed, window_s)),
            float(trailing_mean(r.t, r.bit_speed, window_s)))


def trailing_mean(t, values, window_s: float = 10.0):
    """Mean of ``values`` over the last ``window_s`` seconds: the array form of
    :func:`final_speeds`.

    Parameters
    ----------
    t : (n,) float array, s
        Sample times, strictly increasing.
    values : (..., n) float array
        Samples at ``t`` on the last axis (finite); leading axes are independent series
        (lanes of a batch of runs on one grid).
    window_s : float, s
        Length of the trailing window; the samples with ``t >= t[-1] - window_s`` are
        averaged (plain sample mean). Must be positive and no longer than ``t`` spans.

    Returns
    -------
    float array of shape ``values.shape[:-1]`` (0-d for 1-D values), in the values' unit
    """
    t, v = _check_series(t, values, "values")
    window_s = _check_window("window_s", window_s, t)
    return np.mean(v[..., _span(t, float(t[-1]) - window_s, None)], axis=-1)


def settling_time(
    r: SimResult,
    tol: float = 0.01,
    t_from: float = 0.0,
    *,
    quantity: Literal["sync", "bit"] = "sync",
    window_s: float = 10.0,
    hold_s: float = 0.0,
) -> float:
    """First time after which a tracking error stays within ``tol`` until the end of the run.

    Let ``e(t)`` be the error selected by ``quantity``:

    * ``"sync"`` (default): ``e = table_speed - bit_speed``, the loss of synchronisation between
      table and bit (zero once stick-slip is gone and the string rotates rigidly);
    * ``"bit"``: ``e = bit_speed - ω_final`` where ``ω_final`` is the mean bit speed over the
      last ``window_s`` seconds (:func:`final_speeds`).

    Over the samples with ``t >= t_from``, the settling time is the time of the first sample of
    the final uninterrupted run of samples with ``|e| <= tol``: from that sample on, every sample
    is within the band. It is measured on the sample grid (no interpolation, resolution one
    sample period) and is an absolute time of ``r.t``. Special cases:

    * every sample from ``t_from`` on is within the band: the first sample time ``>= t_from``;
    * the last sample is outside the band: ``NaN`` (never settled);
    * the settled stretch lasts less than ``hold_s`` seconds before the run ends: ``NaN``
      (guards against an oscillation that happens to be in band at its last samples).

    Parameters
    ----------
    r : SimResult
        The run.
    tol : float, rad/s
        Half-width of the band; positive.
    t_from : float, s
        Ignore samples before this absolute time (e.g. the controller switch-on time).
    quantity : {"sync", "bit"}
        Which error to test, see above.
    window_s : float, s
        Trailing window defining ``ω_final`` for ``quantity="bit"`` (unused for ``"sync"``).
    hold_s : float, s
        Minimum settled duration before the end of the run; ``0`` (default) accepts any.

    Returns
    -------
    float, s
        Settling time, or ``NaN`` if the error never settles.
    """
    tol = _check_positive("tol", tol)
    hold_s = float(hold_s)
    if not math.isfinite(hold_s) or hold_s < 0:
        raise ParameterError(f"hold_s must be a finite number >= 0, got {hold_s!r}")
    if quantity == "sync":
        e = r.table_speed - r.bit_speed
    elif quantity == "bit":
        _, w_final = final_speeds(r, window_s)
        e = r.bit_speed - w_final
    else:
        raise ParameterError(f"quantity must be 'sync' or 'bit', got {quantity!r}")
    s = _span(r.t, t_from, None)
    t = np.asarray(r.t)[s]
    out = np.abs(e[s]) > tol
    if not out.any():
        ts = float(t[0])
    elif out[-1]:
        return math.nan
    else:
        last_out = int(np.flatnonzero(out)[-1])
        ts = float(t[last_out + 1])
    if float(r.t[-1]) - ts < hold_s:
        return math.nan
    return ts


def steady_state_error(r: SimResult, window_s: float = 10.0) -> float:
    """Desired minus final bit speed, ``vd - ω_bit,final``.

    Parameters
    ----------
    r : SimResult
        The run; ``r.vd`` must be set (a controller ran).
    window_s : float, s
        Trailing window of :func:`final_speeds`.

    Returns
    -------
    float, rad/s
        Positive when the bit runs slower than ``vd`` (the PD law's offset: 6 − 5.26 in Fig. 4).

    Raises
    ------
    ParameterError
        If ``r.vd`` is None.
    """
    if r.vd is None:
        raise ParameterError(
            "r.vd is None: steady_state_error needs the controller's desired speed vd"
        )
    _, w_bit = final_speeds(r, window_s)
    return float(r.vd) - w_bit


def severity_index(r: SimResult, window_s: float = 20.0) -> tuple[np.ndarray, np.ndarray]:
    """Stick-slip severity of the bit speed over a trailing sliding window.

    For each sample ``k`` whose trailing window is full, with the window covering the
    ``m + 1`` samples ``k - m .. k`` (``m = round(window_s / dt)``, so it spans exactly
    ``m·dt ≈ window_s`` seconds and ends at ``t[k]``)::

        SSI[k] = (ω_max - ω_min) / (2 ω_mean)

    where ``ω_max`` and ``ω_min`` are the largest and smallest bit-speed samples in the window and
    ``ω_mean`` is the time mean of the bit speed over the window (trapezoidal rule, i.e. the
    integral of the piecewise-linear signal divided by ``m·dt``; for a sampled periodic signal
    over a whole number of periods this is the exact cycle mean).

    Conventions:

    * ``SSI = 0`` for a constant speed; ``SSI = 1`` when the speed swings from 0 to twice its
      mean (the classic stick-slip threshold); for ``ω = a0 + a sin(2πt/T)`` and a window of
      whole periods ``SSI = a / a0``.
    * Where ``ω_mean <= 0`` (the bit made no forward progress on average over the window: a
      full stick, or net backward rotation) ``SSI = +inf``, the worst possible severity. No
      NaN is produced.
    * The index is invariant to scaling the speed by ``c > 0`` and ``>= 0`` whenever
      ``ω_mean > 0``.

    Parameters
    ----------
    r : SimResult
        The run; ``r.t`` must be uniformly sampled.
    window_s : float, s
        Window length; at least one sample period and no longer than the run.

    Returns
    -------
    t : (n - m,) float array, s
        Window end times, ``r.t[m:]`` (the first full window onwards).
    ssi : (n - m,) float array, dimensionless
        Severity index at each window end.

    Raises
    ------
    ParameterError
        If sampling is not uniform, or ``window_s`` is shorter than a sample period or longer
        than the run.
    """
    return severity_series(r.t, r.bit_speed, window_s)


def severity_series(t, speed, window_s: float = 20.0) -> tuple[np.ndarray, np.ndarray]:
    """The severity index of speeds sampled at ``t``: the array form of
    :func:`severity_index` (same windows, conventions and errors).

    Parameters
    ----------
    t : (n,) float array, s
        Sample times, uniformly spaced.
    speed : (..., n) float array, rad/s
        Speeds at ``t`` on the last axis (finite); leading axes are independent series
        (lanes of a batch of runs on one grid).
    window_s : float, s
        Window length; at least one sample period and no longer than ``t`` spans.

    Returns
    -------
    t : (n - m,) float array, s
        Window end times, ``t[m:]``.
    ssi : (..., n - m) float array, dimensionless
    """
    t, w = _check_series(t, speed, "speed")
    window_s = _check_window("window_s", window_s, t)
    dt = _uniform_dt(t)
    n = len(t)
    m = min(round(window_s / dt), n - 1)
    if m < 1:
        raise ParameterError(f"window_s={window_s!r} s is shorter than the sample period {dt!r} s")
    size = m + 1
    # Centred filters whose windows lie fully inside the data; shifting by (m - size // 2)
    # turns them into trailing windows ending at sample k (boundary mode never matters).
    k = np.arange(m, n)
    c = k - m + size // 2
    w_max = maximum_filter1d(w, size, axis=-1)[..., c]
    w_min = minimum_filter1d(w, size, axis=-1)[..., c]
    cum = np.concatenate((np.zeros(w.shape[:-1] + (1,)),
                          np.cumsum(0.5 * (w[..., 1:] + w[..., :-1]), axis=-1)), axis=-1)
    w_mean = (cum[..., k] - cum[..., k - m]) / m
    ssi = np.full(w_mean.shape, np.inf)
    pos = w_mean > 0
    ssi[pos] = (w_max[pos] - w_min[pos]) / (2.0 * w_mean[pos])
    return t[m:].copy(), ssi


def stick_phases(r: SimResult, speed_tol: float | None = None) -> list[tuple[float, float]]:
    """Intervals during which the bit is stuck.

    A stick phase is a maximal run of consecutive samples with ``r.mode == STICK``; it is
    reported as ``(t_start, t_end)`` = times of its first and last stuck samples (so a phase
    seen at a single sample has zero length, and a phase still going at the end of the run ends
    at ``r.t[-1]``).

    Parameters
    ----------
    r : SimResult
        The run.
    speed_tol : float, optional, rad/s
        If given, classify samples as stuck by ``|bit_speed| <= speed_tol`` instead of by
        ``r.mode`` (for bags, whose mode is guessed and never ``STICK``).

    Returns
    -------
    list of (float, float), s
        Phases in time order.
    """
    if speed_tol is None:
        stuck = np.asarray(r.mode) == STICK
    else:
        tol = float(speed_tol)
        if not math.isfinite(tol) or tol < 0:
            raise ParameterError(f"speed_tol must be a finite number >= 0, got {speed_tol!r}")
        stuck = np.abs(r.bit_speed) <= tol
    edges = np.diff(np.concatenate(([0], stuck.astype(np.int8), [0])))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1) - 1
    t = np.asarray(r.t, dtype=float)
    return [(float(t[a]), float(t[b])) for a, b in zip(starts, ends)]


def count_stick_phases(
    r: SimResult,
    t_to: float | None = None,
    *,
    t_from: float | None = None,
    speed_tol: float | None = None,
) -> int:
    """Number of stick phases that begin within ``t_from <= t_start <= t_to``.

    Parameters
    ----------
    r : SimResult
        The run.
    t_to : float, optional, s
        Count only phases starting at or before this time (``None``: end of run).
    t_from : float, optional, s
        Count only phases starting at or after this time (``None``: start of run). A phase that
        began earlier and is still going at ``t_from`` is not counted.
    speed_tol : float, optional, rad/s
        As in :func:`stick_phases`.

    Returns
    -------
    int
    """
    phases = stick_phases(r, speed_tol)
    lo = -math.inf if t_from is None else float(t_from)
    hi = math.inf if t_to is None else float(t_to)
    if math.isnan(lo) or math.isnan(hi) or lo > hi:
        raise ParameterError(f"need t_from <= t_to, got t_from={t_from!r}, t_to={t_to!r}")
    return sum(1 for a, _ in phases if lo <= a <= hi)
