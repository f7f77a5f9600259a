"""A stiff top-drive speed PI with a lagged set-point (``speed_loop``): Aarsnes & Shor's
``MAIN.m`` start-up drive.

A discrete-time loop with its own sample period ``h`` (``period``), as a drive's PLC runs
it: for ``t >= t_on`` (``u0`` before), at each sample ``k``

* the set-point follows ``vd`` through a first-order lag, one explicit step per sample taken
  *before* it is used: ``r_k = r_{k-1} + (vd − r_{k-1}) h / lag``, from the measured
  top-drive speed at switch-on (``r_{-1} = ω_0``);
* ``u_k = kp (r_k − ω_k) + ki I_k + u0`` with ``I_k`` the integral of the error up to the
  previous sample, ``I_k = I_{k-1} + h e_{k-1}`` (``I_0 = 0``): the integral term starts at
  ``u0``, so a loop switched on from a held torque does not bump.

An update with ``dt > 0`` is the next sample (run it every ``period``: the rig's publish
period); ``dt == 0`` recomputes the command of the last sample without a step. The steps
are ``period``, not ``dt``: the times of the samples are sums of floats (``0.05 − 0.04`` is
not ``0.01``), the loop's arithmetic is MAIN.m's fixed ``p.dt``.

From rest with ``u0 = 0`` this is ``MAIN.m``'s loop (Aarsnes & Shor 2018, J. Petrol. Sci.
Eng. 163; public code Open-Source-Drilling-Community/Aarsnes-and-Shor-Torsional-Model:
``kp = 38e3``, ``ki = 100e3``, a 1 s set-point lag, ``p.dt = 0.01`` s), float for float:
its first motor torque ``kp vd · 0.01 / 1`` is the anchor's stored 1591.74 N·m at 40 rpm.

With a ``torque_limit``: the output saturates and the integral step is skipped while it
would push further into saturation (conditional integration, as ``pid``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from drillstring_common.checks import finite, finite_lanes, non_negative, positive
from drillstring_common.measurement import Measurement
from drillstring_control.base import (
    T_ON,
    U0,
    VD,
    LawParameter,
    StatefulController,
    check_limit,
    check_switch_time,
    number,
    saturate,
    shared_params,
    shared_values,
    where,
)

KP = LawParameter("speed_loop.kp", 38e3, "proportional gain on the speed error (N·m·s/rad)")
KI = LawParameter("speed_loop.ki", 100e3, "integral gain on the speed error (N·m/rad)")
LAG = LawParameter("speed_loop.lag", 1.0, "time constant of the set-point lag (s)")
PERIOD = LawParameter("speed_loop.period", 0.01,
                      "sample period of the loop: its set-point and integral step (s)")


@dataclass(eq=False)
class SpeedLoopController(StatefulController):
    """Top-drive speed PI with a lagged set-point (sampled mode).

    Attributes
    ----------
    kp : float, N·m·s/rad
    ki : float, N·m/rad
    lag : float, s        set-point lag time constant (> 0)
    period : float, s     sample period: the step of set-point lag and integral (> 0)
    vd : float or (L,) array, rad/s    the speed the set-point goes to
    u0 : float, N·m       before ``t_on``; the integral term's start
    t_on : float, s
    torque_limit : float or None, N·m
    setpoint : float or None, rad/s   state: r_k (None before switch-on)
    integral : float, rad             state: I_k
    error : float, rad/s              state: e_k, integrated at the next sample
    """

    kp: float = KP.default
    ki: float = KI.default
    lag: float = LAG.default
    period: float = PERIOD.default
    vd: float = VD.default
    u0: float = U0.default
    t_on: float = T_ON.default
    torque_limit: float | None = None
    name = "speed_loop"
    own = (KP, KI, LAG, PERIOD)

    @classmethod
    def from_params(cls, p: Mapping[str, Any]) -> SpeedLoopController:
        return cls(kp=number(p, KP), ki=number(p, KI), lag=number(p, LAG),
                   period=number(p, PERIOD), **shared_values(p))

    def to_params(self) -> dict[str, Any]:
        return {**shared_params(self), KP.name: float(self.kp), KI.name: float(self.ki),
                LAG.name: float(self.lag), PERIOD.name: float(self.period)}

    def __post_init__(self) -> None:
        self.kp = non_negative("kp", self.kp)
        self.ki = non_negative("ki", self.ki)
        self.lag = positive("lag", self.lag)
        self.period = positive("period", self.period)
        self.vd = finite_lanes("vd", self.vd)
        self.u0 = finite("u0", self.u0)
        self.t_on = check_switch_time("t_on", self.t_on)
        self.torque_limit = check_limit(self.torque_limit)
        super().__init__()

    @property
    def reference(self) -> float:
        return self.vd

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self) and self._key() == other._key()

    def _key(self) -> tuple:
        return (self.kp, self.ki, self.lag, self.period, self.vd, self.u0, self.t_on,
                self.torque_limit)

    def reset(self) -> None:
        self.setpoint = None
        self.integral = 0.0
        self.error = 0.0

    def _first_setpoint(self, m: Measurement):
        w = m.table_speed
        return w + (self.vd - w) * self.period / self.lag

    def _law(self, e, integral):
        return self.kp * e + self.ki * integral + self.u0

    def command(self, t: float, m: Measurement) -> float:
        if not self.active(t):
            return saturate(self.u0, self.torque_limit)
        r = self._first_setpoint(m) if self.setpoint is None else self.setpoint
        return saturate(self._law(r - m.table_speed, self.integral), self.torque_limit)

    def advance(self, t: float, dt: float, m: Measurement) -> float:
        if not self.active(t):
            return saturate(self.u0, self.torque_limit)
        if self.setpoint is None:  # switch-on: one lag step from the measured speed
            r, new = self._first_setpoint(m), self.integral
        elif dt == 0.0:
            return self.command(t, m)
        else:
            h = self.period
            r = self.setpoint + (self.vd - self.setpoint) * h / self.lag
            new = self.integral + h * self.error
        e = r - m.table_speed
        u = self._law(e, new)
        lim = self.torque_limit
        if lim is not None:
            windup = ((u > lim) & (self.error > 0)) | ((u < -lim) & (self.error < 0))
            new = where(windup, self.integral, new)
            u = self._law(e, new)
        self.setpoint, self.integral, self.error = r, new, e
        return saturate(u, lim)
