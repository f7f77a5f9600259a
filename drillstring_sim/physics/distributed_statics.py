"""Closed forms of the continuous string at rest: twist under torque, and the wind-up relation.

These integrate the continuous model of :mod:`drillstring_sim.physics.distributed_params`
directly (no grid), so they are the oracles the discretised model is tested against.

* Static twist of a string whose bit is held, under a surface torque ``T`` and no wall
  friction: ``Δφ = T Σ L_i / (G_i J_i)``.
* Wind-up against static wall friction (Aarsnes & Shor 2018's characterisation of the
  off-bottom start-up): turning the top drive slowly from rest, the string twists from the
  top down to a front at depth ``x_f``; below the front it is still held by the wall, above
  it the torque falls with depth by the static wall load ``f_s(x)`` per metre. Hence

      T(x_f) = ∫_0^{x_f} f_s dx,      θ(x_f) = ∫_0^{x_f} (∫_x^{x_f} f_s dξ) / (G J(x)) dx,

  the surface torque and the top-drive rotation when the front is at ``x_f``. At
  ``x_f = L`` the whole string is on the point of moving: the break-away torque and twist.
"""

from __future__ import annotations

import itertools
from typing import NamedTuple

import numpy as np

from drillstring_common.checks import finite
from drillstring_sim.physics.distributed_params import DistributedString

#: Gauss-Legendre nodes on [0, 1] for the sub-interval integrals.
_GX, _GW = np.polynomial.legendre.leggauss(6)
_GX = 0.5 * (_GX + 1.0)
_GW = 0.5 * _GW


def static_twist(string: DistributedString, torque: float) -> float:
    """Twist top minus bit (rad) of a frictionless string under ``torque`` N·m, bit held."""
    return finite("torque", torque) * string.compliance


class WindUp(NamedTuple):
    """The quasi-static wind-up curve, one row per front depth.

    Attributes
    ----------
    front : (n,) m, depth of the front of the moving part
    torque : (n,) N·m, surface torque
    rotation : (n,) rad, top-drive rotation from rest
    """

    front: np.ndarray
    torque: np.ndarray
    rotation: np.ndarray


def wind_up(string: DistributedString, max_piece: float = 1.0) -> WindUp:
    """The wind-up relation :class:`WindUp` on a fine grid of front depths.

    The string is cut at section boundaries and survey stations and into pieces of at
    most ``max_piece`` m; on each piece the wall load is integrated by 6-point Gauss, the twist by the trapezoid rule.
    The front depths are the piece ends (the first row is the rest state).
    """
    bounds = string.section_bounds()
    stations = np.asarray(string.inclination.md)
    cuts = np.unique(np.concatenate([bounds, stations[stations < string.length]]))
    edges = [np.array([0.0])]
    for a, b in itertools.pairwise(cuts):
        n = max(1, int(np.ceil((b - a) / max_piece)))
        edges.append(np.linspace(a, b, n + 1)[1:])
    x = np.concatenate(edges)
    dx = np.diff(x)
    mid = x[:-1]
    # wall load and compliance per piece; a piece lies inside one section
    sec = np.clip(np.searchsorted(bounds, mid + 0.5 * dx, side="right") - 1,
                  0, len(string.sections) - 1)
    rig = np.array([s.torsional_rigidity for s in string.sections])[sec]
    pts = mid[:, None] + dx[:, None] * _GX[None, :]
    load = string.wall_load(pts)  # N·m/m at the Gauss points
    f_piece = dx * (load @ _GW)   # ∫ f_s over each piece
    # F(x) = ∫_0^x f_s at the piece ends; ∫ F / GJ over a piece by the trapezoid rule
    # (GJ is constant on a piece; F is smooth there: error O(dx³ f_s'))
    big_f = np.concatenate([[0.0], np.cumsum(f_piece)])
    g_piece = 0.5 * dx * (big_f[:-1] + big_f[1:]) / rig
    big_g = np.concatenate([[0.0], np.cumsum(g_piece)])  # ∫_0^x F / GJ
    comp = np.concatenate([[0.0], np.cumsum(dx / rig)])   # ∫_0^x 1 / GJ
    # θ(x_f) = ∫_0^{x_f} (F(x_f) − F(x)) / GJ dx = F(x_f) C(x_f) − G(x_f)
    rotation = big_f * comp - big_g
    return WindUp(x, big_f, rotation)


def break_away(string: DistributedString) -> tuple[float, float]:
    """Surface torque (N·m) and top-drive rotation (rad) at which the whole string moves."""
    w = wind_up(string)
    return float(w.torque[-1]), float(w.rotation[-1])
