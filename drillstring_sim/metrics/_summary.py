"""All scalar measures of a run in one record, and its text table (see :mod:`drillstring_sim.metrics`)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from drillstring_sim.metrics._measures import (
    _duration,
    count_stick_phases,
    final_speeds,
    peak_bit_speed,
    peak_torque,
    settling_time,
    severity_index,
    steady_state_error,
)
from drillstring_sim.result import SimResult


@dataclass(frozen=True)
class Metrics:
    """All scalar measures of one run (SI units).

    Each field is the function of the same name over the whole run, except: ``duration``
    (s) is ``t[-1] - t[0]``; ``final_table_speed``/``final_bit_speed`` (rad/s) come from
    :func:`final_speeds`; ``settling_time``/``settling_time_bit`` (s, NaN if never) are
    :func:`settling_time` with ``quantity="sync"``/``"bit"``; ``steady_state_error`` (rad/s) is
    None when the run has no ``vd``; ``severity_final``/``severity_max`` (dimensionless) are the
    last and largest :func:`severity_index` values (``inf`` if a window had ``ω_mean <= 0``);
    ``n_stick_phases`` is :func:`count_stick_phases`. Speeds in rad/s, ``peak_torque`` in N·m.
    """

    duration: float
    peak_bit_speed: float
    peak_torque: float
    final_table_speed: float
    final_bit_speed: float
    settling_time: float
    settling_time_bit: float
    steady_state_error: float | None
    severity_final: float
    severity_max: float
    n_stick_phases: int

    def as_dict(self) -> dict[str, float | int | None]:
        """Field name to value, SI units (a plain, JSON-friendly dict apart from NaN/inf)."""
        return asdict(self)

    def format_table(self) -> str:
        """Readable two-column text table with units (torque shown in kN·m)."""
        rows: list[tuple[str, str, str]] = [
            ("duration", _fmt(self.duration), "s"),
            ("peak bit speed", _fmt(self.peak_bit_speed), "rad/s"),
            ("peak table torque", _fmt(self.peak_torque / 1e3), "kN·m"),
            ("final table speed", _fmt(self.final_table_speed), "rad/s"),
            ("final bit speed", _fmt(self.final_bit_speed), "rad/s"),
            ("settling time (table-bit)", _fmt(self.settling_time), "s"),
            ("settling time (bit)", _fmt(self.settling_time_bit), "s"),
            ("steady-state error", _fmt(self.steady_state_error), "rad/s"),
            ("severity index (final)", _fmt(self.severity_final), "-"),
            ("severity index (max)", _fmt(self.severity_max), "-"),
            ("stick phases", str(self.n_stick_phases), "-"),
        ]
        header = ("quantity", "value", "unit")
        wq = max(len(q) for q, _, _ in [*rows, header])
        wv = max(len(v) for _, v, _ in [*rows, header])
        lines = [f"{header[0]:<{wq}}  {header[1]:>{wv}}  {header[2]}"]
        lines.append("-" * len(lines[0]))
        lines += [f"{q:<{wq}}  {v:>{wv}}  {u}" for q, v, u in rows]
        return "\n".join(lines)


def _fmt(x: float | None) -> str:
    if x is None:
        return "n/a"
    if math.isnan(x):
        return "nan"
    return f"{x:.4g}" if math.isfinite(x) else ("inf" if x > 0 else "-inf")


def summary(
    r: SimResult,
    *,
    tol: float = 0.01,
    t_from: float = 0.0,
    final_window_s: float = 10.0,
    severity_window_s: float = 20.0,
) -> Metrics:
    """All scalar measures of ``r`` in one :class:`Metrics`.

    Parameters
    ----------
    r : SimResult
        The run (uniformly sampled, at least ``max(final_window_s, severity_window_s)`` long).
    tol : float, rad/s
        Settling band of :func:`settling_time`.
    t_from : float, s
        Start of the settling search (e.g. controller switch-on time).
    final_window_s : float, s
        Trailing window of :func:`final_speeds` (also the ``"bit"`` settling reference).
    severity_window_s : float, s
        Window of :func:`severity_index`.

    Returns
    -------
    Metrics
    """
    w_table, w_bit = final_speeds(r, final_window_s)
    _, ssi = severity_index(r, severity_window_s)
    return Metrics(
        duration=_duration(r),
        peak_bit_speed=peak_bit_speed(r),
        peak_torque=peak_torque(r),
        final_table_speed=w_table,
        final_bit_speed=w_bit,
        settling_time=settling_time(r, tol, t_from, quantity="sync"),
        settling_time_bit=settling_time(r, tol, t_from, quantity="bit", window_s=final_window_s),
        steady_state_error=None if r.vd is None else steady_state_error(r, final_window_s),
        severity_final=float(ssi[-1]),
        severity_max=float(np.max(ssi)),
        n_stick_phases=count_stick_phases(r),
    )
