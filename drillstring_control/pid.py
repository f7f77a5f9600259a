"""The paper's law plus integral action on the bit-speed error (``pid``), with anti-windup.

``u = k1 (φt − φb) + k2 (vd − ωt) + k3 (vd − ωb) + ki ∫(vd − ωb) dt`` for ``t >= t_on``,
``u0`` before. The integral removes the PD law's steady-state error (5.26 against 6 rad/s at
30 kN): at a steady state with constant twist the integrand must vanish, so ωb = vd at any WOB
for which the closed loop is stable.

Integration is backward Euler at the control period: ``I_k = I_{k-1} + dt · e_k`` with the
error of the measurement the command is computed from (``dt`` = time since the previous
update; ``dt == 0`` leaves ``I`` unchanged). The integral is zero until the law is switched on.

Anti-windup (with a ``torque_limit``): conditional integration. The step is discarded when the
unsaturated command with the new integral is beyond the limit and the error pushes further in
the same direction (Åström & Hägglund, *Advanced PID Control*, 2006, §3.5); the integral then
holds the value it had when the output saturated, so the law leaves saturation as soon as the
proportional part allows it.

Tuning (defaults, scanned on the fig5 scenario, sampled at 10 ms): k2 = 300, k3 = 200 as the
paper; ``ki`` = 50 N·m/rad puts the integral pole near ki / (crt + crb + k2 + k3 − k1 S crb)
≈ 0.06 rad/s (a ~17 s time constant), fast enough to remove the error within each WOB step.
The paper's twist gain k1 = 500 is positive twist feedback that, together with any ki above
≈ 25, makes the loop oscillate or diverge (ki = 50: 0.5 rad/s residual swing at 30 kN; ki = 100:
unstable), so the pid default halves it, k1 = 250 (errors < 1e-4 rad/s at the end of each
fig5 step; k1 = 0 works too). All four gains are parameters (``pid.k1`` .. ``pid.ki``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from drillstring_common.checks import finite, finite_lanes, non_negative
from drillstring_common.errors import ParameterError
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
from drillstring_control.pd import PDGains

K1 = LawParameter("pid.k1", 250.0, "twist gain (N·m/rad)")
K2 = LawParameter("pid.k2", 300.0, "table-speed error gain (N·m·s/rad)")
K3 = LawParameter("pid.k3", 200.0, "bit-speed error gain (N·m·s/rad)")
KI = LawParameter("pid.ki", 50.0, "integral gain on the bit-speed error (N·m/rad)")


@dataclass(eq=False)
class PIDController(StatefulController):
    """Eq. 3 plus ``ki ∫(vd − ωb) dt`` (sampled mode: the integral is state).

    Attributes
    ----------
    gains : PDGains
    ki : float, N·m/rad
        Integral gain on the bit-speed error (N·m per rad of accumulated error).
    vd : float or (L,) array, rad/s
        Desired speed; an array gives one per lane (``ControllerSpec.build_lanes``), each lane
        with its own integral.
    u0 : float, N·m
        Table torque before ``t_on``.
    t_on : float, s
    torque_limit : float or None, N·m
        Output saturation and anti-windup limit; None = none.
    integral : float or (L,) array, rad
        State: ∫(vd − ωb) dt since switch-on.
    """

    gains: PDGains = field(default_factory=lambda: PDGains(K1.default, K2.default, K3.default))
    ki: float = KI.default
    vd: float = VD.default
    u0: float = U0.default
    t_on: float = T_ON.default
    torque_limit: float | None = None
    name = "pid"
    own = (K1, K2, K3, KI)

    def __post_init__(self) -> None:
        if not isinstance(self.gains, PDGains):
            raise ParameterError(f"gains = {self.gains!r}: must be a PDGains")
        self.ki = non_negative("ki", self.ki)
        self.vd = finite_lanes("vd", self.vd)
        self.u0 = finite("u0", self.u0)
        self.t_on = check_switch_time("t_on", self.t_on)
        self.torque_limit = check_limit(self.torque_limit)
        super().__init__()

    @classmethod
    def from_params(cls, p: Mapping[str, Any]) -> PIDController:
        gains = PDGains(number(p, K1), number(p, K2), number(p, K3))
        return cls(gains=gains, ki=number(p, KI), **shared_values(p))

    def to_params(self) -> dict[str, Any]:
        g = self.gains
        return {**shared_params(self), K1.name: g.k1, K2.name: g.k2, K3.name: g.k3,
                KI.name: float(self.ki)}

    @property
    def reference(self) -> float:
        return self.vd

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self) and self._key() == other._key()

    def _key(self) -> tuple:
        return (self.gains, self.ki, self.vd, self.u0, self.t_on, self.torque_limit)

    def reset(self) -> None:
        self.integral = 0.0

    def law(self, m: Measurement, integral) -> float:
        """Eq. 3 plus ``ki · integral`` (no switch, no saturation), N·m."""
        g = self.gains
        return (
            g.k1 * (m.table_angle - m.bit_angle)
            + g.k2 * (self.vd - m.table_speed)
            + g.k3 * (self.vd - m.bit_speed)
            + self.ki * integral
        )

    def command(self, t: float, m: Measurement) -> float:
        if not self.active(t):
            return saturate(self.u0, self.torque_limit)
        return saturate(self.law(m, self.integral), self.torque_limit)

    def advance(self, t: float, dt: float, m: Measurement) -> float:
        if not self.active(t):
            return saturate(self.u0, self.torque_limit)
        e = self.vd - m.bit_speed
        new = self.integral + dt * e
        u = self.law(m, new)
        lim = self.torque_limit
        if lim is not None:
            # Conditional integration: no step that drives the output further into saturation.
            windup = ((u > lim) & (e > 0)) | ((u < -lim) & (e < 0))
            new = where(windup, self.integral, new)
            u = self.law(m, new)
        self.integral = new
        return saturate(u, lim)
