"""Z-Torque-style speed PI with string-torque feedback (``ztorque``), surface measurements only.

``e = (vd − ωt) − T_hp / ζ``, ``u = P e + I ∫ e dt`` for ``t >= t_on`` (``u0`` before; the
integral term starts at ``u0``), where ``T_hp = T − T_lp`` is the surface string torque ``T``
(a torque sub: the first spring-damper's torque) high-pass filtered by a first-order low-pass
``T_lp`` of time constant ``tau_f``, and ζ the pipe's characteristic impedance.

Source: Dwars, Kyllingstad et al. 2015, "Recent advances in soft torque rotary systems"
(SPE/IADC 173037) and Kyllingstad 2017, "A comparison of stick-slip mitigation tools"
(SPE/IADC 184658). Z-Torque makes a stiff speed controller look like a non-reflecting end
for torsional waves: the speed set-point is lowered by the torque wave over the impedance,
``Δω = −ΔT / ζ`` (a rise in string torque, the bit stalling, lets the table give way). The
high-pass keeps the mean torque (which carries the drilling load) from shifting the speed.

Tuning used here: ζ = sqrt(k_p J_1) = 1400 N·m·s/rad (``drillstring_sim.tuning``); a
stiff speed loop P = 5 ζ (the drive's bandwidth P / J_t ≈ 7.7 rad/s, well above the
stick-slip frequency ω_s = 0.625 rad/s, and P · dt / J_t = 0.077 at 10 ms, far inside
discrete stability); I = J_t ω_s² as in softspeed; ``tau_f = 2 / ω_s`` ≈ 3.2 s, so the
filter passes the stick-slip band and removes the mean.

Only :class:`~drillstring_control.base.SurfaceMeasurement` reaches the law (table speed and
surface torque); it needs ``surface_torque`` in the measurement.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from drillstring_common.checks import non_negative, positive
from drillstring_common.measurement import SurfaceMeasurement
from drillstring_control.base import (
    T_ON,
    U0,
    VD,
    LawParameter,
    number,
    saturate,
    shared_params,
    shared_values,
)
from drillstring_control.softspeed import PIPE_IMPEDANCE, TABLE_INERTIA_TIMES_WS2, _SurfaceLaw

#: ``2 / ω_s`` for the paper's chain (ω_s = 0.625 rad/s, ``drillstring_sim.tuning``), s.
TWO_OVER_WS = 3.20141
KP = LawParameter("ztorque.kp", round(5.0 * PIPE_IMPEDANCE, 6),
                  "speed-loop proportional gain (N·m·s/rad)")
KI = LawParameter("ztorque.ki", TABLE_INERTIA_TIMES_WS2, "speed-loop integral gain (N·m/rad)")
IMPEDANCE = LawParameter("ztorque.impedance", PIPE_IMPEDANCE,
                         "pipe impedance ζ the torque feedback divides by (N·m·s/rad)")
TAU_F = LawParameter("ztorque.tau_f", TWO_OVER_WS,
                     "time constant of the torque low-pass, the high-pass corner (s)")


@dataclass(eq=False)
class ZTorqueController(_SurfaceLaw):
    """Speed PI with high-passed string torque over impedance subtracted from the error.

    Attributes
    ----------
    kp : float, N·m·s/rad      speed-loop P
    ki : float, N·m/rad        speed-loop I
    impedance : float, N·m·s/rad   ζ
    tau_f : float, s           time constant of the torque low-pass (the high-pass's corner)
    vd, u0, t_on, torque_limit : as softspeed
    i_torque : float, N·m      state: integral term
    t_lp : float, N·m          state: low-passed surface torque
    """

    kp: float = KP.default
    ki: float = KI.default
    impedance: float = IMPEDANCE.default
    tau_f: float = TAU_F.default
    vd: float = VD.default
    u0: float = U0.default
    t_on: float = T_ON.default
    torque_limit: float | None = None
    name = "ztorque"
    own = (KP, KI, IMPEDANCE, TAU_F)

    @classmethod
    def from_params(cls, p: Mapping[str, Any]) -> ZTorqueController:
        return cls(kp=number(p, KP), ki=number(p, KI),
                   impedance=number(p, IMPEDANCE), tau_f=number(p, TAU_F),
                   **shared_values(p))

    def to_params(self) -> dict[str, Any]:
        return {**shared_params(self), KP.name: float(self.kp), KI.name: float(self.ki),
                IMPEDANCE.name: float(self.impedance), TAU_F.name: float(self.tau_f)}

    def __post_init__(self) -> None:
        self.kp = non_negative("kp", self.kp)
        self.ki = non_negative("ki", self.ki)
        self.impedance = positive("impedance", self.impedance)
        self.tau_f = positive("tau_f", self.tau_f)
        self._check_common()
        super().__init__()

    def reset(self) -> None:
        self.i_torque = self.u0
        self.t_lp = 0.0
        self.started = False

    def _error(self, s: SurfaceMeasurement):
        return (self.vd - s.table_speed) - (s.surface_torque - self.t_lp) / self.impedance

    def surface_command(self, t: float, s: SurfaceMeasurement) -> float:
        if not self.active(t):
            return saturate(self.u0, self.torque_limit)
        return saturate(self.kp * self._error(s) + self.i_torque, self.torque_limit)

    def surface_advance(self, t: float, dt: float, s: SurfaceMeasurement) -> float:
        if not self.active(t):
            return saturate(self.u0, self.torque_limit)
        if not self.started:  # filter starts at the current torque: no switch-on transient
            self.started = True
            self.t_lp = s.surface_torque
            dt = 0.0
        else:
            # exact first-order low-pass for a torque held over dt
            self.t_lp = self.t_lp + (1.0 - math.exp(-dt / self.tau_f)) * (s.surface_torque - self.t_lp)
        e = self._error(s)
        return self._integrate(self.kp * e, e, dt)
