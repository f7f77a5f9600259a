"""The paper's PD law (Lin & Liu, eq. 3), switched on at ``t_on``.

``u = k1 (φt − φb) + k2 (vd − ωt) + k3 (vd − ωb)`` for ``t >= t_on``, else the
constant ``u0``. k1 acts on the string twist, k2 and k3 on the table and bit
speed errors. There is no integral action, so the bit settles below ``vd``
(5.26 rad/s for vd = 6 at 30 kN; ``drillstring_sim.steady_state``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from drillstring_common.checks import finite, finite_lanes, non_negative
from drillstring_common.errors import ParameterError
from drillstring_common.measurement import Measurement
from drillstring_common.torque import AffineTorque
from drillstring_control.base import (
    T_ON,
    U0,
    VD,
    Controller,
    LawParameter,
    check_limit,
    check_switch_time,
    number,
    saturate,
    shared_params,
    shared_values,
)

K1 = LawParameter("pd.k1", 500.0, "eq. 3 twist gain (N·m/rad)")
K2 = LawParameter("pd.k2", 300.0, "eq. 3 table-speed error gain (N·m·s/rad)")
K3 = LawParameter("pd.k3", 200.0, "eq. 3 bit-speed error gain (N·m·s/rad)")


@dataclass(frozen=True)
class PDGains:
    """Gains of eq. 3.

    Attributes
    ----------
    k1 : float, N·m/rad     twist gain
    k2 : float, N·m·s/rad   table-speed error gain
    k3 : float, N·m·s/rad   bit-speed error gain
    """

    k1: float = K1.default
    k2: float = K2.default
    k3: float = K3.default

    def __post_init__(self) -> None:
        for key in ("k1", "k2", "k3"):
            non_negative(key, getattr(self, key))


@dataclass(frozen=True)
class PDController(Controller):
    """Eq. 3 with the open-loop torque ``u0`` before ``t_on``.

    Attributes
    ----------
    gains : PDGains
    vd : float or (L,) array, rad/s
        Desired speed Φ̇d; an array gives one per lane of a batched run
        (:meth:`~drillstring_control.registry.ControllerSpec.build_lanes`).
    u0 : float, N·m
        Table torque before the law is switched on.
    t_on : float, s
        Switch-on time; ``math.inf`` keeps the law off (open loop).
    torque_limit : float or None, N·m
        Symmetric saturation of the output; None (default, as in the paper) = none.
    """

    gains: PDGains = field(default_factory=PDGains)
    vd: float = VD.default
    u0: float = U0.default
    t_on: float = T_ON.default
    torque_limit: float | None = None
    name = "pd"
    own = (K1, K2, K3)

    def __post_init__(self) -> None:
        # checked, not converted: from_params hands over floats
        if not isinstance(self.gains, PDGains):
            raise ParameterError(f"gains = {self.gains!r}: must be a PDGains")
        finite_lanes("vd", self.vd)
        finite("u0", self.u0)
        check_switch_time("t_on", self.t_on)
        check_limit(self.torque_limit)

    @classmethod
    def from_params(cls, p: Mapping[str, Any]) -> PDController:
        gains = PDGains(number(p, K1), number(p, K2), number(p, K3))
        return cls(gains=gains, **shared_values(p))

    def to_params(self) -> dict[str, Any]:
        g = self.gains
        return {**shared_params(self), K1.name: g.k1, K2.name: g.k2, K3.name: g.k3}

    @property
    def reference(self) -> float:
        return self.vd

    def law(self, m: Measurement) -> float:
        """Eq. 3 alone (no switch, no saturation), N·m."""
        g = self.gains
        return (
            g.k1 * (m.table_angle - m.bit_angle)
            + g.k2 * (self.vd - m.table_speed)
            + g.k3 * (self.vd - m.bit_speed)
        )

    def command(self, t: float, m: Measurement) -> float:
        u = self.law(m) if t >= self.t_on else self.u0
        return saturate(u, self.torque_limit)

    def breakpoints(self) -> tuple[float, ...]:
        return (self.t_on,) if math.isfinite(self.t_on) else ()

    def on_interval(self, t_start: float) -> Callable[[float, Measurement], float]:
        if t_start >= self.t_on:
            limit = self.torque_limit
            return lambda t, m: saturate(self.law(m), limit)
        u0 = saturate(self.u0, self.torque_limit)
        return lambda t, m: u0

    def affine_law(self, t_start: float, n_disks: int) -> AffineTorque | None:
        """Eq. 3 as ``gain · x + offset`` on ``t >= t_on``; the held ``u0`` before.

        With x = (φ_0..φ_{N-1}, ω_0..ω_{N-1}): gain k1 on φ_0, −k1 on φ_{N-1}, −k2 on ω_0,
        −k3 on ω_{N-1}; offset (k2 + k3) vd. None with a torque limit (saturation is not
        affine).
        """
        if t_start < self.t_on:
            return AffineTorque((), saturate(self.u0, self.torque_limit))
        if self.torque_limit is not None:
            return None
        g = self.gains
        gain = [0.0] * (2 * n_disks)
        gain[0] = g.k1
        gain[n_disks - 1] = -g.k1
        gain[n_disks] = -g.k2
        gain[2 * n_disks - 1] = -g.k3
        return AffineTorque(tuple(gain), (g.k2 + g.k3) * self.vd)
