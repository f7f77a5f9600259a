"""Closed-form steady state of the PD loop (paper.md), an oracle for the simulator.

With every disk at speed ω and constant twist, the bit balances
``T_chain = crb ω + T_f(ω)``, the table ``u = crt ω + T_chain``, and eq. 3 gives
``u = k1 S T_chain + (k2 + k3)(vd − ω)`` with ``S = Σ 1/k_i``. Hence

    ω = [(k2 + k3) vd + (k1 S − 1) T_f(ω)] / [crt + crb + k2 + k3 − k1 S crb],

``T_f(ω) = μ(ω) WOB Rb``, solved for ω by bracketing.
"""

from __future__ import annotations

from dataclasses import dataclass

from scipy.optimize import brentq

from drillstring_common.errors import ParameterError
from drillstring_control.pd import PDController
from drillstring_sim.physics.model import DrillStringModel


@dataclass(frozen=True)
class SteadyState:
    """Equilibrium of the PD loop.

    Attributes
    ----------
    speed : float, rad/s        common speed of all disks
    torque : float, N·m         table drive torque
    twist : float, rad          φt − φb
    friction_torque : float, N·m
    """

    speed: float
    torque: float
    twist: float
    friction_torque: float


def pd_steady_state(model: DrillStringModel, ctrl: PDController, wob: float) -> SteadyState:
    """Solve the closed form for a sliding bit (ω > 0). No saturation is assumed."""
    c = model.chain
    g = ctrl.gains
    s = c.compliance
    den = c.table_damping + c.bit_damping + g.k2 + g.k3 - g.k1 * s * c.bit_damping

    def residual(w: float) -> float:
        tf = model.slip_torque(w, wob)
        return w * den - ((g.k2 + g.k3) * ctrl.vd + (g.k1 * s - 1.0) * tf)

    hi = max(1.0, 4.0 * abs(ctrl.vd))
    lo = 1e-12
    if residual(lo) * residual(hi) > 0:
        raise ParameterError(
            f"no sliding steady state in (0, {hi}] rad/s for vd = {ctrl.vd}, WOB = {wob} N"
        )
    w = brentq(residual, lo, hi, xtol=1e-14, rtol=1e-15, maxiter=200)
    tf = model.slip_torque(w, wob)
    t_chain = c.bit_damping * w + tf
    return SteadyState(
        speed=w,
        torque=c.table_damping * w + t_chain,
        twist=t_chain * s,
        friction_torque=tf,
    )
