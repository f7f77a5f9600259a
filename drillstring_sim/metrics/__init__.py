"""Scalar and windowed measures of a run: pure functions of a :class:`SimResult`.

Nothing here does I/O, reads a clock or mutates its argument, so the same
numbers come out of an offline run and of a bag recorded from the live rig.
All quantities are SI (s, rad/s, N·m); times are absolute sample times of the
result (``r.t``), not offsets from its start.

A :class:`SimResult` is checked once, when it is made; the functions here check their own
options and raise :class:`~drillstring_common.errors.ParameterError` (a ``ValueError``)
naming the offending one.

:func:`severity_series` and :func:`trailing_mean` are the array forms behind
:func:`severity_index` and :func:`final_speeds`: they take a time grid and speeds with any
leading axes (lanes: many runs on one grid, as a batched map has them), so a map and a
single run are reduced by the same code.
"""

from drillstring_sim.metrics._measures import (
    count_stick_phases,
    final_speeds,
    peak_bit_speed,
    peak_torque,
    settling_time,
    severity_index,
    severity_series,
    steady_state_error,
    stick_phases,
    trailing_mean,
)
from drillstring_sim.metrics._summary import Metrics, summary

__all__ = [
    "Metrics",
    "count_stick_phases",
    "final_speeds",
    "peak_bit_speed",
    "peak_torque",
    "settling_time",
    "severity_index",
    "severity_series",
    "steady_state_error",
    "stick_phases",
    "summary",
    "trailing_mean",
]
