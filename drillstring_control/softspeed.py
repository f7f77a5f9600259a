"""SoftSpeed-style table speed PI (``softspeed``), from surface measurements only.

``u = P (vd − ωt) + I ∫(vd − ωt) dt`` for ``t >= t_on``, ``u0`` before; the integral term
starts at ``u0`` (bumpless switch-on) and is the law's only state.

Tuning rule (Kyllingstad & Nessjøen 2009, "A new stick-slip prevention system",
SPE/IADC 119660): a PI speed controller seen from the string is a mechanical impedance
``Z(iω) = P + i (J ω − I / ω)`` (J the table inertia). Torsional waves coming up the pipe
are absorbed best when Z is real and equal to the pipe's characteristic impedance ζ at the
stick-slip frequency ω_s, so

* ``P = ζ``, the pipe's characteristic impedance; the paper's chain has none, the lumped
  equivalent is ``ζ = sqrt(k_p J_1)`` = 1400 N·m·s/rad (``drillstring_sim.tuning``, which
  works these numbers out from the chain; ``tests/control/test_industrial.py`` checks the
  defaults against it);
* ``I = J_t ω_s²``: the integral cancels the table's inertial reactance at ω_s; with
  ω_s = 0.625 rad/s (first mode, table and bit held) and J_t = 910 kg·m², I = 355 N·m/rad.

This law uses only :class:`~drillstring_control.base.SurfaceMeasurement` (table speed);
it is given no bit-side state.

Anti-windup with a ``torque_limit``: conditional integration, as in ``pid``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from drillstring_common.checks import finite, finite_lanes, non_negative
from drillstring_common.measurement import Measurement, SurfaceMeasurement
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

#: The tuning of the paper's chain (see the module docstring): ζ = sqrt(k_p J_1) and
#: J_t ω_s², rounded to 1e-6.
PIPE_IMPEDANCE = 1400.0
TABLE_INERTIA_TIMES_WS2 = 355.155637
KP = LawParameter("softspeed.kp", PIPE_IMPEDANCE,
                  "speed PI proportional gain, the pipe impedance ζ (N·m·s/rad)")
KI = LawParameter("softspeed.ki", TABLE_INERTIA_TIMES_WS2,
                  "speed PI integral gain, Jt·ωs² (N·m/rad)")


class _SurfaceLaw(StatefulController):
    """Shared by the surface-only laws: common checks and the surface-only view."""

    surface_only = True

    @property
    def reference(self) -> float:
        return self.vd

    def _check_common(self) -> None:
        self.vd = finite_lanes("vd", self.vd)
        self.u0 = finite("u0", self.u0)
        self.t_on = check_switch_time("t_on", self.t_on)
        self.torque_limit = check_limit(self.torque_limit)

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self) and self._key() == other._key()

    def _key(self) -> tuple:
        return tuple(getattr(self, f) for f in self.__dataclass_fields__)

    # The full measurement never reaches the law: only its surface part does.
    def command(self, t: float, m: Measurement) -> float:
        return self.surface_command(t, SurfaceMeasurement.of(m))

    def advance(self, t: float, dt: float, m: Measurement) -> float:
        return self.surface_advance(t, dt, SurfaceMeasurement.of(m))

    def surface_command(self, t: float, s: SurfaceMeasurement) -> float:
        raise NotImplementedError

    def surface_advance(self, t: float, dt: float, s: SurfaceMeasurement) -> float:
        raise NotImplementedError

    def _integrate(self, u_p, e, dt: float):
        """Integral torque after a step of ``dt`` with anti-windup; returns (state, command)."""
        new = self.i_torque + self.ki * dt * e
        u = u_p + new
        lim = self.torque_limit
        if lim is not None:
            windup = ((u > lim) & (e > 0)) | ((u < -lim) & (e < 0))
            new = where(windup, self.i_torque, new)
            u = u_p + new
        self.i_torque = new
        return saturate(u, lim)


@dataclass(eq=False)
class SoftSpeedController(_SurfaceLaw):
    """Table speed PI tuned to the pipe impedance (sampled mode).

    Attributes
    ----------
    kp : float, N·m·s/rad
        Proportional gain P (= ζ by the tuning rule).
    ki : float, N·m/rad
        Integral gain I (= J_t ω_s²).
    vd : float or (L,) array, rad/s
        Table speed set-point (the bit follows at steady state); an array gives one per lane
        (``ControllerSpec.build_lanes``).
    u0 : float, N·m
    t_on : float, s
    torque_limit : float or None, N·m
    i_torque : float, N·m
        State: the integral term, ``u0`` at switch-on.
    """

    kp: float = KP.default
    ki: float = KI.default
    vd: float = VD.default
    u0: float = U0.default
    t_on: float = T_ON.default
    torque_limit: float | None = None
    name = "softspeed"
    own = (KP, KI)

    @classmethod
    def from_params(cls, p: Mapping[str, Any]) -> SoftSpeedController:
        return cls(kp=number(p, KP), ki=number(p, KI), **shared_values(p))

    def to_params(self) -> dict[str, Any]:
        return {**shared_params(self), KP.name: float(self.kp), KI.name: float(self.ki)}

    def __post_init__(self) -> None:
        self.kp = non_negative("kp", self.kp)
        self.ki = non_negative("ki", self.ki)
        self._check_common()
        super().__init__()

    def reset(self) -> None:
        self.i_torque = self.u0
        self.started = False

    def surface_command(self, t: float, s: SurfaceMeasurement) -> float:
        if not self.active(t):
            return saturate(self.u0, self.torque_limit)
        return saturate(self.kp * (self.vd - s.table_speed) + self.i_torque, self.torque_limit)

    def surface_advance(self, t: float, dt: float, s: SurfaceMeasurement) -> float:
        if not self.active(t):
            return saturate(self.u0, self.torque_limit)
        if not self.started:  # first sample on: the integral starts from u0, not from 0
            self.started = True
            dt = 0.0
        e = self.vd - s.table_speed
        return self._integrate(self.kp * e, e, dt)
