"""Exponential collocation steps for the ``expo`` method (private to the stepper).

With the table torque affine in the state (``u = g·x + u0``) and the bit in one mode the
chain is ::

    ẋ = A x + e_t β_t + e_b f(ω_b)

with ``A`` the chain's matrix (the feedback gain folded into the table row; the bit's rows
zero while it is stuck), ``e_t`` / ``e_b`` the unit vectors of the table and bit
accelerations, ``β_t = u0 / J_t`` (rad/s²) and ``f(ω) = −d μ(|ω|) WOB R_b / J_b`` (rad/s²)
the friction deceleration of a bit sliding in direction ``d`` (absent while stuck). The
only nonlinearity is the scalar ``f`` of the scalar ``ω_b``.

A step of ``J`` base steps ``h`` replaces ``f(ω_b(s))`` by the polynomial ``w(s)`` through
its values at ``m`` collocation nodes and integrates ``ẋ = A x + e_t β_t + e_b w(s)``
exactly. Augmenting the state with ``β_t`` and the Taylor coefficients
``(w, w', ..., w^(m-1))`` at the step start gives a linear system ``y' = M y`` whose
propagators are computed once per (stick or slip, gain, h) (``_expo_ops``); all base-grid
samples of a step then come from one matrix product. The node values solve
``m − 1`` scalar equations by Newton's method (``ω_b`` at the nodes is affine in them).
The collocated solution solves the ODE exactly with ``w`` in place of ``f``, so its error
is the integrated defect ``f(ω_b) − w``; that defect is checked on every base-grid point of
the step and the step is accepted when ``H · max|defect| <= tol``.

Where ``f`` is constant (stuck bit, Coulomb law, zero WOB) no collocation is needed and a
step of any length is exact up to rounding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

from drillstring_sim.physics._expo_ops import Colloc, Ops, clear_cache, get_ops
from drillstring_sim.physics.model import STICK, DrillStringModel

__all__ = ["Colloc", "Ops", "clear_cache", "get_ops"]

#: Collocation nodes per step (polynomial degree m − 1).
N_NODES = 16
#: Fewest base steps in a collocation step.
J_MIN = 16
#: Most base steps in one step.
J_MAX = 1024
#: Step lengths the controller picks from, in base steps (a cache entry each).
J_ALLOWED = tuple(sorted({j for k in range(8) for j in (16 << k, 24 << k) if j <= J_MAX}))
_NEWTON_MAXIT = 12


def ops_for(model: DrillStringModel, stick: bool, gain: tuple[float, ...], h: float) -> Ops:
    return get_ops(model, stick, gain, h, N_NODES)


@dataclass(frozen=True)
class SlipFriction:
    """``f(ω) = c0 + c1 exp(−γ d ω)`` (rad/s²) of a bit sliding in direction ``d``.

    This equals the law's ``c0 + c1 exp(−γ |ω|)`` wherever the bit slides (``d ω >= 0``)
    and continues it smoothly past ``ω = 0``: a step that overshoots the stop event then
    still collocates a smooth function, and its samples up to the event are kept.
    """

    c0: float
    c1: float
    gamma: float
    d: int

    @property
    def constant(self) -> bool:
        """True if ``f`` does not depend on ω (Coulomb law, γ = 0, zero WOB)."""
        return self.c1 == 0.0 or self.gamma == 0.0

    def value(self, w: float) -> float:
        return self.c0 + self.c1 * math.exp(-self.gamma * self.d * w)


def slip_friction(model: DrillStringModel, mode: int, wob: float) -> SlipFriction | None:
    """The friction deceleration of a sliding bit, or None for a law this method cannot split."""
    fr = model.friction
    k = -mode * wob * model.chain.bit_radius * model.inv_inertia[-1]
    if model.friction_law == "karnopp_stribeck":
        return SlipFriction(k * fr.mu_dynamic, k * (fr.mu_static - fr.mu_dynamic),
                            fr.stribeck_decay, mode)
    if model.friction_law == "karnopp_coulomb":
        return SlipFriction(k * fr.mu_dynamic, 0.0, 0.0, mode)
    return None


def collocation_step(ops: Ops, col: Colloc, x0: np.ndarray, beta_t: float,
                     fr: SlipFriction) -> tuple[float, np.ndarray, np.ndarray]:
    """Solve one collocation step of ``col.J`` base steps from ``x0`` (bit sliding).

    Returns
    -------
    err : float, rad/s
        ``H · max|defect|`` over the base-grid points (inf if the solve failed).
    omega : (J,) array, rad/s
        Bit speed at base-grid points 1..J.
    yc : (C, ny) array
        Coarse augmented states: ``ops.states(yc, ref, k)`` gives the states.
    """
    n2 = 2 * ops.n
    c0, c1 = fr.c0, fr.c1
    gd = -fr.gamma * fr.d
    f0 = fr.value(x0[-1])
    y0 = np.zeros(ops.ny)
    y0[:n2] = x0
    y0[n2] = beta_t
    # Unknowns are the node values minus f0, so that a constant is carried exactly and
    # rounding scales with the variation over the step.
    alpha = col.rz @ y0[: n2 + 1]
    alpha += f0 * col.w1
    shift = c0 - f0
    # Newton converges quadratically: once a correction is this small the next one is far
    # below the defects the acceptance test can see. An unconverged solve shows up as a
    # large defect and is rejected.
    stop = 1e-7 * (abs(c0) + abs(c1))
    # First iteration from w = f0 (dv = 0) written out: it needs no products with dv.
    ex = np.exp(gd * alpha)
    ex *= c1
    r = -ex
    r -= shift
    r[0] = 0.0
    # LAPACK directly: numpy's solve wrapper costs more than the 16 x 16 solve itself.
    dv = -lapack.dgesv(col.eye - (gd * ex)[:, None] * col.w, r)[2]
    cc = col.tinv @ dv
    for _ in range(_NEWTON_MAXIT):
        ex = np.exp(gd * (alpha + col.wc @ cc))
        ex *= c1
        r = dv - ex
        r -= shift
        r[0] = 0.0
        delta = lapack.dgesv(col.eye - (gd * ex)[:, None] * col.w, r)[2]
        dv -= delta
        cc = col.tinv @ dv
        if abs(delta).max() <= stop:
            break
    y0[n2 + 1 :] = col.taylor @ cc
    y0[n2 + 1] += f0
    yc = ops.coarse_states(y0, col.J)
    omega = ops.omega(yc, col.J)
    defect = np.exp(gd * omega)
    defect *= c1
    defect += shift
    defect -= col.lg @ cc
    err = col.H * float(abs(defect).max())
    return (err if math.isfinite(err) else math.inf), omega, yc


def short_step(ops: Ops, x: list[float], beta_t: float, fr: SlipFriction, invariant: bool
               ) -> np.ndarray:
    """One base step of a sliding bit by 4-node Lobatto collocation (order 6), (2N,).

    ``x`` is the absolute state; with ``invariant`` the step is taken relative to the bit
    angle (see ``_expo_run``). The three unknown node values of the friction term come
    from simplified Newton iterations with the Jacobian frozen at the step start: over one
    base step the coupling ``|f'| h`` is small, so ``(I − κ W)⁻¹`` is a two-term series and
    two or three iterations reach rounding.
    """
    sh = ops.short()
    n = ops.n
    ref = x[n - 1] if invariant else 0.0
    z = np.array(x + [beta_t, 0.0, 0.0, 0.0, 0.0, ref])
    z[:n] -= ref
    a1, a2, a3 = (sh.rz @ z[: 2 * n + 1]).tolist()
    c0, c1 = fr.c0, fr.c1
    gd = -fr.gamma * fr.d
    exp = math.exp
    f0 = c0 + c1 * exp(gd * x[-1])
    kap = gd * (f0 - c0)  # df/dω at the step start
    (w10, w11, w12, w13), (w20, w21, w22, w23), (w30, w31, w32, w33) = sh.w
    a1 += w10 * f0
    a2 += w20 * f0
    a3 += w30 * f0
    f1 = f2 = f3 = f0
    # Each iteration shrinks the error by ~|f''| |Δω| |W| (~1e-5 here): after an update
    # from a residual this small the values are at rounding level.
    stop = 1e-9 * (abs(c0) + abs(c1))
    for _ in range(_NEWTON_MAXIT):
        r1 = c0 + c1 * exp(gd * (a1 + w11 * f1 + w12 * f2 + w13 * f3)) - f1
        r2 = c0 + c1 * exp(gd * (a2 + w21 * f1 + w22 * f2 + w23 * f3)) - f2
        r3 = c0 + c1 * exp(gd * (a3 + w31 * f1 + w32 * f2 + w33 * f3)) - f3
        # (I − κW)⁻¹ r ≈ r + κ W r + (κ W)² r
        p1 = kap * (w11 * r1 + w12 * r2 + w13 * r3)
        p2 = kap * (w21 * r1 + w22 * r2 + w23 * r3)
        p3 = kap * (w31 * r1 + w32 * r2 + w33 * r3)
        f1 += r1 + p1 + kap * (w11 * p1 + w12 * p2 + w13 * p3)
        f2 += r2 + p2 + kap * (w21 * p1 + w22 * p2 + w23 * p3)
        f3 += r3 + p3 + kap * (w31 * p1 + w32 * p2 + w33 * p3)
        if max(abs(r1), abs(r2), abs(r3)) <= stop:
            break
    z[2 * n + 1 : 2 * n + 5] = (f0, f1, f2, f3)
    return sh.b @ z


def linear_step(ops: Ops, x0: np.ndarray, beta_t: float, f_const: float, ref: float, j: int,
                out: np.ndarray | None = None) -> np.ndarray:
    """Exact states at base-grid points 1..j when ``f`` is constant (or the bit is stuck).

    ``x0``'s angles are relative to ``ref``, the returned ones absolute.
    """
    n2 = 2 * ops.n
    y0 = np.zeros(ops.ny)
    y0[:n2] = x0
    y0[n2] = beta_t
    if not ops.stick:
        y0[n2 + 1] = f_const
    x = ops.states(ops.coarse_states(y0, j), ref, j, out)
    if ops.stick:
        # The rock holds the bit: its angle and speed are the held values, not rounded ones.
        x[:, ops.n - 1] = x0[ops.n - 1] + ref
        x[:, -1] = 0.0
    return x


def first_event(x: np.ndarray, mode: int, tr_row: np.ndarray | None, ts: float) -> int:
    """Index of the first sample at which the mode's event has happened, or ``len(x)``.

    Same test as the Runge-Kutta path at the end of a base step: sliding, ``d·ω_b <= 0``
    (``x`` may be the bit speeds alone); stuck, ``|T_r| > T_s``.
    """
    if mode == STICK:
        hit = np.abs(x @ tr_row) > ts
    else:
        hit = (-mode) * (x if x.ndim == 1 else x[:, -1]) >= 0.0
    k = int(np.argmax(hit))
    return k if hit[k] else len(x)


def reaction_row(model: DrillStringModel) -> np.ndarray:
    """Row vector ``r`` with ``T_r = r · x`` (N·m)."""
    n = model.n
    c = model.chain
    r = np.zeros(2 * n)
    r[n - 2], r[n - 1] = c.stiffness[-1], -c.stiffness[-1]
    r[2 * n - 2], r[2 * n - 1] = c.damping[-1], -c.damping[-1]
    return r


def next_j(j: int, err: float, tol: float, m: int) -> float:
    """Step length (base steps) the error estimate asks for next."""
    if err <= 0.0:
        return 2.0 * j
    return j * min(2.0, max(0.2, 0.9 * (tol / err) ** (1.0 / (m + 1))))


def snap(j_want: float, remaining: int) -> int | None:
    """An allowed step length <= ``j_want`` and <= ``remaining``, or None if none fits.

    When the rest of the run fits in the wanted length, it is taken in one step (its own
    cache entry) rather than in a few allowed pieces.
    """
    if J_MIN <= remaining <= min(j_want, J_MAX):
        return remaining
    best = None
    for j in J_ALLOWED:
        if j <= j_want and j <= remaining:
            best = j
    return best
