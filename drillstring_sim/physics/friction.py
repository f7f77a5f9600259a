"""Rock-bit friction laws (paper eq. 2), in a registry by name.

All laws here are Karnopp-type: while the bit is stuck it transmits whatever
the string applies, up to the static torque ``T_s = μs · WOB · Rb``; once it
slips the torque is ``μ(|ω|) · WOB · Rb`` against the motion. The laws differ
only in the slip coefficient ``μ(|ω|)``. Stick and slip are modes of the
integrator (``drillstring_sim.physics.stepper``), not decided here.

A law is one formula for a single run and for a batch of lanes
(``drillstring_sim.physics.batched``): ``law(speed, params, xp)`` takes the speed as a
float with ``xp = math`` (the default, the single run's fast path) or as an array of lanes
with ``xp = numpy``; ``xp`` supplies the elementary functions (``exp``). numpy's
vectorised ``exp`` may differ from ``math.exp`` in the last bit (1 ulp) for some
arguments: the only difference between a lane and a single run of the same point.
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
        object.__setattr__(self, "stribeck_decay",
                           non_negative("stribeck_decay", self.stribeck_decay))
        object.__setattr__(self, "stick_band", positive("stick_band", self.stick_band))


#: A slip coefficient ``μ(speed, params, xp=math)`` for speed = |ω_b| >= 0 in rad/s: a
#: float (``xp`` = math) or an array of lanes (``xp`` = numpy), see the module docstring.
SlipCoefficient = Callable[..., float]


def karnopp_stribeck(speed: float, p: FrictionParams, xp=math) -> float:
    """``μd + (μs − μd) exp(−γ |ω|)``: Stribeck decay from μs at rest to μd.

    Parameters
    ----------
    speed : float or array, rad/s
        ``|ω_b|``.
    p : FrictionParams
    xp : module
        ``math`` for a float speed, ``numpy`` for an array.
    """
    return p.mu_dynamic + (p.mu_static - p.mu_dynamic) * xp.exp(-p.stribeck_decay * speed)


def karnopp_coulomb(speed: float, p: FrictionParams, xp=math) -> float:
    """Plain Karnopp/Coulomb: μs to break away, then a constant μd (γ → ∞).

    The coefficient does not depend on the speed: for an array of speeds it is the one
    float, which broadcasts against the lanes.
    """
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
    """The law ``name`` on an array of speeds ``|ω|`` (rad/s), elementwise: a new array of
    the speeds' shape (the law's own array form, see the module docstring)."""
    speed = np.asarray(speed, dtype=float)
    mu = get_friction_law(name)(speed, p, np)
    if isinstance(mu, np.ndarray) and mu.shape == speed.shape:
        return mu  # computed from the speeds: already a new array
    return np.full(speed.shape, mu, dtype=float)  # a coefficient that ignores the speed
