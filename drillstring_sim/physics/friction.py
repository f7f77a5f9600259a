"""Rock-bit friction laws (paper eq. 2), in a registry by name.

All laws here are Karnopp-type: while the bit is stuck it transmits whatever
the string applies, up to the static torque ``T_s = μs · WOB · Rb``; once it
slips the torque is ``μ(|ω|) · WOB · Rb`` against the motion. The laws differ
only in the slip coefficient ``μ(|ω|)``. Stick and slip are modes of the
integrator (``drillstring_sim.physics.stepper``), not decided here.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from drillstring_common.checks import non_negative, positive
from drillstring_common.errors import ParameterError, UnknownNameError


@dataclass(frozen=True)
class FrictionParams:
    """Rock-bit friction coefficients.

    Attributes
    ----------
    mu_static : float, dimensionless
        Static coefficient μs (> 0).
    mu_dynamic : float, dimensionless
        Dynamic coefficient μd (0 < μd <= μs).
    stribeck_decay : float, s/rad
        Stribeck decay rate γ of ``μ(ω) = μd + (μs − μd) exp(−γ |ω|)`` (>= 0).
        Used by the ``karnopp_stribeck`` law only.
    stick_band : float, rad/s
        Karnopp band ζ: a bit slower than this with ``|T_r| <= T_s`` counts as stuck
        when a state is classified (initial state, bags). Transitions themselves
        are located as events, never by waiting for ``|ω| < ζ``.
    """

    mu_static: float = 0.8
    mu_dynamic: float = 0.45
    stribeck_decay: float = 0.9
    stick_band: float = 1e-6

    def __post_init__(self) -> None:
        mus = positive("mu_static", self.mu_static)
        mud = positive("mu_dynamic", self.mu_dynamic)
        if mud > mus:
            raise ParameterError(
                f"mu_dynamic = {mud!r} > mu_static = {mus!r}: need mu_dynamic <= mu_static"
            )
        object.__setattr__(self, "mu_static", mus)
        object.__setattr__(self, "mu_dynamic", mud)
        object.__setattr__(self, "stribeck_decay", non_negative("stribeck_decay", self.stribeck_decay))
        object.__setattr__(self, "stick_band", positive("stick_band", self.stick_band))


#: A slip coefficient ``μ(speed, params)`` for speed = |ω_b| >= 0 in rad/s.
SlipCoefficient = Callable[[float, FrictionParams], float]


def karnopp_stribeck(speed: float, p: FrictionParams) -> float:
    """``μd + (μs − μd) exp(−γ |ω|)``: Stribeck decay from μs at rest to μd."""
    return p.mu_dynamic + (p.mu_static - p.mu_dynamic) * math.exp(-p.stribeck_decay * speed)


def karnopp_coulomb(speed: float, p: FrictionParams) -> float:
    """Plain Karnopp/Coulomb: μs to break away, then a constant μd (γ → ∞)."""
    return p.mu_dynamic


#: Friction laws by name; the first is the default.
FRICTION_LAWS: dict[str, SlipCoefficient] = {
    "karnopp_stribeck": karnopp_stribeck,
    "karnopp_coulomb": karnopp_coulomb,
}
DEFAULT_FRICTION_LAW = "karnopp_stribeck"


def get_friction_law(name: str) -> SlipCoefficient:
    """Look a law up by name; an unknown name lists the valid ones."""
    try:
        return FRICTION_LAWS[name]
    except (KeyError, TypeError):
        valid = ", ".join(sorted(FRICTION_LAWS))
        raise UnknownNameError(f"friction law {name!r} is unknown; valid: {valid}") from None


def slip_coefficients(name: str, speed: np.ndarray, p: FrictionParams) -> np.ndarray:
    """The law ``name`` on an array of speeds ``|ω|`` (rad/s), elementwise."""
    speed = np.asarray(speed, dtype=float)
    if name == "karnopp_stribeck":
        return p.mu_dynamic + (p.mu_static - p.mu_dynamic) * np.exp(-p.stribeck_decay * speed)
    if name == "karnopp_coulomb":
        return np.full(speed.shape, p.mu_dynamic)
    law = get_friction_law(name)
    return np.array([law(float(v), p) for v in speed.ravel()]).reshape(speed.shape)
